"""From a :class:`~millsim.case.schema.Case` to a ready DEM simulation of the mill, at rest."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from millsim._validation import InputError
from millsim.bodies import body_type
from millsim.case.schema import Case
from millsim.constants import G
from millsim.dem import ContactModel, Materials, Plane, Rotation, Simulation, TriangleMesh
from millsim.geometry import cone_end_mesh, lifter_liner_profile, profile_mesh, wave_liner_profile
from millsim.mill.charge import (
    ball_counts,
    bed_solid_volume,
    place_on_lattice,
    place_randomly,
    rock_sizes_equal_mass_per_log_size,
)

BYTES_PER_PARTICLE = 1000  # what the engine holds per particle, with room (500-700 B measured, VALIDATION.md)
LOOSE_SOLIDS_FRACTION = 0.25  # random placement fits a bed up to about this solids fraction of the disc
from millsim.mill.drum import DrumSpinUp


@dataclass
class MillModel:
    """A built mill: the simulation, which walls turn with the drum, and what the charge came out as."""

    case: Case
    sim: Simulation
    drum_walls: list = field(default_factory=list)  # wall indices that rotate with the drum (liner, end walls)
    length: float = 0.0  # simulated length of the belly (m)
    ball_filling: float = 0.0  # achieved J_b
    ore_filling: float = 0.0  # achieved ore bed filling
    z_belly: float = 0.0  # where the belly starts along the axis (the feed cone's length; 0: flat ends)
    breakage: object = None  # millsim.breakage.in_dem.DemBreakage with a [breakage] section

    @property
    def angular_speed(self):
        return self.case.angular_speed()

    @property
    def length_scale(self):
        """Full mill length over simulated length: the factor from slice power to mill power (1 with cone ends,
        which are simulated whole)."""
        return self.case.mill.length / self.length

    def update_fillings(self):
        """Set ball_filling and ore_filling from the bodies now in the simulation (bed volume at the case's
        porosity over the simulated drum volume)."""
        from millsim.bodies import BALL, ROCK

        st = self.sim.state
        bed = math.pi * self.case.mill.diameter**2 / 4 * self.length * (1 - self.case.charge.porosity)
        vol = 4.0 / 3.0 * math.pi * st.radius**3
        self.ball_filling = float(vol[st.particle_type == BALL].sum() / bed)
        self.ore_filling = float(vol[st.particle_type == ROCK].sum() / bed)

    def start_rotation(self, spin_up=0.0):
        """Turn the drum walls at the case's speed, at once or ramped up linearly over ``spin_up`` (s)."""
        if spin_up > 0:
            ramp = DrumSpinUp(self.drum_walls, self.angular_speed, spin_up, self.sim.time)
            ramp(self.sim)
            self.sim.attach(ramp, every=spin_up / 100)
            return
        for w in self.drum_walls:
            self.sim.set_wall_angular_speed(w, self.angular_speed)


def check_liner_stl(mesh, length, periodic, tol=1e-6):
    """An STL liner may be open only where a periodic slice ends (z = 0 and z = L); anything else is a hole."""
    tri = mesh.triangles()[:, :9].reshape(-1, 3, 3)
    faces = np.arange(tri.shape[0] * 3).reshape(-1, 3)
    key = np.round(tri.reshape(-1, 3) / max(tol, 1e-12)).astype(np.int64)
    _, vid = np.unique(key, axis=0, return_inverse=True)
    f = vid.ravel()[faces]
    edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    uniq, counts = np.unique(edges, axis=0, return_counts=True)
    open_edges = uniq[counts == 1]
    if open_edges.size == 0:
        return
    verts = tri.reshape(-1, 3)[np.unique(vid, return_index=True)[1]]
    z = verts[open_edges][..., 2]
    at_ends = np.all((np.abs(z) < 1e-6 * length + tol) | (np.abs(z - length) < 1e-6 * length + tol), axis=1)
    if periodic and np.all(at_ends):
        return
    raise InputError(f"liner.stl is open: {int((~at_ends).sum()) if periodic else len(open_edges)} edge(s) belong to "
                     f"one triangle only{' away from the slice ends z = 0 and z = L' if periodic else ''}; "
                     f"close the mesh (a full-length mill also needs no open ends: end walls are added)")


def build_mill(case: Case, place_charge=True) -> MillModel:
    """The DEM simulation of ``case``: materials, liner (turning about +z), end walls and (``place_charge``) the
    charge, placed at random or on a lattice (``charge.placement``). Without the charge the simulation has walls
    only: a run continued from a snapshot adds its bodies."""
    mill, liner, charge = case.mill, case.liner, case.charge
    length = case.simulated_length()
    periodic = mill.slice_length is not None
    mats = Materials()
    for name, m in case.materials.items():
        mats.add(name, m.density, m.youngs_modulus, m.poisson_ratio)
    for p in case.contacts:
        mats.set_pair(p.pair[0], p.pair[1], p.restitution, p.friction, p.rolling_friction)
    cm = case.contact_model
    contact = ContactModel(cm.normal, rolling=cm.rolling, damping=cm.damping,
                           characteristic_velocity=cm.characteristic_velocity,
                           tangential_stiffness_ratio=cm.tangential_stiffness_ratio,
                           rolling_damping=cm.rolling_damping, limit_force=cm.limit_force,
                           wall_rolling=cm.wall_rolling, tangential_cap=cm.tangential_cap)
    sim = Simulation(mats, contact, gravity=(0.0, -G, 0.0),
                     periodic_z=(0.0, length) if periodic else None, time_step_fraction=case.run.time_step_fraction)
    drum = []
    z0 = mill.cone_length if mill.has_cones and not periodic else 0.0
    n_z = max(1, int(round(length / 0.05)))
    if liner.type in ("lifters", "wave"):
        wall = profile_mesh(liner_profile(case), length, liner.material, n_z=n_z, z0=z0)
        r_inner = mill.diameter / 2 - (liner.height if liner.count else 0.0)
    else:
        if not liner.stl.is_file():
            raise InputError(f"liner.stl = {str(liner.stl)!r} does not exist")
        wall = TriangleMesh.from_stl(liner.stl, liner.material, rotation=Rotation((0, 0, 0), (0, 0, 1), 0.0),
                                     scale=1e-3 if liner.stl_units == "mm" else 1.0)
        check_liner_stl(wall, length, periodic)
        rho = np.hypot(wall.vertices[:, 0], wall.vertices[:, 1])
        r_inner = float(rho.min())
    drum.append(sim.add_wall(wall))
    if not periodic and mill.has_cones:
        # conical heads, closed at the trunnions; they turn with the drum
        for z_shell, toward in ((z0, -1), (z0 + length, +1)):
            drum.append(sim.add_wall(cone_end_mesh(mill.diameter, mill.trunnion_diameter, mill.cone_length, z_shell,
                                                   toward, liner.material)))
    elif not periodic:
        for point, normal in (((0, 0, 0), (0, 0, 1)), ((0, 0, length), (0, 0, -1))):
            drum.append(sim.add_wall(Plane(point, normal, liner.material, rotation=Rotation((0, 0, 0), (0, 0, 1), 0.0),
                                           name="end wall")))
    if not place_charge:
        model = MillModel(case, sim, drum, length, 0.0, 0.0, z_belly=z0)
        model.breakage = attach_breakage(model)
        return model
    check_charge_size(case)
    rng = np.random.default_rng(case.run.seed)
    diam, material, kind = [], [], []
    if charge.ball_filling > 0:
        n = ball_counts(bed_solid_volume(charge.ball_filling, charge.porosity, mill.diameter, length),
                        charge.ball_sizes, charge.fractions)
        for d, k in zip(charge.ball_sizes, n):
            diam += [d] * int(k)
            material += [charge.ball_material] * int(k)
            kind += ["ball"] * int(k)
    if charge.ore_filling > 0:
        rocks = rock_sizes_equal_mass_per_log_size(bed_solid_volume(charge.ore_filling, charge.porosity,
                                                                    mill.diameter, length), *charge.ore_size_range, rng)
        diam += rocks.tolist()
        material += [charge.ore_material] * rocks.size
        kind += ["rock"] * rocks.size
    if not diam:
        raise InputError("the charge is empty: raise charge.ball_filling or charge.ore_filling")
    diam = np.asarray(diam)
    placement = charge.placement
    if placement == "auto":
        solids = float(np.sum(math.pi * diam**3 / 6.0)) / (math.pi * r_inner**2 * length)
        placement = "random" if solids <= LOOSE_SOLIDS_FRACTION else "lattice"
    place = place_randomly if placement == "random" else place_on_lattice
    pos = place(diam, r_inner, length, rng, periodic=periodic)
    pos[:, 2] += z0  # the charge starts in the belly
    material = np.asarray(material)
    kind = np.asarray(kind)
    for m in dict.fromkeys(material.tolist()):
        for k in ("ball", "rock"):
            sel = (material == m) & (kind == k)
            if sel.any():
                sim.add_particles(pos[sel], diam[sel] / 2, m, particle_type=body_type(k))
    model = MillModel(case, sim, drum, length, z_belly=z0)
    model.update_fillings()
    model.breakage = attach_breakage(model)
    return model


class LinerClearance:
    """How far (m) spheres at ``points`` of ``radius`` reach into the liner or past the belly's ends (a picklable
    :func:`liner_penetration` for the fragments of breakage)."""

    def __init__(self, model):
        self.model = model

    def __call__(self, points, radius):
        return liner_penetration(self.model, points, radius)


def attach_breakage(model: MillModel):
    """Breakage inside the DEM for the case's [breakage] section (None without one), attached to the simulation."""
    from millsim.bodies import BALL, ROCK
    from millsim.breakage.in_dem import BreakageSettings, DemBreakage, MaterialBreakage

    b = model.case.breakage
    if b is None:
        return None
    case = model.case
    ores = {}
    for material, name in b.ores.items():
        try:
            ores[material] = MaterialBreakage.from_library(material, name, elastic_threshold=b.elastic_threshold,
                                                      abrasion_rate=b.abrasion_rate)
        except InputError as err:
            raise InputError(f"breakage.ores.{material}: {err}") from None
    moduli = {m: mat.split_modulus for m, mat in case.materials.items() if mat.real_youngs_modulus is not None}
    moduli.update({m: (y, case.materials[m].poisson_ratio) for m, y in b.moduli.items()})
    seed = int(np.random.SeedSequence([case.run.seed, 2]).generate_state(1)[0])  # its own stream of the case seed
    settings = BreakageSettings(ores, b.min_fragment_size or case.charge.ore_size_range[0], b.energy_measure, b.split,
                                b.damage_model, b.minimum_energy, b.absorption_efficiency, b.qualified_size,
                                b.interval, moduli, seed)
    return DemBreakage(model.sim, settings, rock_type=ROCK, ball_type=BALL, clearance=LinerClearance(model),
                       top_size_m=case.charge.ore_size_range[1])


def estimated_body_count(case: Case):
    """Balls and rocks the charge of ``case`` will hold (rocks: the expected count of the equal-mass-per-log-size
    distribution, whose mean body volume is pi/6 * 3 ln(d_max/d_min) / (d_min^-3 - d_max^-3))."""
    mill, charge = case.mill, case.charge
    length = case.simulated_length()
    n = 0.0
    if charge.ball_filling > 0:
        n += float(ball_counts(bed_solid_volume(charge.ball_filling, charge.porosity, mill.diameter, length),
                               charge.ball_sizes, charge.fractions).sum())
    if charge.ore_filling > 0:
        lo, hi = charge.ore_size_range
        mean_d3 = lo**3 if math.isclose(lo, hi) else 3 * math.log(hi / lo) / (lo**-3 - hi**-3)
        n += bed_solid_volume(charge.ore_filling, charge.porosity, mill.diameter, length) / (math.pi / 6 * mean_d3)
    return int(round(n))


def check_charge_size(case: Case, memory_bytes=None):
    """Refuse, before anything is allocated, a charge whose particles would not fit in memory (``memory_bytes``,
    default this machine's) or in the engine's 32-bit neighbour indices."""
    import os

    n = estimated_body_count(case)
    need = n * BYTES_PER_PARTICLE
    if memory_bytes is None:
        memory_bytes = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    if n >= 2**31 - 1 or need > 0.8 * memory_bytes:
        gb = f"{need / 1e9:,.0f}" if need > 1e11 else f"{need / 1e9:.3g}"
        raise InputError(f"the charge would hold about {n:,} particles and need about {gb} GB "
                         f"(this machine has {memory_bytes / 1e9:.3g} GB); simulate a shorter mill.slice_length, "
                         f"larger charge.ball_sizes or charge.ore_size_range, or a lower filling")
    return n


def liner_profile(case: Case):
    """The cross-section (x, y) of a parametric liner at angle 0: lifter bars on curved or flat plates, or waves."""
    mill, liner = case.mill, case.liner
    if liner.type == "wave":
        return wave_liner_profile(mill.diameter, liner.count, liner.height)
    return lifter_liner_profile(mill.diameter, liner.count, liner.height, liner.top_width,
                                n_arc=1 if liner.plates == "flat" else 8, base_width=liner.base_width)


def liner_penetration(model: MillModel, positions, radii):
    """How far (m) each sphere reaches into the liner or past the ends of the simulated length (<= 0: clear).

    Parametric liners (lifters, waves): the distance from the centre to the liner's cross-section, turned to the
    drum's present angle, against the radius (a centre outside the section counts as the radius plus its
    distance). STL liners: against the circle through the mesh's innermost vertex (conservative). Flat or cone
    ends of a full-length mill: against the belly's ends (conservative for cones).
    """
    case = model.case
    pos = np.atleast_2d(np.asarray(positions, float))
    r = np.broadcast_to(np.asarray(radii, float), (pos.shape[0],))
    x, y = pos[:, 0], pos[:, 1]
    if case.liner.type in ("lifters", "wave"):
        a = model.sim.wall_angle(model.drum_walls[0])
        c, s = math.cos(a), math.sin(a)
        poly = liner_profile(case) @ np.array([[c, s], [-s, c]])
        p0, p1 = poly, np.roll(poly, -1, axis=0)
        seg = p1 - p0
        t = ((x[:, None] - p0[:, 0]) * seg[:, 0] + (y[:, None] - p0[:, 1]) * seg[:, 1]) / np.sum(seg**2, axis=1)
        t = np.clip(t, 0.0, 1.0)
        dist = np.hypot(x[:, None] - (p0[:, 0] + t * seg[:, 0]), y[:, None] - (p0[:, 1] + t * seg[:, 1])).min(axis=1)
        # crossing number: inside the section (the charge's side of the liner)
        crosses = ((p0[:, 1] > y[:, None]) != (p1[:, 1] > y[:, None])) & (
            x[:, None] < p0[:, 0] + (y[:, None] - p0[:, 1]) * seg[:, 0] / np.where(seg[:, 1] == 0, 1.0, seg[:, 1]))
        inside = np.count_nonzero(crosses, axis=1) % 2 == 1
        radial = np.where(inside, r - dist, r + dist)
    else:
        wall = model.sim.walls[model.drum_walls[0]]
        r_inner = float(np.hypot(wall.vertices[:, 0], wall.vertices[:, 1]).min())
        radial = np.hypot(x, y) + r - r_inner
    if case.mill.slice_length is not None:
        return radial
    z = pos[:, 2] - model.z_belly
    axial = np.maximum(r - z, z + r - model.length)
    return np.maximum(radial, axial)
