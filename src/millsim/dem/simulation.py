"""The DEM driver: build a system, add particles and walls, run, attach loggers.

    sim = Simulation(materials, ContactModel("hertz", rolling="epsd2"), gravity=(0, -9.81, 0))
    sim.add_particles(positions, radii, material="steel")
    sim.add_wall(Cylinder(0.4, "liner", angular_speed=3.0))
    sim.attach(lambda s: print(s.time), every=0.01)
    sim.run(1.0)

Python is called once per block of steps (until a neighbour rebuild, a logger or a full event
buffer), never per particle.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass

import numba
from numba import njit
import numpy as np

from millsim._validation import InputError
from millsim.dem.detection import mesh_triangle_lists, near_wall_particles, wrap_into_period
from millsim.dem.events import CollisionEvents
from millsim.dem.kernels import buffer_windows, collect_events, max_overlap_ratio, pair_property_tables
from millsim.dem.layout import (
    ANTISYMMETRIC_COLUMNS,
    EV_Z,
    G_MESH,
    H_E_NORMAL,
    H_E_ROLLING,
    H_E_TANGENTIAL,
    K_ANGLE,
    K_COS,
    K_FREE,
    K_MASS,
    K_SHIFT,
    K_SHIFT_BUILT,
    K_SIN,
    K_SPEED,
    K_VELOCITY,
    K_WORLD_VELOCITY,
    M_OFFSET,
    N_EV,
    N_GEOM,
    N_HIST,
    N_KIN,
    N_META,
    N_TRI,
    TOUCH_NONE,
    WALL_POOL_WIDTH,
)
from millsim.dem.materials import ContactModel, Materials
from millsim.dem.neighbor import bounding_box, build_pairs, map_pairs, particle_levels, skins_by_speed
from millsim.dem.pool import IMMINENT_GAP_SKINS, IMMINENT_STEPS, PAIR_POOL_MIN_FREE, WALL_POOL_MIN_FREE, \
    empty_pool, imminent_pair_contacts, imminent_wall_contacts, relayout
from millsim.dem.registry import NORMAL_LAWS, TimeStepInputs, wall_type_of
from millsim.dem.state import ParticleState
from millsim.dem.step import C_EVENT_FULL_SCANS, C_PAIR_CONTACTS_DROPPED, C_REBUILD_DISPLACEMENT, C_REBUILD_PAIR_POOL, \
    C_REBUILD_WALL_MOTION, C_REBUILD_WALL_POOL, C_WALL_CONTACTS_DROPPED, N_COUNTERS, N_TIMERS, STOP_EVENTS_FULL, \
    STOP_FLUSH_AND_REBUILD, STOP_NAN, STOP_REBUILD, T_INTEGRATION, T_EVENTS, T_PAIRS, T_REBUILD, T_WALLS, run_block
from millsim.dem.structures import Box, ContactTables, Model, PairContacts, Particles, StepBuffers, WallContacts, \
    WallGeometry, WallLoads
from millsim.dem.walls import Cylinder, Floating, TriangleMesh, map_wall_slots

SKIN_BY_SPEED_CAP = 2.0  # the widest skin of ``skin_by_speed``, in units of the skin (Simulation.particle_skins)
SKIN_BY_SPEED_QUANTILE = 0.9  # v_ref is at least this quantile of the speeds: at most a tenth get a wider skin
BUFFER_SPARE_DIVISOR = 32  # a new force buffer gets N / 32 rows beyond its windows', so that it outlasts rebuilds
SKIN_ONE_SIZE = 0.75  # the default skin, in smallest radii, of a charge whose bodies are all within a factor 2 in size
SKIN_SPREAD = 1.0  # ... and of one spread wider


def default_skin(radius, expected_radii=()):
    """The neighbour-list skin when none is asked for (m): SKIN_ONE_SIZE r_min where every body, present or
    expected (fragments), falls in one level of the search's grids (within a factor 2 in size,
    :func:`millsim.dem.neighbor.particle_levels`), otherwise SKIN_SPREAD r_min.

    Chosen by measurement (VALIDATION.md, 2026-12-25): a charge of one size lists some six pairs per contact within
    one radius, so a thinner shell saves more in the pair loop than its rebuilds cost (cases S and M: 0.75 r_min
    2-5 % faster than r_min); a wide distribution's list is mostly its contacts, and its rebuilds cost more (case
    SAG: r_min faster than 0.75 or 1.4 r_min).
    """
    r = np.asarray(radius, float)
    _, level_rmax = particle_levels(np.concatenate([r, np.asarray(expected_radii, float)]))
    return (SKIN_ONE_SIZE if level_rmax.size == 1 else SKIN_SPREAD) * float(r.min())


class SimulationUnstable(RuntimeError):
    """The run went unstable; the message names the cause and a suggested time step."""


@dataclass
class _Logger:
    callback: object
    every_steps: int
    next_step: int


class Simulation:
    """A DEM system of spheres and walls.

    Parameters
    ----------
    materials, contact: the material table and the contact laws.
    gravity: (3,) m/s2.
    periodic_z: (z_lo, z_hi) for a periodic boundary along z, or None.
    time_step: s; None chooses ``time_step_fraction`` of the Rayleigh time of the smallest particle
        (Hertz) or 1/20 of the shortest linear contact duration (linear, hysteretic laws).
    skin: neighbour-list skin (m); None takes 0.75 of the smallest particle radius where all bodies are within a
        factor 2 in size, the smallest radius where they spread wider (:func:`default_skin`; LIGGGHTS decks often use
        0.25 d). A wider skin lists more pairs and rebuilds less often.
    skin_by_speed: give each particle, at every list build, a skin of its own, up to twice the skin for the fastest
        tenth and at most in proportion to its speed (:meth:`particle_skins`). The list then
        holds until some particle has moved half its own skin, which the fast few no longer set for all (case S
        with a skin of one radius: a rebuild every 23 steps instead of 15; VALIDATION.md). False: one skin for all.
    max_overlap_fraction: a pair overlap beyond this fraction of the smaller radius stops the run
        (default 0.4: soft mill contacts at E = 1e8 Pa reach 15-20 % in impacts at 5 m/s by design).
    """

    def __init__(self, materials: Materials, contact: ContactModel | None = None, gravity=(0.0, 0.0, -9.81),
                 periodic_z=None, time_step=None, time_step_fraction=0.2, skin=None, max_overlap_fraction=0.4,
                 wall_slots=3, event_buffer_size=100_000, placement_tolerance=0.01, check_every=200,
                 skin_by_speed=True):
        self.materials = materials
        self.contact = contact or ContactModel()
        self.gravity = np.asarray(gravity, float)
        if self.gravity.shape != (3,) or not np.all(np.isfinite(self.gravity)):
            raise InputError(f"gravity = {gravity!r} is invalid: it must be a finite 3-vector (m/s2)")
        self.periodic_z = None
        if periodic_z is not None:
            zlo, zhi = map(float, periodic_z)
            if not zhi > zlo:
                raise InputError(f"periodic_z = {periodic_z!r} is invalid: z_hi must exceed z_lo")
            self.periodic_z = (zlo, zhi)
        if time_step is not None and not (time_step > 0 and math.isfinite(time_step)):
            raise InputError(f"time_step = {time_step!r} is invalid: it must be > 0 (s)")
        if not 0 < time_step_fraction <= 1:
            raise InputError(f"time_step_fraction = {time_step_fraction!r} is invalid: it must lie in (0, 1]")
        for name, value, low in (("max_overlap_fraction", max_overlap_fraction, 0.0),
                                 ("placement_tolerance", placement_tolerance, -1e-300)):
            if not (value > low and math.isfinite(value)):
                raise InputError(f"{name} = {value!r} is invalid: it must be {'> 0' if low == 0 else '>= 0'} and finite")
        for name, value in (("wall_slots", wall_slots), ("event_buffer_size", event_buffer_size),
                            ("check_every", check_every)):
            if int(value) != value or value < 1:
                raise InputError(f"{name} = {value!r} is invalid: it must be a whole number >= 1")
        if skin is not None and not (skin > 0 and math.isfinite(skin)):
            raise InputError(f"skin = {skin!r} is invalid: it must be > 0 (m)")
        if not isinstance(skin_by_speed, (bool, np.bool_)):
            raise InputError(f"skin_by_speed = {skin_by_speed!r} is invalid: it must be True or False")
        self.requested_time_step = time_step
        self.time_step_fraction = time_step_fraction
        self.requested_skin = skin
        self.skin_by_speed = bool(skin_by_speed)
        self.max_overlap_fraction = float(max_overlap_fraction)
        self.wall_slots = int(wall_slots)
        self.placement_tolerance = float(placement_tolerance)
        self.check_every = int(check_every)
        self.sort_every = 25  # neighbour rebuilds between two locality sorts (particles drift slowly)
        # each near-wall particle's mesh triangles listed at every rebuild (False: the wall kernel searches the mesh
        # grids' cells each step; the contacts are the same, bit for bit)
        self.mesh_triangle_lists = True
        self.state = ParticleState.empty()
        # (radius m, material) of bodies that may appear later (fragments): the time step is chosen for them too
        self.expected_bodies = []
        self.walls = []
        self.loggers = []
        self.events = CollisionEvents()
        self.time = 0.0
        self.step = 0
        self.n_rebuilds = 0
        self.wall_contact_overflow = 0  # wall contacts skipped: no free slot (raise wall_slots) or pool row
        self.pair_contacts_dropped = 0  # pair contacts that found no pool row: a step on the spare row (should stay 0)
        self.event_full_scans = 0  # steps whose ended contacts overflowed their lists (a slow serial scan)
        self.wall_contacts_lost = 0  # open wall contacts whose particle left the near-wall list (must stay 0)
        # why the neighbour list was rebuilt: a particle moved half the skin, a mesh turned half the skin at its
        # rim, a history pool ran low (a rebuild with several causes counts in each), or the charge or a wall's
        # angle changed, or the run was set up (Python side)
        self.rebuilds_by_cause = {"displacement": 0, "wall_motion": 0, "pair_pool": 0, "wall_pool": 0,
                                  "set_up_or_changed": 0}
        # with profile True, the wall time of each part of the step loop is summed here (s); see kernel_profile
        self._profile = False
        self._kernel_seconds = np.zeros(N_TIMERS)
        self._next_id = 0
        self._pending_index = None  # old row -> new row of a reordering the next rebuild must apply to contacts
        self._event_buffer = np.zeros((int(event_buffer_size), N_EV))
        self._ready = False
        self.time_step = None
        self.skin = None
        # built at set-up (the first run): the static model, the threads the kernels split into, and the state
        # structures the kernels change (millsim.dem.structures)
        self.model = None
        self.n_threads = None
        self._pairs = None
        self._wall_contacts = None
        self._wall_kin = None
        self._buffers = None
        self._walls_r_max = None

    # ------------------------------------------------------------------ building
    def add_particles(self, positions, radii, material, particle_type=0, velocities=None, angular_velocities=None,
                      component=0, fixed=False, columns=None, overlap_tolerance=None):
        """Add spheres; returns their persistent ids. Radii in m; ``particle_type`` a number 0-127 that the engine
        carries for the layers above (which name them); ``component`` a group number likewise; ``columns`` a
        mapping of user-column names to one value per sphere (or one for all), carried by the engine unread.

        A new sphere may overlap another by at most ``overlap_tolerance`` of the smaller radius (default
        ``placement_tolerance``; bodies restored from a snapshot of a loaded charge come with their overlaps)."""
        pos = np.atleast_2d(np.asarray(positions, float))
        n = pos.shape[0]
        if pos.shape[1] != 3 or not np.all(np.isfinite(pos)):
            raise InputError("positions must be a finite (N, 3) array (m)")
        r = np.broadcast_to(np.asarray(radii, float), (n,)).copy()
        bad = ~(r > 0) | ~np.isfinite(r)
        if np.any(bad):
            raise InputError(f"radius = {r[bad][0]!r} is invalid (particle {int(np.flatnonzero(bad)[0])}): it must be > 0 (m)")
        mat_index = self.materials.index(material)
        mat = self.materials.materials[material]
        if not (isinstance(particle_type, (int, np.integer)) and 0 <= particle_type <= 127):
            raise InputError(f"particle_type = {particle_type!r} is invalid: it must be a whole number in [0, 127]")
        mass = mat.density * 4.0 / 3.0 * math.pi * r**3
        new = ParticleState(
            position=pos.copy(),
            velocity=self._vec(velocities, n, "velocities"),
            angular_velocity=self._vec(angular_velocities, n, "angular_velocities"),
            force=np.zeros((n, 3)), torque=np.zeros((n, 3)), radius=r, mass=mass, inertia=0.4 * mass * r**2,
            material=np.full(n, mat_index, np.int64), particle_type=np.full(n, particle_type, np.int8),
            component=np.broadcast_to(np.asarray(component, np.int32), (n,)).copy(),
            fixed=np.broadcast_to(np.asarray(fixed, bool), (n,)).copy(),
            particle_id=np.arange(self._next_id, self._next_id + n, dtype=np.int64),
            columns={str(k): np.broadcast_to(np.asarray(v), (n,)).copy() for k, v in (columns or {}).items()})
        if self.periodic_z is not None:
            zlo, zhi = self.periodic_z
            new.position[:, 2] = zlo + np.mod(new.position[:, 2] - zlo, zhi - zlo)
        self._check_placement(new, self.placement_tolerance if overlap_tolerance is None else overlap_tolerance)
        self._next_id += n
        old_n = len(self.state)
        self.state.append(new)
        if self._ready:
            self._resize_after_change(np.arange(old_n))
        return new.particle_id.copy()

    def remove_particles(self, particle_ids):
        """Remove particles by id (contacts they were in end without an event)."""
        ids = np.asarray(particle_ids, np.int64)
        keep = ~np.isin(self.state.particle_id, ids)
        index = np.flatnonzero(keep)
        old_to_new = np.full(len(self.state), -1, np.int64)
        old_to_new[index] = np.arange(index.size)
        self._reindex(index, old_to_new)

    def resize_particles(self, particle_ids, radii):
        """Give particles new radii (m); mass and moment of inertia follow from their material's density. Contacts
        they are in keep their history; a resized body that overlaps another beyond ``placement_tolerance`` is
        refused. Returns nothing."""
        ids = np.atleast_1d(np.asarray(particle_ids, np.int64))
        r = np.broadcast_to(np.asarray(radii, float), ids.shape).copy()
        bad = ~(r > 0) | ~np.isfinite(r)
        if np.any(bad):
            raise InputError(f"radius = {r[bad][0]!r} is invalid (particle id {int(ids[bad][0])}): it must be > 0 (m)")
        st = self.state
        lookup = {int(p): k for k, p in enumerate(st.particle_id)}
        missing = [int(i) for i in ids if int(i) not in lookup]
        if missing:
            raise InputError(f"particle id {missing[0]} does not exist ({len(missing)} of {ids.size} ids unknown)")
        rows = np.array([lookup[int(i)] for i in ids], np.int64)
        dens, _, _ = self.materials.property_arrays()
        grown = rows[r > st.radius[rows]]
        radius = st.radius.copy()
        radius[rows] = r
        worst = self._worst_overlap_of(grown, st.position, radius)
        before = self._worst_overlap_of(grown, st.position, st.radius)
        if worst > max(before, 0.0) + self.placement_tolerance:
            raise InputError(f"a resized particle would overlap another by {100 * worst:.3g}% of the smaller radius "
                             f"(before: {100 * before:.3g}%); the tolerance is placement_tolerance = "
                             f"{100 * self.placement_tolerance:g}% more")
        st.radius[rows] = r
        st.mass[rows] = dens[st.material[rows]] * 4.0 / 3.0 * math.pi * r**3
        st.inertia[rows] = 0.4 * st.mass[rows] * r**2
        if self._ready:
            self._resize_after_change(np.arange(len(st)))

    def add_wall(self, wall):
        """Add a wall of a registered type (Plane, Cylinder, TriangleMesh); returns its index (events name walls
        by it)."""
        wall_type_of(wall)
        self.materials.index(wall.material)
        self.walls.append(wall)
        self._ready = False
        return len(self.walls) - 1

    def set_wall_angular_speed(self, wall_index, angular_speed):
        """Change a wall's angular speed (rad/s) about its axis, e.g. to spin a drum up after settling."""
        if not math.isfinite(angular_speed):
            raise InputError(f"angular_speed = {angular_speed!r} is invalid: it must be finite (rad/s)")
        wall = self.walls[wall_index]
        if isinstance(wall, Cylinder):
            wall.angular_speed = float(angular_speed)
        else:
            wall.rotation.angular_speed = float(angular_speed)
        if self._ready:
            self._wall_kin[wall_index, K_SPEED] = float(angular_speed)

    def set_wall_angle(self, wall_index, angle):
        """Turn a wall to ``angle`` (rad) about its axis (a run continued from a snapshot starts where it was)."""
        if not math.isfinite(angle):
            raise InputError(f"angle = {angle!r} is invalid: it must be finite (rad)")
        self.walls[wall_index].rotation.angle = float(angle)
        if self._ready:
            self._wall_kin[wall_index, [K_ANGLE, K_COS, K_SIN]] = (float(angle), math.cos(angle), math.sin(angle))
            self._rebuild()  # a mesh turned at once: which particles are near it is found again

    def wall_rotation(self, wall_index):
        """(unit axis, angular speed in rad/s) of a wall's rotation."""
        wall = self.walls[wall_index]
        rot = wall.rotation
        return np.asarray(rot.axis, float), float(rot.angular_speed)

    def wall_angle(self, wall_index):
        """The angle (rad) a wall has turned through about its axis so far."""
        if self._ready:
            return float(self._wall_kin[wall_index, K_ANGLE])
        return float(self.walls[wall_index].rotation.angle)

    def set_wall_floating(self, wall_index, floating):
        """Let a mesh float from now on (a :class:`~millsim.dem.walls.Floating`: mass, free axes, initial rate), or
        hold it where it has got to (None)."""
        wall = self.walls[wall_index]
        if not isinstance(wall, TriangleMesh):
            raise InputError(f"wall {wall_index} ({wall.name!r}) is a {type(wall).__name__}: only a TriangleMesh "
                             f"can float")
        if floating is not None and not isinstance(floating, Floating):
            raise InputError("floating must be a Floating (mass, free axes) or None")
        wall.floating = floating
        if self._ready:
            k = self._wall_kin[wall_index]
            k[K_MASS] = 0.0 if floating is None else floating.mass
            k[K_FREE:K_FREE + 3] = 0.0 if floating is None else np.asarray(floating.free, float)
            k[K_VELOCITY:K_VELOCITY + 3] = 0.0 if floating is None else floating.velocity
            k[K_WORLD_VELOCITY:K_WORLD_VELOCITY + 3] = 0.0  # set from the rate at the next step

    def set_wall_velocity(self, wall_index, velocity):
        """Set a floating mesh's rate of translation (m/s, a 3-vector in its own frame; its held axes keep 0)."""
        wall = self.walls[wall_index]
        if not (isinstance(wall, TriangleMesh) and wall.floating is not None):
            raise InputError(f"wall {wall_index} ({wall.name!r}) does not float: only a TriangleMesh with "
                             f"floating=Floating(...) has a velocity of its own")
        v = self._vec(velocity, 1, "velocity")[0] * np.asarray(wall.floating.free, float)
        wall.floating.velocity = v
        if self._ready:
            self._wall_kin[wall_index, K_VELOCITY:K_VELOCITY + 3] = v

    def wall_shift(self, wall_index):
        """A floating mesh's translation so far (m, 3-vector in its own frame; zero for every other wall)."""
        if self._ready:
            return self._wall_kin[wall_index, K_SHIFT:K_SHIFT + 3].copy()
        return np.zeros(3)

    def wall_velocity(self, wall_index):
        """A floating mesh's rate of translation (m/s, its own frame, at the last half step; zero for every other
        wall)."""
        if self._ready:
            return self._wall_kin[wall_index, K_VELOCITY:K_VELOCITY + 3].copy()
        wall = self.walls[wall_index]
        if isinstance(wall, TriangleMesh) and wall.floating is not None:
            return np.array(wall.floating.velocity, float)
        return np.zeros(3)

    def attach(self, logger, every):
        """Call ``logger(sim)`` every ``every`` seconds of simulated time (at the end of that step)."""
        if not every > 0:
            raise InputError(f"every = {every!r} is invalid: the logger interval must be > 0 (s)")
        self.loggers.append(_Logger(logger, every, None))
        return logger

    def detach(self, logger):
        """Stop calling a logger attached with :meth:`attach`."""
        self.loggers = [lg for lg in self.loggers if lg.callback is not logger]

    @staticmethod
    def _vec(v, n, name):
        if v is None:
            return np.zeros((n, 3))
        arr = np.broadcast_to(np.asarray(v, float), (n, 3)).copy()
        if not np.all(np.isfinite(arr)):
            raise InputError(f"{name} must be finite")
        return arr

    def _check_placement(self, new, tolerance):
        if len(self.state) == 0:  # a whole charge placed at once: every pair, by the engine's own search
            pos, rad = new.position, new.radius
            if pos.shape[0] < 2:
                return
            zlo, zhi = self.periodic_z or (0.0, 0.0)
            start, pj = build_pairs(pos, rad, 0.0, self.periodic_z is not None, zlo, zhi)
            worst = max_overlap_ratio(pos, rad, start, pj, self.periodic_z is not None, zhi - zlo)
        else:  # bodies added to a charge whose contacts already overlap: only the pairs the new bodies are in
            n = len(self.state)
            worst = self._worst_overlap_of(np.arange(n, n + len(new)), np.vstack([self.state.position, new.position]),
                                           np.concatenate([self.state.radius, new.radius]))
        if worst > tolerance:
            raise InputError(f"particles are placed overlapping by {100 * worst:.3g}% of the smaller radius; the "
                             f"tolerance is {100 * tolerance:g}% (placement_tolerance)")

    def _worst_overlap_of(self, rows, position, radius):
        """Largest overlap, over the smaller radius, of the spheres ``rows`` with any other sphere of
        (``position``, ``radius``), across the periodic seam too."""
        from scipy.spatial import cKDTree

        rows = np.asarray(rows, np.int64)
        if rows.size == 0 or position.shape[0] < 2:
            return 0.0
        shifts = [0.0]
        if self.periodic_z is not None:
            period = self.periodic_z[1] - self.periodic_z[0]
            shifts = [0.0, period, -period]
        images = np.vstack([position + [0.0, 0.0, s] for s in shifts])
        owner = np.tile(np.arange(position.shape[0]), len(shifts))
        tree = cKDTree(images)
        worst = 0.0
        reach = radius[rows] + radius.max()
        for k, near in zip(rows, tree.query_ball_point(position[rows], reach)):
            near = np.asarray(near, np.int64)
            near = near[owner[near] != k]
            if near.size:
                gap = np.linalg.norm(images[near] - position[k], axis=1) - radius[k] - radius[owner[near]]
                ratio = -gap / np.minimum(radius[k], radius[owner[near]])
                worst = max(worst, float(ratio.max()))
        return worst

    # ------------------------------------------------------------------ setup
    def stability_time_step(self):
        """The largest stable step (s): Rayleigh time (Hertz) or t_c/5 of the stiffest contact (linear)."""
        return self._time_step_estimates()[1]

    def expect_bodies(self, radius, material):
        """Choose the time step as if spheres of ``radius`` (m) and ``material`` were in the charge too (bodies
        that appear later, such as the fragments of breakage), so that it need not fall during the run."""
        if not (radius > 0 and math.isfinite(radius)):
            raise InputError(f"radius = {radius!r} is invalid: it must be > 0 (m)")
        self.materials.index(material)
        self.expected_bodies.append((float(radius), material))
        if self._ready and self.requested_time_step is None:
            self.time_step = min(self.time_step, float(self._time_step_estimates()[0]))

    def _time_step_estimates(self):
        """(recommended, stability bound) in s, from the normal law's entry in the registry."""
        st = self.state
        dens, youngs, poisson = self.materials.property_arrays()
        _, rest, _, _, kn = self.materials.tables()
        y_eff, _ = pair_property_tables(youngs, poisson)
        radius, mass, material = st.radius, st.mass, st.material
        if self.expected_bodies:
            r = np.array([b[0] for b in self.expected_bodies])
            m = np.array([self.materials.index(b[1]) for b in self.expected_bodies], np.int64)
            radius, material = np.concatenate([radius, r]), np.concatenate([material, m])
            mass = np.concatenate([mass, dens[m] * 4.0 / 3.0 * math.pi * r**3])
        inputs = TimeStepInputs(radius, mass, material, [self.materials.index(w.material) for w in self.walls],
                                dens, youngs, poisson, rest, kn, y_eff, self.contact.characteristic_velocity,
                                self.time_step_fraction)
        return NORMAL_LAWS[self.contact.normal].time_steps(inputs)

    def _setup(self):
        st = self.state
        if len(st) == 0:
            raise InputError("the simulation has no particles: add_particles before run")
        names = list(self.materials.materials)
        self.materials.check_pairs([names[m] for m in np.unique(st.material)], [w.material for w in self.walls])
        recommended, bound = self._time_step_estimates()
        if self.requested_time_step is not None:
            if self.requested_time_step > bound:
                raise InputError(f"time_step = {self.requested_time_step:.4g} s is above the stability bound "
                                 f"{bound:.4g} s ({NORMAL_LAWS[self.contact.normal].bound_name}); "
                                 f"use at most {bound:.4g} s (recommended {recommended:.4g} s)")
            self.time_step = float(self.requested_time_step)
        else:
            self.time_step = float(recommended)
        self.skin = float(self.requested_skin) if self.requested_skin is not None else default_skin(
            st.radius, [r for r, _ in self.expected_bodies])
        dens, youngs, poisson = self.materials.property_arrays()
        y_eff, g_eff = pair_property_tables(youngs, poisson)
        gamma, rest, mu, mur, kn = self.materials.tables(self.contact)
        contact = ContactTables(y_eff, g_eff, gamma, rest, mu, mur, kn, self.contact.as_array())
        self._law = self.contact.law_choice()  # the step loop is compiled for it
        zlo, zhi = self.periodic_z or (0.0, 0.0)
        box = Box(self.periodic_z is not None, zlo, zhi - zlo)
        self.model = Model(self.gravity, contact, self._setup_walls(), box)
        self.n_threads = numba.get_num_threads()
        n = len(st)
        # empty pools: no owner yet, the first rebuild lays them out
        self._pairs = PairContacts(np.zeros(n + 1, np.int64), np.zeros(0, np.int32), *empty_pool(N_HIST),
                                   np.zeros(2, np.int64), st.position.copy(), np.ones(1))
        self._wall_contacts = WallContacts(np.zeros(0, np.int64), np.zeros(0, np.int32),
                                           *empty_pool(WALL_POOL_WIDTH, min_free=WALL_POOL_MIN_FREE),
                                           np.zeros(2, np.int64), self.wall_slots, np.zeros(len(self.walls)),
                                           np.zeros(1, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int8))
        self._buffers = StepBuffers(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(1, np.int64), np.zeros(0, np.int64),
                                    np.zeros((0, 0, 3)), np.zeros((0, 0, 3)))
        self._ready = True
        self._rebuild(first=True)

    def _setup_walls(self):
        """The walls as the kernels see them (WallGeometry), each packed by its registered type; the walls'
        kinematics and accumulated loads start afresh."""
        types, geom, kin, mats, rho = [], [], [], [], []
        mesh_tris, mesh_meta, grid_starts, grid_tris = [], [], [], []
        tri_offset = 0
        grid_offset = 0
        grid_entries = 0
        r_max = float(self.state.radius.max())
        # the mesh grids' finest level serves the smallest body, expected ones (fragments) included
        r_min = min([float(self.state.radius.min())] + [r for r, _ in self.expected_bodies])
        self._walls_r_max = r_max  # the largest body the mesh grids and periodic images were built for
        self._walls_skin = self._wall_list_skin()  # the skin the meshes' list grids were built for
        for w in self.walls:
            kind = wall_type_of(w)
            packed = kind.pack(w, self.periodic_z, r_max, r_min, self._walls_skin)
            if packed.triangles is not None:
                packed.geom[G_MESH] = len(mesh_meta)  # the mesh's first (finest) grid row
                for meta, start, tris in packed.grid:
                    meta[M_OFFSET] = grid_offset
                    mesh_meta.append(meta)
                    # each grid's cell starts index the concatenated cell lists, in which its own come after
                    # those of the grids before it
                    grid_starts.append(start + grid_entries)
                    grid_tris.append(tris + tri_offset)
                    grid_offset += start.size
                    grid_entries += tris.size
                mesh_tris.append(packed.triangles)
                tri_offset += len(packed.triangles)
            types.append(kind.code)
            geom.append(packed.geom)
            rho.append(packed.radial_extent)
            kin.append(packed.kinematics)
            mats.append(self.materials.index(w.material))
        self._wall_kin = np.array(kin).reshape(-1, N_KIN)
        nw = len(self.walls)
        self.wall_force = np.zeros((nw, 3))
        self.wall_torque = np.zeros((nw, 3))
        self.wall_impulse = np.zeros((nw, 3))
        self.wall_angular_impulse = np.zeros((nw, 3))
        self.wall_work = np.zeros(nw)
        return WallGeometry(
            np.array(types, np.int64), np.array(geom).reshape(-1, N_GEOM), np.array(mats, np.int64),
            np.array(rho, float).reshape(-1, 2),
            np.vstack(mesh_tris) if mesh_tris else np.zeros((1, N_TRI)),
            np.vstack(mesh_meta) if mesh_meta else np.zeros((1, N_META)),
            np.concatenate(grid_starts) if grid_starts else np.zeros(2, np.int64),
            np.concatenate(grid_tris) if grid_tris else np.zeros(1, np.int64))

    # ------------------------------------------------------------------ neighbour list and reordering
    def _rebuild(self, first=False, in_run=False):
        st = self.state
        n = len(st)
        zlo, zhi = self.periodic_z or (0.0, 0.0)
        if self.periodic_z is not None:
            wrap_into_period(st.position, 2, zlo, zhi - zlo)
        if first or self.n_rebuilds % self.sort_every == 0:
            self._sort_for_locality()
        new_index = self._pending_index
        same_order = new_index is None
        if same_order:
            new_index = np.arange(n, dtype=np.int64)
        self._pending_index = None
        # pairs: the new list takes the contacts of the old one, the pool is laid out again per chunk
        old = self._pairs
        skins = self.particle_skins() if self.skin_by_speed else None
        start, pj = build_pairs(st.position, st.radius, self.skin, self.periodic_z is not None, zlo, zhi,
                                self._expected_pairs(new_index, same_order), skins)
        src, flip = map_pairs(old.start, old.j, old.row, new_index, start, pj)
        chunks = _balanced_chunks(start, self.n_threads)
        # free rows for the pairs that may start touching within a step or two (a bed placed
        # touching starts them all at once), where the headroom does not already hold them
        imminent = imminent_pair_contacts(st.position, st.velocity, st.radius, start, pj, src, chunks,
                                          IMMINENT_GAP_SKINS * self.skin, IMMINENT_STEPS * self.time_step,
                                          self.periodic_z is not None, zhi - zlo)
        pool = relayout(src, flip, start[chunks], old.hist, old.touch, ANTISYMMETRIC_COLUMNS, imminent,
                        PAIR_POOL_MIN_FREE)
        # a particle with its own skin s_i may move s_i / 2 before the next rebuild
        weight = np.ones(1) if skins is None else (self.skin / skins) ** 2
        self._pairs = PairContacts(start, pj, *pool, chunks, st.position.copy(), weight)
        # walls: only particles that can reach a wall before the next rebuild get slots; a particle with its own
        # skin s_i reaches (s_i - skin) / 2 farther, as if its radius were that much larger
        reach_radius = st.radius if skins is None else st.radius + 0.5 * (skins - self.skin)
        old = self._wall_contacts
        ns = self.wall_slots
        # a skin widened since the walls were packed outgrows their list grids: the grids are searched instead
        lists_cover = self._wall_list_skin() <= self._walls_skin
        near = near_wall_particles(st.position, reach_radius, self.skin, self.model.walls, self._wall_kin,
                                   lists_cover)
        near_pos = np.full(n, -1, np.int64)
        near_pos[near] = np.arange(near.size)
        src = np.full(near.size * ns, -1, np.int64)
        slot_wall = np.full(near.size * ns, -1, np.int32)
        self.wall_contacts_lost += map_wall_slots(old.near, old.slot_wall, old.slot_row, new_index, near_pos, ns,
                                                  src, slot_wall)
        n_chunks = max(1, min(near.size, 8 * self.n_threads))
        # np.linspace(0, near.size, n_chunks + 1) truncated, without its cost
        wall_chunks = (np.arange(n_chunks + 1) * (near.size / n_chunks)).astype(np.int64)
        wall_chunks[-1] = near.size
        # a free row per near particle without a wall contact, where the headroom does not hold them: a bed
        # landing on a floor starts all its wall contacts at once
        imminent = imminent_wall_contacts(src, wall_chunks, ns)
        pool = relayout(src, np.zeros(src.size, np.int8), wall_chunks * ns, old.hist, old.touch, np.zeros(0, np.int64),
                        imminent, WALL_POOL_MIN_FREE)
        lists = mesh_triangle_lists(st.position, reach_radius, self.skin, near, self.model.walls, self._wall_kin,
                                    self.periodic_z is not None, zlo, zhi - zlo,
                                    self.mesh_triangle_lists and lists_cover)
        self._wall_contacts = WallContacts(near, slot_wall, *pool, wall_chunks, ns, self._wall_kin[:, K_ANGLE].copy(),
                                           *lists)
        self._wall_kin[:, K_SHIFT_BUILT:K_SHIFT_BUILT + 3] = self._wall_kin[:, K_SHIFT:K_SHIFT + 3]
        buf_start, buf_first = buffer_windows(start, pj, chunks)
        force, torque = self._buffers.force, self._buffers.torque
        rows = int(buf_start[-1])
        spare = n // BUFFER_SPARE_DIVISOR
        if not rows <= force.shape[0] <= rows + 2 * spare:
            # a buffer with room enough, and not much more, is kept: its rows beyond the state's are zero (each
            # step empties what it wrote, and each run empties them once), whatever the windows were
            force, torque = np.zeros((rows + spare, 3)), np.zeros((rows + spare, 3))
        nw = max(len(self.walls), 1)
        self._buffers = StepBuffers(force, torque, buf_start, buf_first, np.zeros((n_chunks, nw, 3)),
                                    np.zeros((n_chunks, nw, 3)))
        self._share_force_buffer()
        self.n_rebuilds += 1
        if not in_run:
            self.rebuilds_by_cause["set_up_or_changed"] += 1

    def particle_skins(self):
        """Each particle's skin for the next list build with ``skin_by_speed`` (m): skin clip(|v_i| / v_ref, 1, 2),
        with v_ref = max(v_max / 2, v_90) from the speeds now (v_90: their 90th percentile, numpy's linear quantile;
        computed by :func:`millsim.dem.neighbor.skins_by_speed`); None while no particle is faster than v_ref (all
        have the skin).

        A pair is listed within r_i + r_j + (s_i + s_j) / 2 and the list holds while each particle moves less than
        s_i / 2: the fastest bodies (a mill's cataracting stream, where neighbours are few) get the wider skins, the
        dense charge keeps its short lists, and at most a tenth of the particles are wider (a bed falling as one
        keeps the one skin). At most twice the skin: a mesh's triangle lists take a periodic end's image for centres
        within one skin of it, which covers a move of s_i / 2.
        """
        skins = skins_by_speed(self.state.velocity, self.skin, SKIN_BY_SPEED_CAP, SKIN_BY_SPEED_QUANTILE)
        return skins if skins.size else None

    def _wall_list_skin(self):
        """The skin the meshes' list grids must cover: a particle with its own skin reaches (s_i - skin) / 2 beyond
        its radius plus the skin, at most (SKIN_BY_SPEED_CAP - 1) / 2 skins more."""
        return self.skin * (0.5 * (1.0 + SKIN_BY_SPEED_CAP) if self.skin_by_speed else 1.0)

    def _expected_pairs(self, new_index, same_order=False):
        """Each particle's pairs in the last list, in the new order (the mean for new particles): they
        size the one-pass search. None before the first list. ``same_order``: ``new_index`` is the
        identity (no particle moved in memory), as for most rebuilds."""
        old_counts = np.diff(self._pairs.start)
        if old_counts.size == 0 or self._pairs.j.size == 0 or old_counts.size != new_index.size:
            return None
        if same_order:
            return old_counts.astype(np.float64)
        expected = np.full(len(self.state), old_counts.mean())
        kept = new_index >= 0
        expected[new_index[kept]] = old_counts[kept]
        return expected

    def _sort_for_locality(self):
        """Reorder particles along a coarse cell grid so that neighbours sit close in memory."""
        st = self.state
        n = len(st)
        if n < 2:
            return
        h = 4.0 * float(np.median(st.radius)) + self.skin
        cell = np.floor((st.position - bounding_box(st.position)[0]) / h).astype(np.int64)
        dims = cell.max(axis=0) + 1
        key = (cell[:, 2] * dims[1] + cell[:, 1]) * dims[0] + cell[:, 0]
        order = np.argsort(key, kind="stable")
        if np.all(order == np.arange(n)):
            return
        old_to_new = np.empty(n, np.int64)
        old_to_new[order] = np.arange(n)
        self._reindex(order, old_to_new, rebuild=False)

    def _reindex(self, index, old_to_new, rebuild=True):
        """Apply a reordering/removal to the particles; contacts follow at the next rebuild."""
        self.state.take(index)
        if self._ready:
            prev = self._pending_index
            self._pending_index = old_to_new if prev is None else np.where(prev >= 0, old_to_new[np.maximum(prev, 0)], -1)
            if rebuild:
                self._rebuild()

    def _resize_after_change(self, old_index):
        """After particles were added or resized in a set-up simulation: a smaller body lowers the time step (an
        explicit ``time_step`` stays, and is checked at the next run), a larger one widens the walls' search
        reach (their accumulated force, torque and work carried over), and the neighbour list is rebuilt with
        every contact kept."""
        prev = self._pending_index
        self._pending_index = np.arange(old_index.size, dtype=np.int64) if prev is None else prev
        if self.requested_time_step is None:
            self.time_step = min(self.time_step, float(self._time_step_estimates()[0]))
        if float(self.state.radius.max()) > self._walls_r_max:
            kept = (self.wall_force, self.wall_torque, self.wall_impulse, self.wall_angular_impulse, self.wall_work)
            turning = self._wall_kin[:, K_SPEED:].copy()  # speed, angle, cos, sin: the walls turn on where they were
            self.model = self.model._replace(walls=self._setup_walls())
            self._wall_kin[:, K_SPEED:] = turning
            (self.wall_force, self.wall_torque, self.wall_impulse, self.wall_angular_impulse, self.wall_work) = kept
        self._rebuild()

    # ------------------------------------------------------------------ running
    def run(self, duration=None, steps=None):
        """Advance by ``duration`` seconds (or a number of ``steps``)."""
        if not self._ready:
            self._setup()
        dt = self.time_step
        if steps is None:
            if duration is None or not duration >= 0:
                raise InputError(f"duration = {duration!r} is invalid: it must be >= 0 (s)")
            steps = int(round(duration / dt))
        end_step = self.step + int(steps)
        for lg in self.loggers:
            if lg.next_step is None:
                lg.next_step = self.step + max(1, int(round(lg.every_steps / dt)))
        while self.step < end_step:
            target = end_step
            for lg in self.loggers:
                target = min(target, lg.next_step)
            target = min(target, self.step + self.check_every - (self.step % self.check_every))
            self._advance(target - self.step)
            if self.step % self.check_every == 0:
                self._check_stability()
            for lg in self.loggers:
                if self.step >= lg.next_step:
                    lg.callback(self)
                    lg.next_step += max(1, int(round(lg.every_steps / dt)))

    def _advance(self, n_steps):
        st = self.state
        done_total = 0
        counters = np.zeros(N_COUNTERS, np.int64)
        # the step leaves the per-chunk force buffers zero (finish_step) but the first, which holds the state's
        # forces; a state restored from elsewhere (an older checkpoint) may not have, so they are set once per
        # call, not per step
        self._share_force_buffer()
        self._buffers.force[len(st):].fill(0.0)
        self._buffers.torque[len(st):].fill(0.0)
        while done_total < n_steps:
            # the particle arrays are replaced by sorting and removal, so their view is taken per block
            particles = Particles(st.position, st.velocity, st.angular_velocity, st.force, st.torque, st.radius,
                                  st.mass, st.inertia, st.material, st.fixed, st.particle_id)
            loads = WallLoads(self._wall_kin, self.wall_force, self.wall_torque, self.wall_impulse,
                              self.wall_angular_impulse, self.wall_work)
            done, reason, n_ev = run_block(n_steps - done_total, self.time_step, self.time, self.skin, self.model,
                                           self._law, particles, self._pairs, self._wall_contacts, loads, self._buffers,
                                           self._event_buffer, 0, counters, self._kernel_seconds, self._profile)
            done_total += done
            self.step += done
            self.time += done * self.time_step
            if n_ev:
                self._emit(self._event_buffer[:n_ev])
            if reason in (STOP_EVENTS_FULL, STOP_FLUSH_AND_REBUILD) and n_ev == self._event_buffer.shape[0]:
                # only a full scan that filled the buffer can have left ended contacts uncollected
                self._flush_pending_events()
            if reason == STOP_NAN:
                raise SimulationUnstable(self._instability_message("a position or velocity became NaN"))
            if reason in (STOP_REBUILD, STOP_FLUSH_AND_REBUILD):
                t0 = time.perf_counter()
                self._rebuild(in_run=True)
                if self._profile:
                    self._kernel_seconds[T_REBUILD] += time.perf_counter() - t0
        dropped_walls, dropped_pairs = int(counters[C_WALL_CONTACTS_DROPPED]), int(counters[C_PAIR_CONTACTS_DROPPED])
        self.wall_contact_overflow += dropped_walls
        self.pair_contacts_dropped += dropped_pairs
        if dropped_pairs:
            warnings.warn(f"by t = {self.time:.6g} s {dropped_pairs} pair contacts found no free history row: more "
                          f"started in one step than the pool held. Their forces were computed for that step from a "
                          f"spare row, their histories (tangential and rolling springs, energies) started one step "
                          f"late, at the rebuild that made rows for them; pair_contacts_dropped counts them",
                          RuntimeWarning, stacklevel=3)
        if dropped_walls:
            warnings.warn(f"by t = {self.time:.6g} s {dropped_walls} wall contacts found no free history row or wall "
                          f"slot and were skipped for a step: more started at once than the pool held (a row is made "
                          f"for them at the next step's rebuild), or a particle touched more walls or triangles than "
                          f"wall_slots = {self.wall_slots}. Their forces started late; wall_contact_overflow counts "
                          f"them", RuntimeWarning, stacklevel=3)
        self.event_full_scans += int(counters[C_EVENT_FULL_SCANS])
        for name, c in (("displacement", C_REBUILD_DISPLACEMENT), ("wall_motion", C_REBUILD_WALL_MOTION),
                        ("pair_pool", C_REBUILD_PAIR_POOL), ("wall_pool", C_REBUILD_WALL_POOL)):
            self.rebuilds_by_cause[name] += int(counters[c])

    def _emit(self, rows):
        rows = rows.copy()
        if self.periodic_z is not None:
            zlo, zhi = self.periodic_z
            rows[:, EV_Z] = zlo + np.mod(rows[:, EV_Z] - zlo, zhi - zlo)
        self.events.append(rows)

    def _flush_pending_events(self):
        while True:
            k = collect_events(self._pairs, self._wall_contacts, self.state.particle_id, self.state.mass, self.time,
                               self._event_buffer)
            if k:
                self._emit(self._event_buffer[:k])
            if k < self._event_buffer.shape[0]:
                return

    def _check_stability(self):
        st = self.state
        if not (np.all(np.isfinite(st.position)) and np.all(np.isfinite(st.velocity))):
            raise SimulationUnstable(self._instability_message("a position or velocity became NaN"))
        zlo, zhi = self.periodic_z or (0.0, 0.0)
        worst = max_overlap_ratio(st.position, st.radius, self._pairs.start, self._pairs.j,
                                  self.periodic_z is not None, zhi - zlo)
        if worst > self.max_overlap_fraction:
            raise SimulationUnstable(self._instability_message(
                f"a pair overlap reached {100 * worst:.3g}% of the smaller radius "
                f"(max_overlap_fraction = {100 * self.max_overlap_fraction:g}%)"))

    def _instability_message(self, cause):
        recommended, bound = self._time_step_estimates()
        return (f"simulation unstable at t = {self.time:.6g} s (step {self.step}): {cause}. Time step "
                f"{self.time_step:.4g} s; try {0.5 * min(self.time_step, recommended):.4g} s, or stiffer contacts if "
                f"the overlaps are too large. Results up to this point are kept (events, loggers, state).")

    # ------------------------------------------------------------------ measures
    def kinetic_energy(self):
        st = self.state
        return float(0.5 * np.sum(st.mass * np.sum(st.velocity**2, axis=1))
                     + 0.5 * np.sum(st.inertia * np.sum(st.angular_velocity**2, axis=1)))

    def potential_energy(self):
        """Gravitational potential energy -sum m g . x (J), relative to the origin."""
        st = self.state
        return float(-np.sum(st.mass * (st.position @ self.gravity)))

    def contact_work_in_progress(self):
        """Energy (J) dissipated or stored so far by contacts that have not ended (not yet events)."""
        if not self._ready:
            return 0.0
        cols = [H_E_NORMAL, H_E_TANGENTIAL, H_E_ROLLING]
        pairs, walls = self._pairs, self._wall_contacts
        return float(pairs.hist[pairs.touch != TOUCH_NONE][:, cols].sum()
                     + walls.hist[walls.touch != TOUCH_NONE][:, cols].sum())

    def n_contacts(self):
        return int(np.count_nonzero(self._pairs.touch)) + int(np.count_nonzero(self._wall_contacts.touch))

    def max_overlap(self):
        """Largest pair overlap now, as a fraction of the smaller radius (0 before the first step)."""
        if not self._ready:
            return 0.0
        zlo, zhi = self.periodic_z or (0.0, 0.0)
        return float(max_overlap_ratio(self.state.position, self.state.radius, self._pairs.start, self._pairs.j,
                                       self.periodic_z is not None, zhi - zlo))

    def near_wall_count(self):
        """Particles listed as able to reach a wall before the next neighbour rebuild."""
        return int(self._wall_contacts.near.size) if self._ready else 0

    @property
    def profile(self):
        """True: the step loop times each kernel (about 1 microsecond per kernel call); see :meth:`kernel_profile`."""
        return self._profile

    @profile.setter
    def profile(self, on):
        if not isinstance(on, (bool, np.bool_)):
            raise InputError(f"profile = {on!r} is invalid: it must be True or False")
        self._profile = bool(on)

    def kernel_profile(self):
        """Seconds spent so far in each part of the step loop while ``profile`` was on: pair forces, wall forces,
        events, integration, neighbour rebuilds."""
        names = {T_PAIRS: "pairs", T_WALLS: "walls", T_EVENTS: "events", T_INTEGRATION: "integration",
                 T_REBUILD: "rebuild"}
        return {names[k]: float(self._kernel_seconds[k]) for k in range(N_TIMERS)}

    def memory_bytes(self):
        """Bytes held in particle, neighbour, history and buffer arrays (the forces the state shares with the
        first force buffer counted once)."""
        arrays = [a for a in (*self._pairs, *self._wall_contacts, self._buffers.force, self._buffers.torque)
                  if isinstance(a, np.ndarray)]
        shared = self.state.force.nbytes + self.state.torque.nbytes if self._forces_shared() else 0
        return self.state.nbytes() + sum(a.nbytes for a in arrays) - shared

    def _forces_shared(self):
        """Whether the state's force and torque are the first chunk's buffer rows, by address: a pickled simulation
        comes back with its buffers as views of arrays of their own, so ``base`` would not say."""
        st, buf = self.state, self._buffers
        if buf is None or buf.force.shape[0] < len(st) or len(st) == 0:
            return False
        return (st.force.ctypes.data == buf.force.ctypes.data and st.torque.ctypes.data == buf.torque.ctypes.data
                and st.force.strides == buf.force.strides and st.torque.strides == buf.torque.strides)

    def _share_force_buffer(self):
        """Make the state's force and torque the first chunk's buffer (a view of it), their values kept.

        Within a block the state's forces are not read: the first half-kick takes them and empties them
        (``first_half``), the step sums the chunks' buffers, and the block's last step stores the sum back
        (``finish_step``). So buffer 0 can hold them, 48 B per particle less. Sorting, removal or a restored
        checkpoint give the state arrays of its own; they are shared again here, at each rebuild and run.
        """
        st, buf = self.state, self._buffers
        n = len(st)
        if buf.force.shape[0] < n or n == 0 or self._forces_shared():
            return
        buf.force[:n] = st.force
        buf.torque[:n] = st.torque
        st.force, st.torque = buf.force[:n], buf.torque[:n]


def _balanced_chunks(pair_start, n_chunks):
    """Split particles into ``n_chunks`` ranges with about equal numbers of pairs (and particles)."""
    n = pair_start.size - 1
    if n == 0:
        return np.zeros(2, np.int64)
    return np.unique(_work_bounds(pair_start, n_chunks))


@njit(cache=True)
def _work_bounds(pair_start, n_chunks):
    """The first particle of each of ``n_chunks`` equal shares of the work, the pairs plus one unit per particle
    (work_i = pair_start[i] + i): the targets k W / n_chunks as ``np.linspace`` makes them, each found as
    ``np.searchsorted`` (left) would find it in the work's array, without making it."""
    n = pair_start.size - 1
    total = float(pair_start[n] + n)
    step = total / n_chunks
    bounds = np.empty(n_chunks + 1, np.int64)
    for k in range(n_chunks + 1):
        target = total if k == n_chunks else k * step
        lo, hi = 0, n + 1
        while lo < hi:
            mid = (lo + hi) // 2
            if float(pair_start[mid] + mid) < target:
                lo = mid + 1
            else:
                hi = mid
        bounds[k] = lo
    bounds[0], bounds[n_chunks] = 0, n
    return bounds
