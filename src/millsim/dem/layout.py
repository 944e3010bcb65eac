"""Column layouts of the engine's packed arrays, in one place.

The kernels address rows of float arrays by these names (Numba folds them to constants); nothing
else in the engine may use a bare column number.
"""

from __future__ import annotations

import numpy as np

# --- contact history: one row of N_HIST floats per touching contact (millsim.dem.contact)
H_SHEAR = 0  # 3: accumulated tangential displacement (m); after separation: the contact point (m)
H_ROLL = 3  # 3: rolling spring torque (N m)
H_FT_OLD = 6  # 3: tangential force of the previous step (N)
H_MR_OLD = 9  # 3: total rolling torque of the previous step (N m)
H_FN_OLD = 12  # normal force of the previous step (N)
H_DELTA_OLD = 13  # overlap of the previous step (m)
H_DELTA_MAX = 14  # largest overlap of this contact (m)
H_E_NORMAL = 15  # J
H_E_TANGENTIAL = 16  # J
H_E_ROLLING = 17  # J
H_E_LOADING = 18  # J
H_V_IMPACT = 19  # m/s
H_T_START = 20  # s
N_HIST = 21
# vectors that change sign when a pair's order is swapped at a neighbour rebuild
ANTISYMMETRIC_COLUMNS = np.arange(H_SHEAR, H_MR_OLD + 3, dtype=np.int64)

# wall-contact pool rows: the history, then the contact normal (3), by which a contact is matched to its slot
W_NORMAL = N_HIST
WALL_POOL_WIDTH = N_HIST + 3

# --- contact state per pool row (int8)
TOUCH_NONE = 0
TOUCH_LOADING = 1
TOUCH_UNLOADING = 2
TOUCH_ENDED = 3  # ended during this step; waiting to be emitted as a collision event

# --- contact-model parameters, one float array (ContactModel.as_array; the choice of laws is a
# millsim.dem.law_choice.LawChoice, compiled for)
P_KT_RATIO = 0  # k_t / k_n of the linear laws
P_V_CHAR = 1  # impact speed that sets a linear stiffness from the moduli (m/s)
P_ETA_ROLL = 2  # EPSD rolling damping ratio
N_MODEL_PARAMS = 3

# --- collision event records (float64; millsim.dem.events names them)
EV_I, EV_J, EV_T_START, EV_T_END, EV_E_NORMAL, EV_E_TANGENTIAL, EV_E_ROLLING, EV_E_LOADING, EV_V_IMPACT, \
    EV_DELTA_MAX, EV_M_EFF, EV_X, EV_Y, EV_Z = range(14)
N_EV = 14

# --- wall geometry rows (N_GEOM floats, by wall type)
G_POINT = 0  # plane: a point on it (3)
G_NORMAL = 3  # plane: unit normal into the particles' side (3)
G_ORIGIN = 0  # cylinder: a point on its axis (3)
G_AXIS = 3  # cylinder: unit axis (3)
G_RADIUS = 6  # cylinder: radius (m)
G_MESH = 0  # mesh: its index among the meshes (mesh grid rows, triangles)
N_GEOM = 7

# --- wall kinematics rows (N_KIN floats): the rotation, where it has got to, and a floating mesh's translation
K_ORIGIN = 0  # 3: a point on the rotation axis (m)
K_AXIS = 3  # 3: unit axis
K_SPEED = 6  # angular speed (rad/s)
K_ANGLE = 7  # angle turned so far (rad)
K_COS = 8  # its cosine and sine, set once per step
K_SIN = 9
K_SHIFT = 10  # 3: a floating mesh's translation in its own (turning) frame (m); 0 for every other wall
K_VELOCITY = 13  # 3: its rate in its own frame (m/s), at the half step (leapfrog)
K_WORLD_VELOCITY = 16  # 3: that rate turned into the world frame, set once per step (m/s)
K_SHIFT_BUILT = 19  # 3: the translation when the near-wall list was made (m)
K_MASS = 22  # a floating mesh's mass (kg); 0: the wall moves only as prescribed
K_FREE = 23  # 3: 1 along each axis of its own frame it may move along, 0 where it is held
N_KIN = 26

# --- a mesh's cell grids, one row per size level of a mesh (N_META floats), its finest level first
M_LO = 0  # 3: lower corner (m, body frame)
M_CELL = 3  # cell size (m)
M_DIMS = 4  # 3: cells along x, y, z
M_OFFSET = 7  # where the level's cells start in the concatenated cell-start array
M_REACH = 8  # its cells list the triangles within this distance: the largest sphere radius the level serves, m
M_LEVELS = 9  # the mesh's number of levels (the same in each of its rows)
N_META = 10

# --- triangle rows (N_TRI floats, body frame)
T_A = 0  # 3: vertices a, b, c
T_B = 3
T_C = 6
T_NORMAL = 9  # 3: unit normal facing the particles
T_EDGE_ACTIVE = 12  # 3: edges ab, bc, ca can be contacted (1.0) or not (walls.mesh_feature_activity)
T_VERTEX_ACTIVE = 15  # 3: vertices a, b, c likewise
N_TRI = 18
