"""What the kernels read and write, as named structures: the model fixed during a run, and the state it changes.

The model (as warp.sim's Model): the contact laws and per-material-pair tables, the walls' geometry and
meshes, the periodic box and gravity. It is built once at set-up (again only when a larger body arrives
and the mesh grids must widen). The state: the particle arrays, the neighbour list with its contact-history
pool, the wall-contact slots with theirs, the walls' kinematics (angles turn every step) and the loads on
them. Numba passes these named tuples by reference to their arrays, so a kernel's signature names the few
structures it works on instead of each array.
"""

from __future__ import annotations

from collections import namedtuple

# --- the model
ContactTables = namedtuple("ContactTables", [
    "y_eff",  # (M, M) effective Young's modulus per material pair, Pa
    "g_eff",  # (M, M) effective shear modulus, Pa
    "damping_ratio",  # (M, M) gamma_d
    "restitution",  # (M, M)
    "friction",  # (M, M) sliding friction coefficient
    "rolling_friction",  # (M, M)
    "normal_stiffness",  # (M, M) N/m of the linear laws (0: from the moduli)
    "params",  # (N_MODEL_PARAMS,) the laws' numerical parameters (layout.P_*)
])

WallGeometry = namedtuple("WallGeometry", [
    "type",  # (W,) registry code of each wall
    "geom",  # (W, N_GEOM) geometry rows (layout.G_*)
    "material",  # (W,) material index
    "radial_extent",  # (W, 2) a mesh's nearest and farthest distance from its rotation axis, m
    "triangles",  # (T, N_TRI) all meshes' triangles, body frame (layout.T_*)
    "grid_meta",  # (meshes, N_META) each mesh's cell grid (layout.M_*)
    "grid_start",  # cell starts of all meshes' grids, concatenated
    "grid_triangles",  # triangle indices of the cells
])

Box = namedtuple("Box", [
    "periodic_z",  # bool
    "zlo",  # m
    "lz",  # period, m (0 when not periodic)
])

Model = namedtuple("Model", ["gravity", "contact", "walls", "box"])  # gravity (3,) m/s2

# --- the state
Particles = namedtuple("Particles", [
    "position", "velocity", "angular_velocity", "force", "torque", "radius", "mass", "inertia", "material",
    "fixed", "particle_id",
])

PairContacts = namedtuple("PairContacts", [
    "start",  # (N + 1,) half-list offsets per particle
    "j",  # the partner of each pair
    "row",  # the pair's history row in the pool, -1 while it does not touch
    "hist", "touch", "pool_free", "pool_lo", "pool_n_free",  # the history pool (millsim.dem.pool)
    "chunks",  # particle ranges of the parallel loop, balanced by pairs
    "reference_position",  # (N, 3) positions at the last neighbour build, m
    "reference_weight",  # (N,) (skin / s_i)^2 of particles with their own skin s_i, or (1,) where all have the skin
])

WallContacts = namedtuple("WallContacts", [
    "near",  # particles that can reach a wall before the next rebuild
    "slot_wall",  # (near x n_slots) the wall a slot's contact is with, -1 free
    "slot_row",  # the slot's history row in the wall pool
    "hist", "touch", "pool_free", "pool_lo", "pool_n_free",
    "chunks",  # ranges of ``near``
    "n_slots",  # wall-contact slots per near particle
    "built_angle",  # (W,) each wall's angle when ``near`` was found, rad
    "list_start", "list_triangles", "listed",  # each near particle's mesh triangles (detection.mesh_triangle_lists)
])

WallLoads = namedtuple("WallLoads", [
    "kinematics",  # (W, N_KIN) rotation and the angle reached (layout.K_*)
    "force", "torque",  # (W, 3) of the last step, N and N m
    "impulse", "angular_impulse",  # (W, 3) their time integrals since the start
    "work",  # (W,) work of the wall's rotation, J
])

StepBuffers = namedtuple("StepBuffers", [
    # per-chunk force accumulators, left zero by the end of a step: chunk c's are rows start[c]:start[c + 1], row
    # start[c] + k for particle first[c] + k, a window over the particles it writes to (chunk 0: all, from row 0;
    # kernels.buffer_windows, kernels.buffer_window)
    "force", "torque",  # (rows, 3)
    "start",  # (chunks + 1,)
    "first",  # (chunks,)
    "wall_force", "wall_torque",  # (wall chunks, W, 3) per-chunk wall reactions
])
