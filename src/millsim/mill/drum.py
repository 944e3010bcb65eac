"""A periodic slice of a lifted drum with a ball charge, and the net power from the liner torque."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from millsim.constants import G
from millsim._validation import InputError, require_positive, require_range
from millsim.dem import ContactModel, Materials, Simulation
from millsim.geometry import lifter_liner_mesh
from millsim.models.power import critical_speed



@dataclass
class DrumSlice:
    """A drum slice of inside diameter D and length L (periodic along its axis z), with rectangular lifters.

    Balls of one size fill ``filling`` of the drum volume as a bed of porosity ``porosity``.
    ``speed_fraction_critical`` uses omega_c = sqrt(2 g / (D - d_ball)) (``critical_uses_ball``) or
    sqrt(2 g / D). Units SI.
    """

    diameter: float = 0.30
    length: float = 0.05
    n_lifters: int = 8
    lifter_height: float = 0.010
    lifter_width: float = 0.010
    ball_diameter: float = 0.010
    filling: float = 0.30
    porosity: float = 0.40
    speed_fraction_critical: float = 0.75
    critical_uses_ball: bool = True
    ball_density: float = 7800.0
    youngs_modulus: float = 1.0e8
    poisson_ratio: float = 0.3
    restitution: float = 0.6
    friction_ball: float = 0.35
    friction_liner: float = 0.5
    rolling_friction: float = 0.05
    seed: int = 12345
    extra: dict = field(default_factory=dict)

    def __post_init__(self):
        require_positive("diameter", self.diameter)
        require_positive("length", self.length)
        require_range("filling", self.filling, 0.0, 0.5, low_open=True)
        require_range("speed_fraction_critical", self.speed_fraction_critical, 0.0, 1.5, low_open=True)
        require_range("porosity", self.porosity, 0.0, 1.0, low_open=True, high_open=True)
        if not 0 <= self.lifter_height < 0.25 * self.diameter:
            raise InputError(f"lifter_height = {self.lifter_height!r} m is invalid: it must lie in [0, D/4)")
        if self.length < 3 * self.ball_diameter:
            raise InputError(f"length = {self.length!r} m is invalid: a periodic slice must be at least three ball "
                             f"diameters long ({3 * self.ball_diameter:g} m; Rodriguez et al. 2018)")

    @property
    def angular_speed(self):
        d = self.ball_diameter if self.critical_uses_ball else 0.0
        return self.speed_fraction_critical * critical_speed(self.diameter, d)

    def n_balls(self):
        return int(round(self.filling * (1 - self.porosity) * math.pi * self.diameter**2 / 4 * self.length
                         / (math.pi * self.ball_diameter**3 / 6)))

    def initial_positions(self, z_jitter=True):
        """A jittered square lattice filling the drum from the bottom (axis z, gravity -y).

        ``z_jitter=False`` keeps every row of the lattice at exactly the same z, as the LIGGGHTS
        benchmark deck does (bench/liggghts/gen.py): that start is symmetric, and a solver that keeps
        the symmetry keeps the charge in layers that never mix (see VALIDATION.md, case M).
        """
        d = self.ball_diameter
        n = self.n_balls()
        rng = np.random.default_rng(self.seed)
        a = 1.10 * d
        nz = max(1, int(self.length // a))
        rmax = self.diameter / 2 - self.lifter_height - 0.6 * d
        g = np.arange(-rmax, rmax + a, a)
        xx, yy = np.meshgrid(g, g, indexing="ij")
        inside = xx**2 + yy**2 < rmax**2
        xy = np.stack([xx[inside], yy[inside]], 1)
        xy = xy[np.lexsort((xy[:, 0], xy[:, 1]))]
        rows = int(math.ceil(n / nz))
        if rows > len(xy):
            raise InputError(f"filling = {self.filling!r}: {n} balls do not fit the starting lattice; lower the filling")
        pts = np.c_[np.repeat(xy[:rows], nz, axis=0), np.tile((np.arange(nz) + 0.5) * self.length / nz, rows)][:n]
        pts[:, :2] += rng.uniform(-0.03 * d, 0.03 * d, size=(n, 2))
        if z_jitter:
            pts[:, 2] = np.mod(pts[:, 2] + rng.uniform(-0.03 * d, 0.03 * d, size=n), self.length)
        return pts

    def build(self, time_step=None):
        """The DEM simulation of this slice, at rest (spin it with :meth:`start_rotation`)."""
        mats = Materials().add("steel", self.ball_density, self.youngs_modulus, self.poisson_ratio)
        mats.add("liner", 7800.0, self.youngs_modulus, self.poisson_ratio)
        mats.set_pair("steel", "steel", self.restitution, self.friction_ball, self.rolling_friction)
        mats.set_pair("steel", "liner", self.restitution, self.friction_liner, self.rolling_friction)
        sim = Simulation(mats, ContactModel("hertz", rolling="epsd2"), gravity=(0.0, -G, 0.0),
                         periodic_z=(0.0, self.length), time_step=time_step, time_step_fraction=0.2)
        sim.add_wall(lifter_liner_mesh(self.diameter, self.length, self.n_lifters, self.lifter_height,
                                       self.lifter_width, "liner", n_z=max(1, int(self.length / 0.05))))
        sim.add_particles(self.initial_positions(), self.ball_diameter / 2, "steel")
        return sim

    def start_rotation(self, sim):
        sim.set_wall_angular_speed(0, self.angular_speed)


class DrumSpinUp:
    """A linear ramp of the drum's speed from rest, omega(t) = omega_final min(1, (t - t0) / T) (rad/s).

    A logger: attach it every T/100 or so; it sets the speed of the drum walls and detaches itself at
    full speed. Mills, and DEM runs of large ones, start this way: a liner started at full speed hits
    the settled charge at omega R (5 m/s in a 10 m mill) and presses small rocks into the lifters.
    """

    def __init__(self, walls, angular_speed, duration, start_time):
        require_positive("duration", duration)
        self.walls, self.angular_speed = list(walls), float(angular_speed)
        self.duration, self.start_time = float(duration), float(start_time)

    def speed_at(self, t):
        return self.angular_speed * min(1.0, max(0.0, (t - self.start_time) / self.duration))

    def __call__(self, sim):
        omega = self.speed_at(sim.time)
        for w in self.walls:
            sim.set_wall_angular_speed(w, omega)
        if omega == self.angular_speed:
            sim.detach(self)


class PowerLogger:
    """Net power drawn by the liner, P = -T_z omega (W), sampled as the mean over each logging interval.

    The torque is integrated every step (the wall's angular impulse), so the interval means are exact
    averages, not samples. Also records the charge's centre of mass.
    """

    def __init__(self, wall_index=0):
        # one wall, or the list of walls that turn with the drum (liner and end walls): their torques add
        self.walls = [wall_index] if np.ndim(wall_index) == 0 else list(wall_index)
        self.time, self.power_w, self.com = [], [], []
        self._last = None

    def __call__(self, sim):
        imp = sim.wall_angular_impulse[self.walls].sum(axis=0)
        axis, omega = sim.wall_rotation(self.walls[0])
        if self._last is not None:
            t0, imp0 = self._last
            torque = (imp - imp0) @ axis / (sim.time - t0)
            self.time.append(sim.time)
            self.power_w.append(-torque * omega)
            self.com.append(np.average(sim.state.position, axis=0, weights=sim.state.mass))
        self._last = (sim.time, imp)

    def to_dataset(self, attrs=None):
        """The power trace and the centre of mass as an xarray Dataset over time (s)."""
        import xarray as xr

        com = np.asarray(self.com).reshape(-1, 3)
        return xr.Dataset(
            {"net_power_w": ("time", np.asarray(self.power_w), {"units": "W", "long_name": "net power, interval mean"}),
             "centre_of_mass": (("time", "axis"), com, {"units": "m"})},
            coords={"time": ("time", np.asarray(self.time), {"units": "s"}), "axis": ["x", "y", "z"]},
            attrs=attrs or {})

    def mean_and_stderr(self, since, n_batches=5, period=None):
        """Mean power after ``since`` (s) and its standard error from batch means (W).

        Given the revolution ``period`` (s) and at least two whole revolutions after ``since``, the mean
        is taken over whole revolutions and each revolution is a batch (the torque of a lifted
        charge repeats with the lifter passing, so part-revolutions bias the mean); otherwise
        ``n_batches`` equal batches of the samples after ``since``.
        """
        t = np.asarray(self.time)
        p = np.asarray(self.power_w)
        if period is not None and t.size and (t[-1] - since) / period >= 2 - 1e-9:
            n_rev = int(math.floor((t[-1] - since) / period + 1e-9))
            k = np.floor((t - since - 1e-12) / period).astype(np.int64)  # revolution of each interval's end
            sel = (t > since + 1e-12) & (k < n_rev)
            means = np.array([p[sel & (k == i)].mean() for i in range(n_rev)])
            return float(p[sel].mean()), float(means.std(ddof=1) / math.sqrt(n_rev))
        p = p[t > since]
        if p.size < n_batches:
            raise ValueError("too few power samples after the warm-up to estimate the mean")
        batches = np.array_split(p, n_batches)
        means = np.array([b.mean() for b in batches])
        return float(p.mean()), float(means.std(ddof=1) / math.sqrt(n_batches))
