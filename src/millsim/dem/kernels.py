"""Numba kernels of the step loop: pair forces, wall forces, integration, event collection.

Forces are accumulated in one buffer per chunk of particles (``chunk_bounds``), then summed, so the
parallel loops never write to the same element: the pair list is a half list and each pair is
computed once. A chunk's buffer holds only the rows of the particles it writes to (a window, StepBuffers).

The step kernels compile with ``error_model="numpy"``: a division by zero gives inf or NaN, which the
step loop's NaN test turns into a stop with a message, instead of a check before every division that
would raise from inside the kernel.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from millsim.dem.contact import contact_record_point, contact_separate, contact_update
from millsim.dem.contact_laws import effective_shear_modulus, effective_youngs_modulus, epsd_rolling_inertia, \
    epsd_rolling_inertia_wall
from millsim.dem.detection import MAX_CELL_TRIANGLES, MAX_WALL_CANDIDATES, sphere_sphere, wall_candidates
from millsim.dem.layout import (
    EV_DELTA_MAX,
    EV_E_LOADING,
    EV_E_NORMAL,
    EV_E_ROLLING,
    EV_E_TANGENTIAL,
    EV_I,
    EV_J,
    EV_M_EFF,
    EV_T_END,
    EV_T_START,
    EV_V_IMPACT,
    EV_X,
    EV_Y,
    EV_Z,
    H_DELTA_MAX,
    H_DELTA_OLD,
    H_E_LOADING,
    H_E_NORMAL,
    H_E_ROLLING,
    H_E_TANGENTIAL,
    H_SHEAR,
    H_T_START,
    H_V_IMPACT,
    K_AXIS,
    K_ORIGIN,
    K_SPEED,
    K_WORLD_VELOCITY,
    TOUCH_ENDED,
    TOUCH_NONE,
    W_NORMAL,
)
from millsim.dem.pool import pool_give, pool_take

# the pair and wall kernels let LLVM fuse a multiply and an add into one instruction (one rounding instead of two:
# forces move by round-off, 1e-14 of the largest); no other fast-math licence (reordered sums, no NaN or inf) is taken,
# so a NaN still stops the run and each pair still puts equal and opposite forces on its two particles
CONTACT_FASTMATH = {"contract"}
INTEGRATION_PARTS = 64  # ranges of particles the integration splits into (each keeps its own largest displacement)


@njit(cache=True, parallel=True)
def pair_forces(particles, pairs, contact, law, box, dt, time, buffers, ended_count, ended_rows, dropped):
    """Contact forces of all pairs of the half list into per-chunk buffers; marks contacts that ended.

    ``particles``, ``pairs``, ``contact``, ``box``, ``buffers``: the structures of millsim.dem.structures (chunk c
    adds into its buffer's window, :func:`buffer_window`); ``law``: the LawChoice compiled for
    (millsim.dem.law_choice). A pair's history is row ``pairs.row[p]`` of the pool (millsim.dem.pool), taken from the chunk's own segment when the pair first touches. A contact that finds its
    segment exhausted is counted in ``dropped`` and computed from the segment's spare row as at a first touch, its
    history not kept: its force is this step's, its history (tangential and rolling springs, energies) starts at
    the next step, after the rebuild the exhausted segment asks for.
    """
    # the chunk's work is a function of its own, called from a small parallel loop (as the walls'): compiled inside
    # the parfor it takes Numba longer to compile, and it is compiled again for each choice of laws
    for c in prange(pairs.chunks.size - 1):
        # the buffers are zero on entry: finish_step empties them as it sums
        lo, hi = buffer_window(buffers, c)
        ended_count[c], dropped[c] = _pair_forces_of_chunk(np.int64(c), particles, pairs, contact, law, box, dt, time,
                                                           buffers.force[lo:hi], buffers.torque[lo:hi], ended_rows)


@njit(cache=True, inline="always")
def buffer_window(buffers, c):
    """Chunk ``c``'s force buffer as rows ``lo:hi`` of ``buffers.force`` and ``.torque``, addressed by particle: row
    lo + p for particle p. Only the rows of its window (particles ``first[c]`` to ``first[c] + size - 1``) are its
    own; those before belong to the chunks before and are never written by it. Chunk 0: all particles, from row 0."""
    return buffers.start[c] - buffers.first[c], buffers.start[c + 1]


@njit(cache=True)
def buffer_windows(pair_start, pair_j, chunks):
    """The force-buffer windows of the pair chunks (StepBuffers' ``start`` and ``first``): chunk 0 all N particles,
    from row 0 (it holds the state's forces, and the walls'); chunk c >= 1 the particles from the lowest to the
    highest it writes to, its own and its pairs' partners. Its rows start at row N or beyond, after the windows
    before it, and its first particle is below N, so that its buffer can be addressed by particle
    (:func:`buffer_window`). Particles sorted along a cell grid and a half list make the middle chunks' windows their
    own particles and a slab of cells: memory grows by some N / chunks rows per thread, not N (a chunk whose pairs
    reach across periodic ends spans nearly all)."""
    n = pair_start.size - 1
    nb = chunks.size - 1
    first = np.zeros(nb, np.int64)
    size = np.zeros(nb, np.int64)
    size[0] = n
    for c in range(1, nb):
        lo, hi = chunks[c], chunks[c + 1]
        if hi == lo:
            continue
        a, b = lo, hi - 1
        for p in range(pair_start[lo], pair_start[hi]):
            j = pair_j[p]
            if j < a:
                a = j
            elif j > b:
                b = j
        first[c], size[c] = a, b - a + 1
    start = np.zeros(nb + 1, np.int64)
    for c in range(nb):
        start[c + 1] = start[c] + size[c]
    return start, first


# compiled without Numba's reference counting (it allocates nothing), as the walls' chunk work
@njit(cache=True, error_model="numpy", _nrt=False, fastmath=CONTACT_FASTMATH)
def _pair_forces_of_chunk(c, particles, pairs, contact, law, box, dt, time, fb, tb, ended_rows):
    """The work of :func:`pair_forces` for the particles of chunk ``c``, into its buffers ``fb``, ``tb`` (row p:
    particle p); returns (contacts ended, contacts dropped)."""
    pos, vel, omega = particles.position, particles.velocity, particles.angular_velocity
    radius, mass, material = particles.radius, particles.mass, particles.material
    pair_start, pair_j, pair_row, hist, touch = pairs.start, pairs.j, pairs.row, pairs.hist, pairs.touch
    pool_free, pool_lo, pool_n_free, chunk_bounds = pairs.pool_free, pairs.pool_lo, pairs.pool_n_free, pairs.chunks
    y_eff_tab, g_eff_tab, gamma_tab = contact.y_eff, contact.g_eff, contact.damping_ratio
    rest_tab, mu_tab, mur_tab, kn_tab = contact.restitution, contact.friction, contact.rolling_friction, \
        contact.normal_stiffness
    model = contact.params
    periodic_z, lz = box.periodic_z, box.lz
    n_ended = 0
    n_dropped = 0
    for i in range(chunk_bounds[c], chunk_bounds[c + 1]):
        ri = radius[i]
        mi = material[i]
        for p in range(pair_start[i], pair_start[i + 1]):
            j = pair_j[p]
            row = pair_row[p]
            dx, dy, dz, rsq = sphere_sphere(pos, i, j, periodic_z, lz)
            rj = radius[j]
            rsum = ri + rj
            if rsq >= rsum * rsum:
                if row >= 0 and touch[row] != TOUCH_NONE and touch[row] != TOUCH_ENDED:
                    # separated during this step: close the integrals with the last relative motion
                    d = math.sqrt(rsq)
                    nx, ny, nz = dx / d, dy / d, dz / d
                    vrx, vry, vrz, wrx, wry, wrz = _relative_velocity(vel, omega, i, j, ri, rj, nx, ny, nz)
                    vn = vrx * nx + vry * ny + vrz * nz
                    wn = wrx * nx + wry * ny + wrz * nz
                    contact_separate(hist, row, rsum - d, (vrx - vn * nx) * dt, (vry - vn * ny) * dt,
                                     (vrz - vn * nz) * dt, (wrx - wn * nx) * dt, (wry - wn * ny) * dt,
                                     (wrz - wn * nz) * dt)
                    # the contact point: the surface of i towards j (wrapped into the box by the driver)
                    contact_record_point(hist, row, pos[i, 0] - ri * nx, pos[i, 1] - ri * ny, pos[i, 2] - ri * nz)
                    touch[row] = TOUCH_ENDED
                    if n_ended < ended_rows.shape[1]:
                        ended_rows[c, n_ended, 0] = i
                        ended_rows[c, n_ended, 1] = p
                    n_ended += 1
                continue
            spare = False
            if row < 0:
                row = pool_take(pool_free, pool_lo, pool_n_free, c)
                if row < 0:
                    # the segment is exhausted: this step's force from its spare row, as at a first touch; the
                    # pair gets a row of its own at the rebuild that the exhausted segment asks for
                    n_dropped += 1
                    row = pool_lo[c + 1] - 1
                    spare = True
                else:
                    pair_row[p] = row
                touch[row] = TOUCH_NONE
            d = math.sqrt(rsq)
            nx, ny, nz = dx / d, dy / d, dz / d
            delta = rsum - d
            # lever arms to one common contact point (arm_i + arm_j = d), so that the pair's
            # torques conserve angular momentum exactly
            arm_i = ri - 0.5 * delta
            arm_j = rj - 0.5 * delta
            vrx, vry, vrz, wrx, wry, wrz = _relative_velocity(vel, omega, i, j, arm_i, arm_j, nx, ny, nz)
            mj = material[j]
            m_eff = mass[i] * mass[j] / (mass[i] + mass[j])
            r_eff = ri * rj / rsum
            i_roll = epsd_rolling_inertia(mass[i], ri, mass[j], rj)
            f_n, ftx, fty, ftz, mrx, mry, mrz, t_new = contact_update(
                hist, row, touch[row], delta, nx, ny, nz, vrx, vry, vrz, wrx, wry, wrz, m_eff, r_eff, i_roll,
                y_eff_tab[mi, mj], g_eff_tab[mi, mj], gamma_tab[mi, mj], rest_tab[mi, mj], mu_tab[mi, mj],
                mur_tab[mi, mj], kn_tab[mi, mj], law, model, dt, time)
            touch[row] = TOUCH_NONE if spare else t_new
            fx = f_n * nx + ftx
            fy = f_n * ny + fty
            fz = f_n * nz + ftz
            fb[i, 0] += fx
            fb[i, 1] += fy
            fb[i, 2] += fz
            fb[j, 0] -= fx
            fb[j, 1] -= fy
            fb[j, 2] -= fz
            # n x Ft
            cx = ny * ftz - nz * fty
            cy = nz * ftx - nx * ftz
            cz = nx * fty - ny * ftx
            tb[i, 0] += -arm_i * cx - mrx
            tb[i, 1] += -arm_i * cy - mry
            tb[i, 2] += -arm_i * cz - mrz
            tb[j, 0] += -arm_j * cx + mrx
            tb[j, 1] += -arm_j * cy + mry
            tb[j, 2] += -arm_j * cz + mrz
    return n_ended, n_dropped


@njit(cache=True, inline="always")
def _relative_velocity(vel, omega, i, j, ri, rj, nx, ny, nz):
    """Velocity of i's surface relative to j's at the contact point, and omega_i - omega_j."""
    wx = ri * omega[i, 0] + rj * omega[j, 0]
    wy = ri * omega[i, 1] + rj * omega[j, 1]
    wz = ri * omega[i, 2] + rj * omega[j, 2]
    # v_i - v_j - (R_i w_i + R_j w_j) x n
    vrx = vel[i, 0] - vel[j, 0] - (wy * nz - wz * ny)
    vry = vel[i, 1] - vel[j, 1] - (wz * nx - wx * nz)
    vrz = vel[i, 2] - vel[j, 2] - (wx * ny - wy * nx)
    return vrx, vry, vrz, omega[i, 0] - omega[j, 0], omega[i, 1] - omega[j, 1], omega[i, 2] - omega[j, 2]


@njit(cache=True, inline="always")
def _write_event(out, k, id_i, id_j, hist, row, time, m_eff):
    out[k, EV_I] = id_i
    out[k, EV_J] = id_j
    out[k, EV_T_START] = hist[row, H_T_START]
    out[k, EV_T_END] = time
    out[k, EV_E_NORMAL] = hist[row, H_E_NORMAL]
    out[k, EV_E_TANGENTIAL] = hist[row, H_E_TANGENTIAL]
    out[k, EV_E_ROLLING] = hist[row, H_E_ROLLING]
    out[k, EV_E_LOADING] = hist[row, H_E_LOADING]
    out[k, EV_V_IMPACT] = hist[row, H_V_IMPACT]
    out[k, EV_DELTA_MAX] = hist[row, H_DELTA_MAX]
    out[k, EV_M_EFF] = m_eff
    out[k, EV_X] = hist[row, H_SHEAR]
    out[k, EV_Y] = hist[row, H_SHEAR + 1]
    out[k, EV_Z] = hist[row, H_SHEAR + 2]


@njit(cache=True)
def collect_events(pairs, contacts, particle_id, mass, time, out):
    """Copy ended pair and wall contacts (``pairs``: PairContacts, ``contacts``: WallContacts) into event rows
    ``out`` and give their pool rows back.

    Wall events have j = -1 - wall index. Returns the number written; when ``out`` fills up the
    remaining contacts stay flagged, to be collected once the caller has flushed the buffer.
    """
    pair_start, pair_j, pair_row, hist, touch = pairs.start, pairs.j, pairs.row, pairs.hist, pairs.touch
    pool_free, pool_lo, pool_n_free, pair_chunks = pairs.pool_free, pairs.pool_lo, pairs.pool_n_free, pairs.chunks
    wall_near, wall_slot_wall, wall_slot_row = contacts.near, contacts.slot_wall, contacts.slot_row
    wall_hist, wall_touch, n_slots, wall_chunks = contacts.hist, contacts.touch, contacts.n_slots, contacts.chunks
    wall_pool_free, wall_pool_lo, wall_pool_n_free = contacts.pool_free, contacts.pool_lo, contacts.pool_n_free
    k = 0
    for c in range(pair_chunks.size - 1):
        for i in range(pair_chunks[c], pair_chunks[c + 1]):
            for p in range(pair_start[i], pair_start[i + 1]):
                row = pair_row[p]
                if row >= 0 and touch[row] == TOUCH_ENDED:
                    if k >= out.shape[0]:
                        return k  # full: the rest stay flagged and are collected after the buffer is flushed
                    j = pair_j[p]
                    _write_event(out, k, particle_id[i], particle_id[j], hist, row, time,
                                 mass[i] * mass[j] / (mass[i] + mass[j]))
                    k += 1
                    _release_pair(pair_row, p, touch, pool_free, pool_lo, pool_n_free, c)
    for c in range(wall_chunks.size - 1):
        for kn in range(wall_chunks[c], wall_chunks[c + 1]):
            i = wall_near[kn]
            for s in range(n_slots):
                q = kn * n_slots + s
                row = wall_slot_row[q]
                if row >= 0 and wall_touch[row] == TOUCH_ENDED:
                    if k >= out.shape[0]:
                        return k
                    _write_event(out, k, particle_id[i], -1.0 - wall_slot_wall[q], wall_hist, row, time, mass[i])
                    k += 1
                    _release_wall(wall_slot_wall, wall_slot_row, q, wall_touch, wall_pool_free, wall_pool_lo,
                                  wall_pool_n_free, c)
    return k


@njit(cache=True, inline="always")
def _release_pair(pair_row, p, touch, pool_free, pool_lo, pool_n_free, c):
    row = pair_row[p]
    touch[row] = TOUCH_NONE
    pair_row[p] = -1
    pool_give(pool_free, pool_lo, pool_n_free, c, row)


@njit(cache=True, inline="always")
def _release_wall(wall_slot_wall, wall_slot_row, q, wall_touch, wall_pool_free, wall_pool_lo, wall_pool_n_free, c):
    row = wall_slot_row[q]
    wall_touch[row] = TOUCH_NONE
    wall_slot_row[q] = -1
    wall_slot_wall[q] = -1
    pool_give(wall_pool_free, wall_pool_lo, wall_pool_n_free, c, row)


@njit(cache=True, parallel=True)
def collect_listed_events(pairs, pair_ended, pair_ended_rows, contacts, wall_ended, wall_ended_rows, particle_id,
                          mass, time, out):
    """Like :func:`collect_events`, but visits only the contacts the kernels listed as ended this step
    (``pair_ended[c]`` of chunk c in ``pair_ended_rows[c]``: particle, pair; likewise for wall slots).

    Chunks are collected in parallel, each into its own stretch of ``out`` (the order is that of
    the full scan: pair chunks, then wall chunks) and each giving rows back to its own pool segment.
    Returns the number written, or -1 when a list overflowed or ``out`` is too small (then the caller
    falls back to the full scan, which misses nothing).
    """
    pair_j, pair_row, hist, touch = pairs.j, pairs.row, pairs.hist, pairs.touch
    pool_free, pool_lo, pool_n_free = pairs.pool_free, pairs.pool_lo, pairs.pool_n_free
    wall_slot_wall, wall_slot_row, wall_hist, wall_touch = contacts.slot_wall, contacts.slot_row, contacts.hist, \
        contacts.touch
    wall_pool_free, wall_pool_lo, wall_pool_n_free = contacts.pool_free, contacts.pool_lo, contacts.pool_n_free
    n_pc = pair_ended.size
    n_wc = wall_ended.size
    offset = np.zeros(n_pc + n_wc + 1, np.int64)
    for c in range(n_pc):
        if pair_ended[c] > pair_ended_rows.shape[1]:
            return -1
        offset[c + 1] = offset[c] + pair_ended[c]
    for c in range(n_wc):
        if wall_ended[c] > wall_ended_rows.shape[1]:
            return -1
        offset[n_pc + c + 1] = offset[n_pc + c] + wall_ended[c]
    if offset[-1] > out.shape[0]:
        return -1
    for c in prange(n_pc):
        k = offset[c]
        for e in range(pair_ended[c]):
            i = pair_ended_rows[c, e, 0]
            p = pair_ended_rows[c, e, 1]
            j = pair_j[p]
            _write_event(out, k, particle_id[i], particle_id[j], hist, pair_row[p], time,
                         mass[i] * mass[j] / (mass[i] + mass[j]))
            _release_pair(pair_row, p, touch, pool_free, pool_lo, pool_n_free, c)
            k += 1
    for c in prange(n_wc):
        k = offset[n_pc + c]
        for e in range(wall_ended[c]):
            i = wall_ended_rows[c, e, 0]
            q = wall_ended_rows[c, e, 1]
            _write_event(out, k, particle_id[i], -1.0 - wall_slot_wall[q], wall_hist, wall_slot_row[q], time,
                         mass[i])
            _release_wall(wall_slot_wall, wall_slot_row, q, wall_touch, wall_pool_free, wall_pool_lo,
                          wall_pool_n_free, c)
            k += 1
    return offset[-1]


# ----------------------------------------------------------------------------------------------- walls

@njit(cache=True, inline="always")
def _wall_relative_velocity(vel, omega, i, arm, nx, ny, nz, ox, oy, oz, kin, absolute_roll):
    """Velocity of particle i's surface relative to the wall's at a contact point, and the rolling spin.

    (ox, oy, oz) is the contact point relative to the wall's rotation origin, where the wall moves at
    Omega u x r plus a floating mesh's translation rate; the particle's surface moves at v_i - arm omega_i x n.
    The rolling spin is omega_i - Omega u, or omega_i alone with ``absolute_roll`` (as LIGGGHTS).
    """
    om = kin[K_SPEED]
    ux, uy, uz = kin[K_AXIS], kin[K_AXIS + 1], kin[K_AXIS + 2]
    vrx = vel[i, 0] - arm * (omega[i, 1] * nz - omega[i, 2] * ny) - om * (uy * oz - uz * oy) - kin[K_WORLD_VELOCITY]
    vry = vel[i, 1] - arm * (omega[i, 2] * nx - omega[i, 0] * nz) - om * (uz * ox - ux * oz) - kin[K_WORLD_VELOCITY + 1]
    vrz = vel[i, 2] - arm * (omega[i, 0] * ny - omega[i, 1] * nx) - om * (ux * oy - uy * ox) - kin[K_WORLD_VELOCITY + 2]
    om_roll = 0.0 if absolute_roll else om
    return vrx, vry, vrz, omega[i, 0] - om_roll * ux, omega[i, 1] - om_roll * uy, omega[i, 2] - om_roll * uz


@njit(cache=True, parallel=True, error_model="numpy")
def wall_forces(particles, walls, wall_kin, contacts, contact, law, box, dt, time, force, torque, wall_force_buf,
                wall_torque_buf, ended_count, overflow_count, ended_rows):
    """Forces of all walls on the particles near them (added to ``force``/``torque``: in the step loop
    the first per-chunk pair buffer, which finish_step sums), and their reaction per wall.

    ``walls``: the model's WallGeometry; ``wall_kin``: the walls' kinematics rows (layout.K_*); ``law``: the
    LawChoice compiled for; ``contacts``: the WallContacts. Only the particles listed in ``contacts.near`` (those
    that can reach a wall before the next neighbour rebuild) are visited; chunks are ranges of that list. Particle
    ``near[k]`` has ``n_slots`` wall-contact slots q = k n_slots + s: the wall it touches (``slot_wall``)
    and a row of the wall pool (``slot_row``: history, then the contact normal in columns W_NORMAL..+2).
    Contacts are found by millsim.dem.detection and matched to history slots by wall index and normal
    direction.
    """
    # the chunk's work is a function of its own, called from a small parallel loop: compiled inside the
    # parfor, the wall detection and contact law took Numba several times as long to compile
    for c in prange(contacts.chunks.size - 1):
        ended_count[c], overflow_count[c] = _wall_forces_of_chunk(np.int64(c), particles, walls, wall_kin, contacts,
                                                                  contact, law, box, dt, time, force, torque,
                                                                  wall_force_buf[c], wall_torque_buf[c], ended_rows)


@njit(cache=True, error_model="numpy")
def _wall_forces_of_chunk(c, particles, walls, wall_kin, contacts, contact, law, box, dt, time, force, torque, wfb,
                          wtb, ended_rows):
    """:func:`wall_forces` for the near particles of chunk ``c``: its scratch arrays, then the work itself."""
    m, t = MAX_WALL_CANDIDATES, MAX_CELL_TRIANGLES
    return _wall_forces_of_chunk_work(c, particles, walls, wall_kin, contacts, contact, law, box, dt, time, force,
                                      torque, wfb, wtb, ended_rows, np.empty(m, np.int64), np.empty((m, 3)),
                                      np.empty((m, 3)), np.empty(m), np.empty(m, np.int64), np.empty(m, np.int64),
                                      np.empty(contacts.n_slots, np.bool_), np.empty(t, np.int64),
                                      np.empty(t, np.int64), np.empty((t, 3)), np.empty(t))


# compiled without Numba's reference counting (it allocates nothing): with it, each array passed on to a helper
# and each view counts its references with atomic adds, per near particle
@njit(cache=True, error_model="numpy", _nrt=False, fastmath=CONTACT_FASTMATH)
def _wall_forces_of_chunk_work(c, particles, walls, wall_kin, contacts, contact, law, box, dt, time, force, torque, wfb,
                               wtb, ended_rows, cand_w, cand_n, cand_p, cand_d, cand_tri, cand_feat, slot_used,
                               near_t, near_feat, near_p, near_d2):
    """The work of :func:`_wall_forces_of_chunk` in the scratch arrays given; returns (contacts ended, contacts
    without a slot)."""
    pos, vel, omega = particles.position, particles.velocity, particles.angular_velocity
    radius, mass, material = particles.radius, particles.mass, particles.material
    wall_material = walls.material
    wall_near, wall_slot_wall, wall_slot_row = contacts.near, contacts.slot_wall, contacts.slot_row
    wall_hist, wall_touch, n_slots, chunk_bounds = contacts.hist, contacts.touch, contacts.n_slots, contacts.chunks
    wall_pool_free, wall_pool_lo, wall_pool_n_free = contacts.pool_free, contacts.pool_lo, contacts.pool_n_free
    y_eff_tab, g_eff_tab, gamma_tab = contact.y_eff, contact.g_eff, contact.damping_ratio
    rest_tab, mu_tab, mur_tab, kn_tab = contact.restitution, contact.friction, contact.rolling_friction, \
        contact.normal_stiffness
    model = contact.params
    periodic_z, zlo, lz = box.periodic_z, box.zlo, box.lz
    n_walls = walls.type.size
    wfb[:, :] = 0.0
    wtb[:, :] = 0.0
    n_ended = 0
    n_over = 0
    for kn in range(chunk_bounds[c], chunk_bounds[c + 1]):
        i = wall_near[kn]
        ri = radius[i]
        px, py, pz = pos[i, 0], pos[i, 1], pos[i, 2]
        if periodic_z:
            pz = zlo + (pz - zlo) - lz * math.floor((pz - zlo) / lz)
        nc = wall_candidates(px, py, pz, ri, walls, wall_kin, cand_w, cand_n, cand_p, cand_d, cand_tri, cand_feat,
                             near_t, near_feat, near_p, near_d2, contacts.list_start, contacts.list_triangles,
                             contacts.listed, kn * n_walls)
        # --- match candidates to history slots
        for s in range(n_slots):
            slot_used[s] = False
        for k in range(nc):
            w = cand_w[k]
            best = -1
            best_dot = 0.5
            free = -1
            for s in range(n_slots):
                q = kn * n_slots + s
                if wall_slot_wall[q] == w and not slot_used[s]:
                    row = wall_slot_row[q]
                    dot = (wall_hist[row, W_NORMAL] * cand_n[k, 0] + wall_hist[row, W_NORMAL + 1] * cand_n[k, 1]
                           + wall_hist[row, W_NORMAL + 2] * cand_n[k, 2])
                    if dot > best_dot:
                        best_dot = dot
                        best = s
                elif wall_slot_wall[q] < 0 and free < 0:
                    free = s
            slot = best if best >= 0 else free
            if slot < 0:
                n_over += 1
                continue
            q = kn * n_slots + slot
            if best < 0:
                row = pool_take(wall_pool_free, wall_pool_lo, wall_pool_n_free, c)
                if row < 0:
                    n_over += 1
                    continue
                wall_touch[row] = TOUCH_NONE
                wall_slot_row[q] = row
                wall_slot_wall[q] = w
            row = wall_slot_row[q]
            slot_used[slot] = True
            wall_hist[row, W_NORMAL] = cand_n[k, 0]
            wall_hist[row, W_NORMAL + 1] = cand_n[k, 1]
            wall_hist[row, W_NORMAL + 2] = cand_n[k, 2]
            nx, ny, nz = cand_n[k, 0], cand_n[k, 1], cand_n[k, 2]
            kin = wall_kin[w]
            ox = cand_p[k, 0] - kin[K_ORIGIN]
            oy = cand_p[k, 1] - kin[K_ORIGIN + 1]
            oz = cand_p[k, 2] - kin[K_ORIGIN + 2]
            arm = cand_d[k]  # centre to contact point
            vrx, vry, vrz, wrx, wry, wrz = _wall_relative_velocity(vel, omega, i, arm, nx, ny, nz, ox, oy, oz,
                                                                   kin, law.wall_roll_absolute)
            mi = material[i]
            mw = wall_material[w]
            delta = ri - cand_d[k]
            f_n, ftx, fty, ftz, mrx, mry, mrz, t_new = contact_update(
                wall_hist, row, wall_touch[row], delta, nx, ny, nz, vrx, vry, vrz, wrx, wry, wrz, mass[i], ri,
                epsd_rolling_inertia_wall(mass[i], ri), y_eff_tab[mi, mw], g_eff_tab[mi, mw], gamma_tab[mi, mw],
                rest_tab[mi, mw], mu_tab[mi, mw], mur_tab[mi, mw], kn_tab[mi, mw], law, model, dt, time)
            wall_touch[row] = t_new
            fx = f_n * nx + ftx
            fy = f_n * ny + fty
            fz = f_n * nz + ftz
            force[i, 0] += fx
            force[i, 1] += fy
            force[i, 2] += fz
            cx = ny * ftz - nz * fty
            cy = nz * ftx - nx * ftz
            cz = nx * fty - ny * ftx
            torque[i, 0] += -arm * cx - mrx
            torque[i, 1] += -arm * cy - mry
            torque[i, 2] += -arm * cz - mrz
            # reaction on the wall: force -F at the contact point, torque about its origin
            wfb[w, 0] -= fx
            wfb[w, 1] -= fy
            wfb[w, 2] -= fz
            wtb[w, 0] += -(oy * fz - oz * fy) + mrx
            wtb[w, 1] += -(oz * fx - ox * fz) + mry
            wtb[w, 2] += -(ox * fy - oy * fx) + mrz
        # --- slots not touched this step: their contact ended
        for s in range(n_slots):
            q = kn * n_slots + s
            if wall_slot_wall[q] >= 0 and not slot_used[s]:
                row = wall_slot_row[q]
                if wall_touch[row] != TOUCH_NONE and wall_touch[row] != TOUCH_ENDED:
                    nx, ny, nz = wall_hist[row, W_NORMAL], wall_hist[row, W_NORMAL + 1], wall_hist[row, W_NORMAL + 2]
                    w = wall_slot_wall[q]
                    kin = wall_kin[w]
                    ox = px - ri * nx - kin[K_ORIGIN]
                    oy = py - ri * ny - kin[K_ORIGIN + 1]
                    oz = pz - ri * nz - kin[K_ORIGIN + 2]
                    vrx, vry, vrz, wrx, wry, wrz = _wall_relative_velocity(
                        vel, omega, i, ri, nx, ny, nz, ox, oy, oz, kin, law.wall_roll_absolute)
                    vn = vrx * nx + vry * ny + vrz * nz
                    wn = wrx * nx + wry * ny + wrz * nz
                    # the wall is out of reach now: its gap extrapolated over the step's drift
                    contact_separate(wall_hist, row, wall_hist[row, H_DELTA_OLD] - vn * dt,
                                     (vrx - vn * nx) * dt, (vry - vn * ny) * dt,
                                     (vrz - vn * nz) * dt, (wrx - wn * nx) * dt, (wry - wn * ny) * dt,
                                     (wrz - wn * nz) * dt)
                    contact_record_point(wall_hist, row, px - ri * nx, py - ri * ny, pz - ri * nz)
                    wall_touch[row] = TOUCH_ENDED
                    if n_ended < ended_rows.shape[1]:
                        ended_rows[c, n_ended, 0] = i
                        ended_rows[c, n_ended, 1] = q
                    n_ended += 1
                elif wall_touch[row] == TOUCH_NONE:
                    _release_wall(wall_slot_wall, wall_slot_row, q, wall_touch, wall_pool_free, wall_pool_lo,
                                  wall_pool_n_free, c)
    return n_ended, n_over


# ----------------------------------------------------------------------------------------------- integration

@njit(cache=True, inline="always")
def _half_kicks(mass, inertia, gravity, dt, i, fx, fy, fz, tx, ty, tz):
    """Velocity Verlet's half-kick of particle i: dv = (F/m + g) dt/2 and domega = T/I dt/2 (per axis)."""
    h = 0.5 * dt
    im = 1.0 / mass[i]
    ii = 1.0 / inertia[i]
    return ((fx * im + gravity[0]) * h, (fy * im + gravity[1]) * h, (fz * im + gravity[2]) * h,
            tx * ii * h, ty * ii * h, tz * ii * h)


@njit(cache=True, inline="always")
def _drift(pos, pos_ref, ref_weight, dt, i, vx, vy, vz):
    """x += v dt for particle i; returns its squared displacement since the last neighbour build, times its
    ``ref_weight`` (skin / s_i)^2 when there is one per particle (a single entry: all have the one skin)."""
    x = pos[i, 0] + vx * dt
    y = pos[i, 1] + vy * dt
    z = pos[i, 2] + vz * dt
    pos[i, 0] = x
    pos[i, 1] = y
    pos[i, 2] = z
    dx = x - pos_ref[i, 0]
    dy = y - pos_ref[i, 1]
    dz = z - pos_ref[i, 2]
    d2 = dx * dx + dy * dy + dz * dz
    if ref_weight.size > 1:
        d2 *= ref_weight[i]
    return d2


@njit(cache=True, parallel=True, error_model="numpy")
def first_half(pos, vel, omega, force, torque, mass, inertia, gravity, dt, fixed, pos_ref, ref_weight):
    """Velocity Verlet, first half: v += (F/m + g) dt/2, x += v dt, omega += T/I dt/2; F and T are then
    set to zero in ``force``/``torque``, which may be the first chunk's force buffer (Simulation shares it
    with the state) and which :func:`finish_step` fills again at the block's end.

    Returns the largest squared displacement since the last neighbour build (pos_ref), each weighted by
    ``ref_weight`` (:func:`_drift`); NaN if any.
    """
    n = pos.shape[0]
    n_parts = max(1, min(n, INTEGRATION_PARTS))
    part_max = np.zeros(n_parts)
    for c in prange(n_parts):
        m = 0.0
        for i in range(c * n // n_parts, (c + 1) * n // n_parts):
            fx, fy, fz = force[i, 0], force[i, 1], force[i, 2]
            tx, ty, tz = torque[i, 0], torque[i, 1], torque[i, 2]
            force[i, 0] = force[i, 1] = force[i, 2] = 0.0
            torque[i, 0] = torque[i, 1] = torque[i, 2] = 0.0
            if fixed[i]:
                continue
            ax, ay, az, bx, by, bz = _half_kicks(mass, inertia, gravity, dt, i, fx, fy, fz, tx, ty, tz)
            vx, vy, vz = vel[i, 0] + ax, vel[i, 1] + ay, vel[i, 2] + az
            vel[i, 0], vel[i, 1], vel[i, 2] = vx, vy, vz
            omega[i, 0] += bx
            omega[i, 1] += by
            omega[i, 2] += bz
            d2 = _drift(pos, pos_ref, ref_weight, dt, i, vx, vy, vz)
            if d2 > m or d2 != d2:  # a NaN, once met, stays
                m = d2
        part_max[c] = m
    return _nan_max(part_max)


@njit(cache=True, parallel=True, error_model="numpy")
def finish_step(buffers, force, torque, pos, vel, omega, mass, inertia, gravity, dt, fixed, pos_ref, ref_weight,
                go_on):
    """The end of a step in one pass over the particles: F = sum of the per-chunk buffers (each over its window,
    :func:`buffer_window`; left zero for the next step), the second half-kick, and, if ``go_on``, the first half
    of the next step
    (the same half-kick again, then the drift); otherwise F and T are stored in ``force``/``torque``
    (which may be buffer 0: Simulation shares it with the state, 48 B per particle less memory).

    One pass instead of three (sum the buffers, second half, first half): the particle arrays are
    streamed once. Wall forces are added into buffer 0 beforehand. Returns the largest squared
    displacement since pos_ref, weighted as in :func:`first_half` (0 when not ``go_on``; NaN if any).
    """
    n = force.shape[0]
    force_buf, torque_buf, buf_start, buf_first = buffers.force, buffers.torque, buffers.start, buffers.first
    nb = buf_first.size
    n_parts = max(1, min(n, INTEGRATION_PARTS))
    part_max = np.zeros(n_parts)
    for c in prange(n_parts):
        m = 0.0
        for i in range(c * n // n_parts, (c + 1) * n // n_parts):
            fx = fy = fz = tx = ty = tz = 0.0
            for b in range(nb):
                # particles outside a buffer's window get nothing from its chunk
                r = buf_start[b] + i - buf_first[b]
                if r < buf_start[b] or r >= buf_start[b + 1]:
                    continue
                fx += force_buf[r, 0]
                fy += force_buf[r, 1]
                fz += force_buf[r, 2]
                tx += torque_buf[r, 0]
                ty += torque_buf[r, 1]
                tz += torque_buf[r, 2]
                force_buf[r, 0] = force_buf[r, 1] = force_buf[r, 2] = 0.0
                torque_buf[r, 0] = torque_buf[r, 1] = torque_buf[r, 2] = 0.0
            if not go_on:
                # the state keeps the forces for the next block's first half and for loggers; within
                # a block they live in registers only (48 B per particle and step less traffic). Written
                # after the buffers are emptied: ``force`` may be buffer 0 itself
                force[i, 0], force[i, 1], force[i, 2] = fx, fy, fz
                torque[i, 0], torque[i, 1], torque[i, 2] = tx, ty, tz
            if fixed[i]:
                continue
            ax, ay, az, bx, by, bz = _half_kicks(mass, inertia, gravity, dt, i, fx, fy, fz, tx, ty, tz)
            vx, vy, vz = vel[i, 0] + ax, vel[i, 1] + ay, vel[i, 2] + az
            wx, wy, wz = omega[i, 0] + bx, omega[i, 1] + by, omega[i, 2] + bz
            if go_on:
                vx, vy, vz = vx + ax, vy + ay, vz + az
                wx, wy, wz = wx + bx, wy + by, wz + bz
                d2 = _drift(pos, pos_ref, ref_weight, dt, i, vx, vy, vz)
                if d2 > m or d2 != d2:
                    m = d2
            vel[i, 0], vel[i, 1], vel[i, 2] = vx, vy, vz
            omega[i, 0], omega[i, 1], omega[i, 2] = wx, wy, wz
        part_max[c] = m
    return _nan_max(part_max)


@njit(cache=True)
def _nan_max(x):
    """Largest entry, NaN if any entry is NaN."""
    m = 0.0
    for v in x:
        if not v <= m:
            m = v
            if v != v:
                return v
    return m


@njit(cache=True)
def max_overlap_ratio(pos, radius, pair_start, pair_j, periodic_z, lz):
    """Largest pair overlap divided by the smaller radius (instability check)."""
    worst = 0.0
    for i in range(pair_start.size - 1):
        for p in range(pair_start[i], pair_start[i + 1]):
            j = pair_j[p]
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            dz = pos[i, 2] - pos[j, 2]
            if periodic_z:
                dz -= lz * math.floor(dz / lz + 0.5)
            d = math.sqrt(dx * dx + dy * dy + dz * dz)
            ov = (radius[i] + radius[j] - d) / min(radius[i], radius[j])
            if ov > worst:
                worst = ov
    return worst


def pair_property_tables(youngs, poisson):
    """Y* and G* for every material pair (a wall of infinite modulus is allowed)."""
    n = len(youngs)
    y_eff = np.zeros((n, n))
    g_eff = np.zeros((n, n))
    for a in range(n):
        for b in range(n):
            y_eff[a, b] = effective_youngs_modulus(youngs[a], poisson[a], youngs[b], poisson[b])
            g_eff[a, b] = effective_shear_modulus(youngs[a], poisson[a], youngs[b], poisson[b])
    return y_eff, g_eff


__all__ = ["pair_forces", "wall_forces", "first_half", "finish_step", "collect_events", "collect_listed_events"]
