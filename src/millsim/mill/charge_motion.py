"""Charge motion measures: toe and shoulder angles of the charge, and when a run reached steady state.

Angles follow Morrell's convention: radians counter-clockwise from the horizontal through the mill
axis (+x), for a mill turning counter-clockwise seen from +z (gravity -y): the charge is lifted on
the right, its shoulder is near 0.8 rad and its toe near 4 rad (seed notes, models.md 4.4). A mill
turning clockwise is mirrored (x -> -x) first, so its angles read the same way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from millsim._validation import InputError


class ChargeShape:
    """Solids held near the shell, by angle, averaged over snapshots (a logger: ``sim.attach(shape, every)``).

    The band is r_in <= r <= r_out about the z axis (the lifter tips and a layer of a few particle
    diameters inside them). Each snapshot adds the volume of the particles whose centres lie in the
    band to angular bins of ``bin_deg``.
    """

    def __init__(self, r_in, r_out, clockwise=False, bin_deg=5.0):
        if not 0 <= r_in < r_out:
            raise InputError(f"r_in = {r_in!r}, r_out = {r_out!r}: the band needs 0 <= r_in < r_out (m)")
        if not 0 < bin_deg <= 30 or (360 / bin_deg) % 1:
            raise InputError(f"bin_deg = {bin_deg!r} is invalid: it must divide 360 and lie in (0, 30]")
        self.r_in, self.r_out, self.clockwise = float(r_in), float(r_out), bool(clockwise)
        self.edges = np.linspace(0.0, 2 * math.pi, int(round(360 / bin_deg)) + 1)
        self.volume = np.zeros(self.edges.size - 1)
        self.com = np.zeros(2)
        self.n_snapshots = 0

    def add(self, position, radius):
        x = -position[:, 0] if self.clockwise else position[:, 0]
        y = position[:, 1]
        r = np.hypot(x, y)
        band = (r >= self.r_in) & (r <= self.r_out)
        theta = np.mod(np.arctan2(y[band], x[band]), 2 * math.pi)
        vol = 4.0 / 3.0 * math.pi * radius[band] ** 3
        self.volume += np.histogram(theta, self.edges, weights=vol)[0]
        w = 4.0 / 3.0 * math.pi * radius**3
        self.com += np.array([np.average(x, weights=w), np.average(y, weights=w)])
        self.n_snapshots += 1

    def __call__(self, sim):
        self.add(sim.state.position, sim.state.radius)

    def angles(self, threshold=0.5):
        """(toe, shoulder) in rad: the ends of the arc of bins holding at least ``threshold`` of the
        fullest bins' solids (the mean of the top tenth), the arc that holds the charge's centre of mass."""
        if self.n_snapshots == 0:
            raise InputError("no snapshot of the charge was taken: attach the ChargeShape logger before running")
        return toe_shoulder_from_profile(self.edges, self.volume, math.atan2(self.com[1], self.com[0]), threshold)


def toe_shoulder_from_profile(edges, solids, com_angle, threshold=0.5):
    """(toe, shoulder) in rad from solids per angular bin (edges over [0, 2 pi]); see ChargeShape.angles."""
    solids = np.asarray(solids, float)
    n = solids.size
    top = np.sort(solids)[-max(1, n // 10):].mean()
    if not top > 0:
        raise InputError("no solids in the band: the charge never came near the shell")
    full = solids >= threshold * top
    k = int(np.searchsorted(edges, np.mod(com_angle, 2 * math.pi), side="right") - 1) % n
    if not full[k]:
        # the centre of mass points at a bin below threshold: start from the nearest full bin
        full_idx = np.flatnonzero(full)
        k = int(full_idx[np.argmin(np.minimum(np.abs(full_idx - k), n - np.abs(full_idx - k)))])
    if full.all():
        raise InputError("the band is full all round: the charge is centrifuged, no toe or shoulder")
    lo = k
    while full[(lo - 1) % n]:
        lo -= 1
    hi = k
    while full[(hi + 1) % n]:
        hi += 1
    width = edges[1] - edges[0]
    return float(np.mod(edges[0] + lo * width, 2 * math.pi)), float(np.mod(edges[0] + (hi + 1) * width, 2 * math.pi))


@dataclass
class SteadyState:
    time_s: float | None  # when the signal settled (None: it never did)
    final_mean: float
    band: float


def steady_state_time(time, signal, window, band):
    """When ``signal`` settles: the start of the first window (of ``window`` s) from which every later
    window mean lies within ``band`` of the mean of the last window (Lvov & Chitalov 2021: the charge's centre of
    mass staying within a band). Returns a :class:`SteadyState`; time_s is None if only the last
    window qualifies."""
    t = np.asarray(time, float)
    s = np.asarray(signal, float)
    if t.size != s.size or t.size < 2:
        raise InputError("time and signal must be equally long, with at least two samples")
    if not window > 0 or not band > 0:
        raise InputError(f"window = {window!r} s and band = {band!r} must both be > 0")
    starts = np.arange(t[0], t[-1] - window + 1e-12, window)
    if starts.size < 2:
        return SteadyState(None, float(s.mean()), band)
    means = np.array([s[(t >= a) & (t < a + window)].mean() for a in starts])
    final = means[-1]
    inside = np.abs(means - final) <= band
    k = inside.size - 1
    while k > 0 and inside[k - 1]:
        k -= 1
    return SteadyState(float(starts[k]) if k < inside.size - 1 else None, float(final), band)


class VelocityField:
    """Mean velocity and solids fraction of the charge on a square grid over the cross-section (a logger).

    Each snapshot adds every particle's in-plane velocity (vx, vy) and volume to the cell holding its
    centre; the mean velocity of a cell is the volume-weighted mean over all snapshots, its solids
    fraction the mean solid volume over the cell's volume (area times ``length``). ``half_width``
    (m) is half the side of the grid, centred on the axis; ``n`` cells along each side.
    """

    def __init__(self, half_width, length, n=40):
        if not half_width > 0 or not length > 0 or int(n) < 2:
            raise InputError(f"half_width = {half_width!r} m and length = {length!r} m must be > 0, n = {n!r} >= 2")
        self.half_width, self.length, self.n = float(half_width), float(length), int(n)
        self.edges = np.linspace(-self.half_width, self.half_width, self.n + 1)
        self.volume = np.zeros(self.n * self.n)
        self.momentum = np.zeros((2, self.n * self.n))  # sum of volume x (vx, vy)
        self.n_snapshots = 0

    def add(self, position, velocity, radius):
        h = 2 * self.half_width / self.n
        i = np.floor((position[:, 0] + self.half_width) / h).astype(np.int64)
        j = np.floor((position[:, 1] + self.half_width) / h).astype(np.int64)
        ok = (i >= 0) & (i < self.n) & (j >= 0) & (j < self.n)
        cell = (j * self.n + i)[ok]
        vol = 4.0 / 3.0 * math.pi * radius[ok] ** 3
        size = self.n * self.n
        self.volume += np.bincount(cell, vol, size)
        self.momentum[0] += np.bincount(cell, vol * velocity[ok, 0], size)
        self.momentum[1] += np.bincount(cell, vol * velocity[ok, 1], size)
        self.n_snapshots += 1

    def __call__(self, sim):
        self.add(sim.state.position, sim.state.velocity, sim.state.radius)

    def mean_velocity(self):
        """(vx, vy) of each cell, shape (2, n, n) indexed [component, y, x], m/s; NaN where no solids passed."""
        with np.errstate(invalid="ignore", divide="ignore"):
            v = np.where(self.volume > 0, self.momentum / self.volume, np.nan)
        return v.reshape(2, self.n, self.n)

    def solids_fraction(self):
        """Mean solid volume fraction of each cell, shape (n, n) indexed [y, x]."""
        cell_volume = (2 * self.half_width / self.n) ** 2 * self.length
        return (self.volume / max(self.n_snapshots, 1) / cell_volume).reshape(self.n, self.n)

    def to_dataset(self, attrs=None):
        import xarray as xr

        c = 0.5 * (self.edges[1:] + self.edges[:-1])
        v = self.mean_velocity()
        return xr.Dataset(
            {"velocity_x": (("y", "x"), v[0], {"units": "m/s", "long_name": "mean velocity, x"}),
             "velocity_y": (("y", "x"), v[1], {"units": "m/s", "long_name": "mean velocity, y"}),
             "solids_fraction": (("y", "x"), self.solids_fraction(), {"units": "1"})},
            coords={"x": ("x", c, {"units": "m"}), "y": ("y", c, {"units": "m"})},
            attrs=dict(attrs or {}, n_snapshots=self.n_snapshots))


def warmed_up(time, com, power, t_start, window, com_band, power_band=0.05, n_windows=3):
    """Whether a mill started at ``t_start`` has reached steady state: the last ``n_windows`` window
    means (windows of ``window`` s, half a revolution say) of the centre of mass (x and y) lie within
    ``com_band`` (m) of their mean (Lvov & Chitalov's (2021) criterion, +/- 0.15 m there) and those of the power within
    ``power_band`` of its mean (a fraction)."""
    t = np.asarray(time, float)
    if t.size == 0 or t[-1] - t_start < n_windows * window:
        return False
    ends = t[-1] - window * np.arange(n_windows)[::-1]
    com = np.asarray(com, float).reshape(-1, 3)
    p = np.asarray(power, float)
    means = []
    for e in ends:
        sel = (t > e - window) & (t <= e)
        if not sel.any():
            return False
        means.append([com[sel, 0].mean(), com[sel, 1].mean(), p[sel].mean()])
    m = np.array(means)
    com_ok = np.all(np.abs(m[:, :2] - m[:, :2].mean(axis=0)) <= com_band)
    p_mean = m[:, 2].mean()
    power_ok = p_mean != 0 and np.all(np.abs(m[:, 2] - p_mean) <= power_band * abs(p_mean))
    return bool(com_ok and power_ok)
