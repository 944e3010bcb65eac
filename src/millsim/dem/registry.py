"""The contact laws and wall types the engine knows, each registered once.

Everything that depends on the choice of law or wall derives from these tables: ``ContactModel``'s
validation and parameter array, the time-step estimate, the damping calibration, the case schema's
choices, and how a wall is packed for the kernels. The kernels are compiled for the integer ``code`` of
the laws chosen (millsim.dem.law_choice); a new law adds its equation to :mod:`millsim.dem.contact_laws`, an
entry here and one branch in :func:`millsim.dem.contact.contact_update`; a new wall type adds its class to
:mod:`millsim.dem.walls`, an entry here and its detection to :mod:`millsim.dem.detection`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from millsim.dem import contact_laws as laws
from millsim.dem.layout import G_AXIS, G_MESH, G_NORMAL, G_ORIGIN, G_POINT, G_RADIUS, K_FREE, K_MASS, K_VELOCITY, \
    M_LEVELS, N_GEOM, N_KIN, T_EDGE_ACTIVE
from millsim.dem.walls import Cylinder, Plane, TriangleMesh, build_triangle_grid, mesh_feature_activity, \
    mesh_radial_extent, mesh_with_periodic_images


# ----------------------------------------------------------------------------------------------- laws

@dataclass(frozen=True)
class TimeStepInputs:
    """What a law's time-step estimate reads: the particles, the material tables, the walls' materials."""

    radius: np.ndarray  # (N,) m
    mass: np.ndarray  # (N,) kg
    material: np.ndarray  # (N,) material index
    wall_materials: list  # material index of each wall
    density: np.ndarray  # per material, kg/m3
    youngs: np.ndarray  # Pa
    poisson: np.ndarray
    restitution: np.ndarray  # per material pair
    normal_stiffness: np.ndarray  # per material pair, N/m (0: from the moduli)
    y_eff: np.ndarray  # per material pair, Pa
    characteristic_velocity: float  # m/s
    fraction: float  # of the Rayleigh time (Hertz)


def rayleigh_time_steps(inp: TimeStepInputs):
    """(fraction t_R, t_R) at the smallest particle of each material used (s): Hertz's stability bound."""
    t_r = min(laws.rayleigh_time_step(inp.radius[inp.material == m].min(), inp.density[m],
                                      inp.youngs[m] / (2 * (1 + inp.poisson[m])), inp.poisson[m])
              for m in np.unique(inp.material))
    return inp.fraction * t_r, t_r


def linear_time_steps(inp: TimeStepInputs, unloading_factor=None):
    """(t_c/20, t_c/5) of the shortest linear contact over the pairs in use, at the smallest particle (s).

    ``unloading_factor(e)`` scales the stiffness for a law that unloads stiffer than it loads (Walton-Braun: 1/e^2).
    """
    used = np.unique(inp.material)
    t_c = math.inf
    r_min = inp.radius.min()
    m_min = inp.mass.min()
    for a in used:
        for b in list(used) + list(inp.wall_materials):
            m_eff = m_min / 2 if b in used else m_min
            r_eff = r_min / 2 if b in used else r_min
            kn = inp.normal_stiffness[a, b]
            k = kn if kn > 0 else laws.hooke_stiffness_from_velocity(inp.y_eff[a, b], r_eff, m_eff,
                                                                    inp.characteristic_velocity)
            if unloading_factor is not None:
                k = k * unloading_factor(inp.restitution[a, b])
            t_c = min(t_c, laws.linear_contact_duration(k, m_eff, inp.restitution[a, b]))
    return t_c / 20.0, t_c / 5.0


@dataclass(frozen=True)
class NormalLaw:
    """A normal contact law: its kernel code, time-step estimate and damping calibration."""

    name: str
    code: int
    description: str
    time_steps: Callable  # TimeStepInputs -> (recommended, stability bound), s
    bound_name: str  # what the stability bound is, for messages
    calibrated: bool  # True: "exact" damping integrates the law to find gamma_d; False: the closed form always

    def damping_ratio(self, restitution, damping="exact", limit_force=True):
        """gamma_d for a pair of this restitution: the exact calibration or the closed form (EDEM, LIGGGHTS)."""
        if damping == "liggghts" or not self.calibrated:
            return laws.damping_ratio_from_restitution(restitution)
        return laws.damping_ratio_for_restitution(restitution, self.name, limit_force)


@dataclass(frozen=True)
class RollingLaw:
    name: str
    code: int
    description: str


NORMAL_LAWS = {law.name: law for law in (
    NormalLaw("linear", laws.NORMAL_LINEAR, "linear spring-dashpot (Cundall & Strack 1979)", linear_time_steps,
              "t_c/5", True),
    NormalLaw("hertz", laws.NORMAL_HERTZ, "Hertz-Mindlin no-slip (LIGGGHTS, EDEM)", rayleigh_time_steps,
              "Rayleigh time", True),
    # restitution from the unloading stiffness; gamma_d serves the tangential dashpot only
    NormalLaw("hysteretic", laws.NORMAL_HYSTERETIC, "Walton-Braun hysteretic linear spring (1986)",
              lambda inp: linear_time_steps(inp, unloading_factor=lambda e: 1.0 / e**2), "t_c/5", False),
)}

ROLLING_LAWS = {law.name: law for law in (
    RollingLaw("none", laws.ROLLING_NONE, "no rolling resistance"),
    RollingLaw("cdt", laws.ROLLING_CDT, "constant directional torque (EDEM type A)"),
    RollingLaw("epsd", laws.ROLLING_EPSD, "elastic-plastic spring-dashpot (Ai et al. 2011)"),
    RollingLaw("epsd2", laws.ROLLING_EPSD2, "spring k_t R*^2, no dashpot (LIGGGHTS epsd2)"),
)}


# ----------------------------------------------------------------------------------------------- walls

@dataclass
class PackedWall:
    """One wall as the kernels see it: geometry and kinematics rows, radial extent, and a mesh's arrays."""

    geom: np.ndarray  # (N_GEOM,)
    kinematics: np.ndarray  # (N_KIN,)
    radial_extent: tuple = (0.0, 0.0)  # a mesh's nearest and farthest distance from its axis (near-wall test), m
    triangles: np.ndarray | None = None  # a mesh's (T, N_TRI) rows
    grid: list | None = None  # a mesh's (meta row, cell starts, cell triangles) per size level, finest first, then
    # the rebuild's list grid


def kinematics_row(rotation, floating=None):
    """A wall's (N_KIN,) kinematics row: its rotation and, for a floating mesh, its mass, free axes and initial
    rate (layout.K_*)."""
    k = np.zeros(N_KIN)
    row = rotation.as_row()
    k[:row.size] = row
    if floating is not None:
        k[K_MASS] = floating.mass
        k[K_FREE:K_FREE + 3] = floating.free
        k[K_VELOCITY:K_VELOCITY + 3] = floating.velocity
    return k


def pack_plane(wall: Plane, periodic_z, r_max, r_min=None, skin=0.0):
    g = np.zeros(N_GEOM)
    g[G_POINT:G_POINT + 3], g[G_NORMAL:G_NORMAL + 3] = wall.point, wall.normal
    return PackedWall(g, kinematics_row(wall.rotation))


def pack_cylinder(wall: Cylinder, periodic_z, r_max, r_min=None, skin=0.0):
    g = np.zeros(N_GEOM)
    g[G_ORIGIN:G_ORIGIN + 3], g[G_AXIS:G_AXIS + 3], g[G_RADIUS] = wall.origin, wall.axis, wall.radius
    return PackedWall(g, kinematics_row(wall.rotation))


MESH_LEVEL_MAX_CELLS = 4_000_000  # a finer size level of a mesh grid is made only while its grid stays this small


def mesh_grid_reaches(r_max, r_min, extent):
    """The sphere radii the size levels of a mesh grid serve, finest first: r_max, r_max / 2, ... down to the
    last that is still >= ``r_min``, a finer level only while its grid (cells of 2 r over the mesh's
    ``extent`` plus the reach) has at most MESH_LEVEL_MAX_CELLS cells.

    One grid sized for the largest body makes a small one test every triangle within the large one's reach
    of its cell (a SAG charge's 8 mm rocks against cells of 100 mm balls); each sphere instead uses the
    finest level whose radius covers its own (millsim.dem.detection.mesh_candidates).
    """
    reaches = [float(r_max)]
    r_min = float(r_max) if r_min is None else float(r_min)
    while reaches[-1] / 2.0 >= r_min:
        r = reaches[-1] / 2.0
        if np.prod(np.ceil((np.asarray(extent) + 2.02 * r) / (2.0 * r))) > MESH_LEVEL_MAX_CELLS:
            break
        reaches.append(r)
    return reaches[::-1]


def pack_mesh(wall: TriangleMesh, periodic_z, r_max, r_min=None, skin=0.0):
    """Triangles in the body frame (with periodic images near the seam), their contactable edges and vertices,
    cell grids for the body sizes from ``r_min`` to ``r_max`` (:func:`mesh_grid_reaches`; finest first) and,
    after them, the grid the neighbour rebuild makes each near particle's triangle list from (reach r_max + skin:
    one cell holds all of a list; millsim.dem.detection.mesh_triangle_lists). G_MESH is filled in by the caller."""
    tri = wall.triangles()
    if periodic_z is not None:
        tri = mesh_with_periodic_images(tri, *periodic_z, margin=2.0 * r_max)
    tri = np.hstack([tri, mesh_feature_activity(tri)])
    assert tri.shape[1] == T_EDGE_ACTIVE + 6
    verts = tri[:, :9].reshape(-1, 3)
    reaches = mesh_grid_reaches(r_max, r_min, verts.max(axis=0) - verts.min(axis=0))
    grid = []
    for r in reaches:
        meta, start, cells = build_triangle_grid(tri, reach=1.01 * r, cell_size=max(2.0 * r, 1e-6))
        meta[M_LEVELS] = len(reaches)
        grid.append((meta, start, cells))
    reach = 1.01 * (float(r_max) + float(skin))
    meta, start, cells = build_triangle_grid(tri, reach=reach, cell_size=max(2.0 * reach, 1e-6))
    meta[M_LEVELS] = len(reaches)  # not a size level: the step's search never picks it
    grid.append((meta, start, cells))
    k = kinematics_row(wall.rotation, wall.floating)
    g = np.zeros(N_GEOM)
    g[G_MESH] = -1
    return PackedWall(g, k, mesh_radial_extent(tri, k[:3], k[3:6]), tri, grid)


@dataclass(frozen=True)
class WallType:
    name: str
    code: int
    cls: type
    pack: Callable  # (wall, periodic_z, r_max, r_min, skin) -> PackedWall


WALL_PLANE = 0
WALL_CYLINDER = 1
WALL_MESH = 2

WALL_TYPES = {t.name: t for t in (
    WallType("plane", WALL_PLANE, Plane, pack_plane),
    WallType("cylinder", WALL_CYLINDER, Cylinder, pack_cylinder),
    WallType("mesh", WALL_MESH, TriangleMesh, pack_mesh),
)}


def wall_type_of(wall):
    """The registered type of a wall object; InputError naming the valid types otherwise."""
    from millsim._validation import InputError

    for t in WALL_TYPES.values():
        if isinstance(wall, t.cls):
            return t
    raise InputError(f"add_wall takes a {', '.join(t.cls.__name__ for t in WALL_TYPES.values())}, "
                     f"not {type(wall).__name__}")
