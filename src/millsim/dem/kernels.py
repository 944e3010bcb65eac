"""Numba kernels of the step loop: pair forces, wall forces, integration, event collection.

Forces are accumulated in one buffer per chunk of particles (``chunk_bounds``), then summed, so the
parallel loops never write to the same element: the pair list is a half list and each pair is
computed once.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from millsim.dem.contact import (
    P_WALL_ROLL_ABSOLUTE,
    H_DELTA_MAX,
    H_DELTA_OLD,
    H_E_LOADING,
    H_E_NORMAL,
    H_E_ROLLING,
    H_E_TANGENTIAL,
    H_SHEAR,
    H_T_START,
    H_V_IMPACT,
    N_HIST,
    TOUCH_ENDED,
    TOUCH_NONE,
    contact_record_point,
    contact_separate,
    contact_update,
)
from millsim.dem.pool import pool_give, pool_take
from millsim.dem.contact_laws import effective_shear_modulus, effective_youngs_modulus

WALL_PLANE = 0
WALL_CYLINDER = 1
WALL_MESH = 2

# event record columns (float64): see millsim.dem.events
EV_I, EV_J, EV_T_START, EV_T_END, EV_E_NORMAL, EV_E_TANGENTIAL, EV_E_ROLLING, EV_E_LOADING, EV_V_IMPACT, \
    EV_DELTA_MAX, EV_M_EFF, EV_X, EV_Y, EV_Z = range(14)
N_EV = 14
W_NORMAL = N_HIST  # wall-pool rows: the contact history, then the contact normal (3)
WALL_POOL_WIDTH = N_HIST + 3
INTEGRATION_PARTS = 64  # ranges of particles the integration splits into (each keeps its own largest displacement)


@njit(cache=True, parallel=True)
def pair_forces(pos, vel, omega, radius, mass, material, pair_start, pair_j, pair_row, hist, touch, pool_free,
                pool_lo, pool_n_free, y_eff_tab, g_eff_tab, gamma_tab, rest_tab, mu_tab, mur_tab, kn_tab, model, dt,
                time, periodic_z, lz, chunk_bounds, force_buf, torque_buf, ended_count, ended_rows, dropped):
    """Contact forces of all pairs of the half list into per-chunk buffers; marks contacts that ended.

    A pair's history is row ``pair_row[p]`` of the pool (``hist``, ``touch``; millsim.dem.pool),
    taken from the chunk's own segment when the pair first touches. A contact that finds its
    segment exhausted is counted in ``dropped`` and skipped (the step loop rebuilds, with fresh
    headroom, long before that can happen).
    """
    n_chunks = chunk_bounds.size - 1
    for c in prange(n_chunks):
        fb = force_buf[c]  # zero on entry: finish_step empties them as it sums
        tb = torque_buf[c]
        n_ended = 0
        n_dropped = 0
        for i in range(chunk_bounds[c], chunk_bounds[c + 1]):
            ri = radius[i]
            mi = material[i]
            for p in range(pair_start[i], pair_start[i + 1]):
                j = pair_j[p]
                row = pair_row[p]
                dx = pos[i, 0] - pos[j, 0]
                dy = pos[i, 1] - pos[j, 1]
                dz = pos[i, 2] - pos[j, 2]
                if periodic_z:
                    dz -= lz * math.floor(dz / lz + 0.5)
                rsq = dx * dx + dy * dy + dz * dz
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
                if row < 0:
                    row = pool_take(pool_free, pool_lo, pool_n_free, c)
                    if row < 0:
                        n_dropped += 1
                        continue
                    touch[row] = TOUCH_NONE
                    pair_row[p] = row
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
                ii = mass[i] * ri * ri
                ij = mass[j] * rj * rj
                i_roll = 1.4 * ii * ij / (ii + ij)
                f_n, ftx, fty, ftz, mrx, mry, mrz, t_new = contact_update(
                    hist, row, touch[row], delta, nx, ny, nz, vrx, vry, vrz, wrx, wry, wrz, m_eff, r_eff, i_roll,
                    y_eff_tab[mi, mj], g_eff_tab[mi, mj], gamma_tab[mi, mj], rest_tab[mi, mj], mu_tab[mi, mj],
                    mur_tab[mi, mj], kn_tab[mi, mj], model, dt, time)
                touch[row] = t_new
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
        ended_count[c] = n_ended
        dropped[c] = n_dropped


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
def collect_events(pair_start, pair_j, pair_row, hist, touch, pool_free, pool_lo, pool_n_free, pair_chunks,
                   wall_near, wall_slot_wall, wall_slot_row, wall_hist, wall_touch, wall_pool_free, wall_pool_lo,
                   wall_pool_n_free, wall_chunks, n_slots, particle_id, mass, time, out):
    """Copy ended pair and wall contacts into event rows ``out`` and give their pool rows back.

    Wall events have j = -1 - wall index. Returns the number written; when ``out`` fills up the
    remaining contacts stay flagged, to be collected once the caller has flushed the buffer.
    """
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
def collect_listed_events(pair_j, pair_row, hist, touch, pool_free, pool_lo, pool_n_free, pair_ended,
                          pair_ended_rows, wall_slot_wall, wall_slot_row, wall_hist, wall_touch, wall_pool_free,
                          wall_pool_lo, wall_pool_n_free, wall_ended, wall_ended_rows, particle_id, mass, time, out):
    """Like :func:`collect_events`, but visits only the contacts the kernels listed as ended this step.

    Chunks are collected in parallel, each into its own stretch of ``out`` (the order is that of
    the full scan: pair chunks, then wall chunks) and each giving rows back to its own pool segment.
    Returns the number written, or -1 when a list overflowed or ``out`` is too small (then the caller
    falls back to the full scan, which misses nothing).
    """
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
def _closest_point_triangle(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """Closest point of triangle abc to p and its feature: 0 face, 1-3 edge ab/bc/ca, 4-6 vertex a/b/c.

    Ericson (2005), Real-Time Collision Detection, sec. 5.1.5.
    """
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        return ax, ay, az, 4
    bpx, bpy, bpz = px - bx, py - by, pz - bz
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0.0 and d4 <= d3:
        return bx, by, bz, 5
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        v = d1 / (d1 - d3)
        return ax + v * abx, ay + v * aby, az + v * abz, 1
    cpx, cpy, cpz = px - cx, py - cy, pz - cz
    d5 = abx * cpx + aby * cpy + abz * cpz
    d6 = acx * cpx + acy * cpy + acz * cpz
    if d6 >= 0.0 and d5 <= d6:
        return cx, cy, cz, 6
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        w = d2 / (d2 - d6)
        return ax + w * acx, ay + w * acy, az + w * acz, 3
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return bx + w * (cx - bx), by + w * (cy - by), bz + w * (cz - bz), 2
    denom = 1.0 / (va + vb + vc)
    v = vb * denom
    w = vc * denom
    return ax + abx * v + acx * w, ay + aby * v + acy * w, az + abz * v + acz * w, 0


@njit(cache=True, inline="always")
def _rotate(x, y, z, ux, uy, uz, c, s):
    """Rodrigues rotation of (x, y, z) about unit axis u by the angle with cos c and sin s."""
    d = ux * x + uy * y + uz * z
    kx = uy * z - uz * y
    ky = uz * x - ux * z
    kz = ux * y - uy * x
    return (x * c + kx * s + ux * d * (1.0 - c), y * c + ky * s + uy * d * (1.0 - c),
            z * c + kz * s + uz * d * (1.0 - c))


@njit(cache=True, inline="always")
def _wall_relative_velocity(vel, omega, i, arm, nx, ny, nz, ox, oy, oz, kin, absolute_roll):
    """Velocity of particle i's surface relative to the wall's at a contact point, and the rolling spin.

    (ox, oy, oz) is the contact point relative to the wall's rotation origin, where the wall moves at
    Omega u x r; the particle's surface moves at v_i - arm omega_i x n. The rolling spin is
    omega_i - Omega u, or omega_i alone with ``absolute_roll`` (as LIGGGHTS).
    """
    om = kin[6]
    vrx = vel[i, 0] - arm * (omega[i, 1] * nz - omega[i, 2] * ny) - om * (kin[4] * oz - kin[5] * oy)
    vry = vel[i, 1] - arm * (omega[i, 2] * nx - omega[i, 0] * nz) - om * (kin[5] * ox - kin[3] * oz)
    vrz = vel[i, 2] - arm * (omega[i, 0] * ny - omega[i, 1] * nx) - om * (kin[3] * oy - kin[4] * ox)
    om_roll = 0.0 if absolute_roll else om
    return (vrx, vry, vrz, omega[i, 0] - om_roll * kin[3], omega[i, 1] - om_roll * kin[4],
            omega[i, 2] - om_roll * kin[5])


MAX_WALL_CANDIDATES = 16
MAX_CELL_TRIANGLES = 32
SMOOTH_FACET_COS = math.cos(math.radians(15.0))


@njit(cache=True, parallel=True)
def wall_forces(pos, vel, omega, radius, mass, material, wall_type, wall_geom, wall_kin, wall_material,
                mesh_tri, mesh_tri_start, mesh_grid_meta, mesh_grid_start, mesh_grid_tris, wall_near,
                wall_slot_wall, wall_slot_row, wall_hist, wall_touch, wall_pool_free, wall_pool_lo, wall_pool_n_free,
                n_slots, y_eff_tab, g_eff_tab, gamma_tab, rest_tab, mu_tab, mur_tab, kn_tab, model, dt, time,
                periodic_z, zlo, lz, chunk_bounds, force, torque, wall_force_buf, wall_torque_buf, ended_count,
                overflow_count, ended_rows):
    """Forces of all walls on the particles near them (added to ``force``/``torque``: in the step loop
    the first per-chunk pair buffer, which finish_step sums), and their reaction per wall.

    Only the particles listed in ``wall_near`` (those that can reach a wall before the next
    neighbour rebuild) are visited; chunks are ranges of that list. Particle ``wall_near[k]`` has
    ``n_slots`` wall-contact slots q = k n_slots + s: the wall it touches (``wall_slot_wall``) and a
    row of the wall pool (``wall_slot_row``: history, then the contact normal in columns
    W_NORMAL..W_NORMAL+2).

    wall_geom rows: plane (point 3, normal 3); cylinder (axis point 3, axis 3, radius); mesh (index).
    wall_kin rows: rotation origin (3), unit axis (3), angular speed (rad/s), angle now (rad), and
    its cosine and sine.
    Contacts are matched to history slots by wall index and normal direction.
    """
    n_walls = wall_type.size
    n_chunks = chunk_bounds.size - 1
    for c in prange(n_chunks):
        wfb = wall_force_buf[c]
        wtb = wall_torque_buf[c]
        wfb[:, :] = 0.0
        wtb[:, :] = 0.0
        n_ended = 0
        n_over = 0
        cand_w = np.empty(MAX_WALL_CANDIDATES, np.int64)
        cand_n = np.empty((MAX_WALL_CANDIDATES, 3))
        cand_p = np.empty((MAX_WALL_CANDIDATES, 3))
        cand_d = np.empty(MAX_WALL_CANDIDATES)
        cand_tri = np.empty(MAX_WALL_CANDIDATES, np.int64)
        cand_feat = np.empty(MAX_WALL_CANDIDATES, np.int64)
        slot_used = np.empty(n_slots, np.bool_)
        near_t = np.empty(MAX_CELL_TRIANGLES, np.int64)
        near_feat = np.empty(MAX_CELL_TRIANGLES, np.int64)
        near_p = np.empty((MAX_CELL_TRIANGLES, 3))
        near_d2 = np.empty(MAX_CELL_TRIANGLES)
        for kn in range(chunk_bounds[c], chunk_bounds[c + 1]):
            i = wall_near[kn]
            ri = radius[i]
            px, py, pz = pos[i, 0], pos[i, 1], pos[i, 2]
            if periodic_z:
                pz = zlo + (pz - zlo) - lz * math.floor((pz - zlo) / lz)
            nc = 0
            for w in range(n_walls):
                t = wall_type[w]
                g = wall_geom[w]
                if t == WALL_PLANE:
                    dist = (px - g[0]) * g[3] + (py - g[1]) * g[4] + (pz - g[2]) * g[5]
                    if dist < ri and nc < MAX_WALL_CANDIDATES:
                        cand_w[nc] = w
                        cand_n[nc, 0], cand_n[nc, 1], cand_n[nc, 2] = g[3], g[4], g[5]
                        cand_p[nc, 0], cand_p[nc, 1], cand_p[nc, 2] = px - dist * g[3], py - dist * g[4], pz - dist * g[5]
                        cand_d[nc] = dist
                        cand_tri[nc] = -1
                        nc += 1
                elif t == WALL_CYLINDER:
                    qx, qy, qz = px - g[0], py - g[1], pz - g[2]
                    a = qx * g[3] + qy * g[4] + qz * g[5]
                    rx, ry, rz = qx - a * g[3], qy - a * g[4], qz - a * g[5]
                    rho = math.sqrt(rx * rx + ry * ry + rz * rz)
                    dist = g[6] - rho
                    if dist < ri and rho > 0.0 and nc < MAX_WALL_CANDIDATES:
                        cand_w[nc] = w
                        cand_n[nc, 0], cand_n[nc, 1], cand_n[nc, 2] = -rx / rho, -ry / rho, -rz / rho
                        s = g[6] / rho
                        cand_p[nc, 0] = g[0] + a * g[3] + rx * s
                        cand_p[nc, 1] = g[1] + a * g[4] + ry * s
                        cand_p[nc, 2] = g[2] + a * g[5] + rz * s
                        cand_d[nc] = dist
                        cand_tri[nc] = -1
                        nc += 1
                else:
                    nc = _mesh_candidates(px, py, pz, ri, w, int(g[0]), wall_kin[w], mesh_tri, mesh_tri_start,
                                          mesh_grid_meta, mesh_grid_start, mesh_grid_tris, cand_w, cand_n, cand_p,
                                          cand_d, cand_tri, cand_feat, nc, near_t, near_feat, near_p, near_d2)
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
                ox, oy, oz = cand_p[k, 0] - kin[0], cand_p[k, 1] - kin[1], cand_p[k, 2] - kin[2]
                arm = cand_d[k]  # centre to contact point
                vrx, vry, vrz, wrx, wry, wrz = _wall_relative_velocity(vel, omega, i, arm, nx, ny, nz, ox, oy, oz,
                                                                       kin, model[P_WALL_ROLL_ABSOLUTE] > 0.0)
                mi = material[i]
                mw = wall_material[w]
                delta = ri - cand_d[k]
                f_n, ftx, fty, ftz, mrx, mry, mrz, t_new = contact_update(
                    wall_hist, row, wall_touch[row], delta, nx, ny, nz, vrx, vry, vrz, wrx, wry, wrz, mass[i], ri,
                    1.4 * mass[i] * ri * ri, y_eff_tab[mi, mw], g_eff_tab[mi, mw], gamma_tab[mi, mw],
                    rest_tab[mi, mw], mu_tab[mi, mw], mur_tab[mi, mw], kn_tab[mi, mw], model, dt, time)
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
                        ox, oy, oz = px - ri * nx - kin[0], py - ri * ny - kin[1], pz - ri * nz - kin[2]
                        vrx, vry, vrz, wrx, wry, wrz = _wall_relative_velocity(
                            vel, omega, i, ri, nx, ny, nz, ox, oy, oz, kin, model[P_WALL_ROLL_ABSOLUTE] > 0.0)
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
        ended_count[c] = n_ended
        overflow_count[c] = n_over


@njit(cache=True, inline="always")
def _point_on_triangle(mesh_tri, t, px, py, pz, tol):
    q = mesh_tri[t]
    cx, cy, cz, f = _closest_point_triangle(px, py, pz, q[0], q[1], q[2], q[3], q[4], q[5], q[6], q[7], q[8])
    dx, dy, dz = px - cx, py - cy, pz - cz
    return dx * dx + dy * dy + dz * dz < tol * tol


@njit(cache=True, inline="always")
def _mesh_candidates(px, py, pz, ri, w, mesh, kin, mesh_tri, mesh_tri_start, meta, grid_start, grid_tris, cand_w,
                     cand_n, cand_p, cand_d, cand_tri, cand_feat, nc, near_t, near_feat, near_p, near_d2):
    """Contacts of a sphere with one triangle mesh, without double counting across shared edges and vertices.

    The sphere is taken into the mesh's body frame (rotation by -angle about the kinematic axis).
    Triangle rows (18 floats): vertices a, b, c, unit normal, then flags of which edges (ab, bc, ca)
    and vertices can be contacted at all (convex or open ones: walls.mesh_feature_activity).
    Candidates are sorted face first, then edge, then vertex; an edge or vertex contact is dropped
    when it is inactive, when its closest point lies on a face in contact (a shared edge or vertex)
    or in the plane of one, so a flat surface split into triangles acts as one plane, a convex edge
    as one contact and a concave corner as its faces.
    """
    ox, oy, oz = kin[0], kin[1], kin[2]
    ux, uy, uz = kin[3], kin[4], kin[5]
    c = kin[8]  # cos and sin of the current angle, set once per step
    s = kin[9]
    bx, by, bz = _rotate(px - ox, py - oy, pz - oz, ux, uy, uz, c, -s)
    bx += ox
    by += oy
    bz += oz
    # grid meta: lo(3), h, n(3)
    gx = int(math.floor((bx - meta[mesh, 0]) / meta[mesh, 3]))
    gy = int(math.floor((by - meta[mesh, 1]) / meta[mesh, 3]))
    gz = int(math.floor((bz - meta[mesh, 2]) / meta[mesh, 3]))
    nxg, nyg, nzg = int(meta[mesh, 4]), int(meta[mesh, 5]), int(meta[mesh, 6])
    if gx < 0 or gy < 0 or gz < 0 or gx >= nxg or gy >= nyg or gz >= nzg:
        return nc
    cell = (gz * nyg + gy) * nxg + gx
    base = int(meta[mesh, 7])
    a = grid_start[base + cell]
    b = grid_start[base + cell + 1]
    if a == b:
        return nc
    # closest points of all triangles of the cell, once
    n_near = 0
    r2 = ri * ri
    for k in range(a, b):
        t = grid_tris[k]
        q = mesh_tri[t]
        # a triangle whose plane is a radius away or more is out of reach (exact, and one dot
        # product instead of the closest-point search: cells sized for the largest ball hold many)
        dn = (bx - q[0]) * q[9] + (by - q[1]) * q[10] + (bz - q[2]) * q[11]
        if dn >= ri or dn <= -ri:
            continue
        cpx, cpy, cpz, feat = _closest_point_triangle(bx, by, bz, q[0], q[1], q[2], q[3], q[4], q[5], q[6], q[7],
                                                      q[8])
        dx, dy, dz = bx - cpx, by - cpy, bz - cpz
        d2 = dx * dx + dy * dy + dz * dz
        if d2 >= r2 or d2 == 0.0:
            continue
        # a sphere behind a face (centre on the back side) is not in contact with it
        if feat == 0 and dx * q[9] + dy * q[10] + dz * q[11] <= 0.0:
            continue
        # flat and concave edges and their vertices are never contacts of their own (faces hold them);
        # a centre right above such an edge (both triangles report it) counts as a face contact
        if feat > 0 and q[11 + feat] == 0.0:
            dn = dx * q[9] + dy * q[10] + dz * q[11]
            if dn <= 0.0 or d2 - dn * dn > (1e-6 * ri) ** 2:
                continue
            feat = 0
        if n_near < MAX_CELL_TRIANGLES:
            near_t[n_near] = t
            near_feat[n_near] = feat
            near_p[n_near, 0], near_p[n_near, 1], near_p[n_near, 2] = cpx, cpy, cpz
            near_d2[n_near] = d2
            n_near += 1
    if n_near == 0:
        return nc
    first = nc
    tol = 1e-9 * ri
    for feature_pass in range(3):  # faces, then edges, then vertices
        for k in range(n_near):
            feat = near_feat[k]
            kind = 0 if feat == 0 else (1 if feat <= 3 else 2)
            if kind != feature_pass:
                continue
            t = near_t[k]
            q = mesh_tri[t]
            cpx, cpy, cpz = near_p[k, 0], near_p[k, 1], near_p[k, 2]
            dx, dy, dz = bx - cpx, by - cpy, bz - cpz
            if kind > 0:
                dup = False
                # against every face in contact, including those merged into a deeper facet below:
                # a merged face still holds its edges, or its neighbours' edges would act twice
                for k2 in range(n_near):
                    if near_feat[k2] != 0:
                        continue
                    tm = near_t[k2]
                    if _point_on_triangle(mesh_tri, tm, cpx, cpy, cpz, tol):
                        dup = True  # a shared edge or vertex of a face in contact
                        break
                    qm = mesh_tri[tm]
                    off = (cpx - qm[0]) * qm[9] + (cpy - qm[1]) * qm[10] + (cpz - qm[2]) * qm[11]
                    if abs(off) < tol:
                        dup = True  # an edge or vertex in the plane of a face in contact: same flat surface
                        break
                if not dup:
                    for m in range(first, nc):
                        if cand_feat[m] != 0 and _point_on_triangle(mesh_tri, cand_tri[m], cpx, cpy, cpz, tol):
                            dup = True  # a shared edge or vertex of an edge or vertex already in contact
                            break
                if dup:
                    continue
            d = math.sqrt(near_d2[k])
            if kind == 0:
                # faces of a tessellated smooth surface (normals within SMOOTH_FACET_COS) are one
                # contact, the deepest: otherwise a sphere at a shallow concave kink touches both
                # facets with nearly the same overlap and feels twice the force
                merged = False
                for m in range(first, nc):
                    if cand_feat[m] == 0:
                        qm = mesh_tri[cand_tri[m]]
                        if qm[9] * q[9] + qm[10] * q[10] + qm[11] * q[11] > SMOOTH_FACET_COS:
                            merged = True
                            if d < cand_d[m]:
                                _store_mesh_candidate(m, w, t, feat, d, dx, dy, dz, cpx, cpy, cpz, ox, oy, oz, ux,
                                                      uy, uz, c, s, cand_w, cand_n, cand_p, cand_d, cand_tri,
                                                      cand_feat)
                            break
                if merged:
                    continue
            if nc >= MAX_WALL_CANDIDATES:
                return nc
            _store_mesh_candidate(nc, w, t, feat, d, dx, dy, dz, cpx, cpy, cpz, ox, oy, oz, ux, uy, uz, c, s, cand_w,
                                  cand_n, cand_p, cand_d, cand_tri, cand_feat)
            nc += 1
    return nc


@njit(cache=True, inline="always")
def _store_mesh_candidate(k, w, t, feat, d, dx, dy, dz, cpx, cpy, cpz, ox, oy, oz, ux, uy, uz, c, s, cand_w, cand_n,
                          cand_p, cand_d, cand_tri, cand_feat):
    wnx, wny, wnz = _rotate(dx / d, dy / d, dz / d, ux, uy, uz, c, s)
    wpx, wpy, wpz = _rotate(cpx - ox, cpy - oy, cpz - oz, ux, uy, uz, c, s)
    cand_w[k] = w
    cand_n[k, 0], cand_n[k, 1], cand_n[k, 2] = wnx, wny, wnz
    cand_p[k, 0], cand_p[k, 1], cand_p[k, 2] = wpx + ox, wpy + oy, wpz + oz
    cand_d[k] = d
    cand_tri[k] = t
    cand_feat[k] = feat
    return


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
def _drift(pos, pos_ref, dt, i, vx, vy, vz):
    """x += v dt for particle i; returns its squared displacement since the last neighbour build."""
    x = pos[i, 0] + vx * dt
    y = pos[i, 1] + vy * dt
    z = pos[i, 2] + vz * dt
    pos[i, 0] = x
    pos[i, 1] = y
    pos[i, 2] = z
    dx = x - pos_ref[i, 0]
    dy = y - pos_ref[i, 1]
    dz = z - pos_ref[i, 2]
    return dx * dx + dy * dy + dz * dz


@njit(cache=True, parallel=True)
def first_half(pos, vel, omega, force, torque, mass, inertia, gravity, dt, fixed, pos_ref):
    """Velocity Verlet, first half: v += (F/m + g) dt/2, x += v dt, omega += T/I dt/2.

    Returns the largest squared displacement since the last neighbour build (pos_ref); NaN if any.
    """
    n = pos.shape[0]
    n_parts = max(1, min(n, INTEGRATION_PARTS))
    part_max = np.zeros(n_parts)
    for c in prange(n_parts):
        m = 0.0
        for i in range(c * n // n_parts, (c + 1) * n // n_parts):
            if fixed[i]:
                continue
            ax, ay, az, bx, by, bz = _half_kicks(mass, inertia, gravity, dt, i, force[i, 0], force[i, 1],
                                                 force[i, 2], torque[i, 0], torque[i, 1], torque[i, 2])
            vx, vy, vz = vel[i, 0] + ax, vel[i, 1] + ay, vel[i, 2] + az
            vel[i, 0], vel[i, 1], vel[i, 2] = vx, vy, vz
            omega[i, 0] += bx
            omega[i, 1] += by
            omega[i, 2] += bz
            d2 = _drift(pos, pos_ref, dt, i, vx, vy, vz)
            if d2 > m or d2 != d2:  # a NaN, once met, stays
                m = d2
        part_max[c] = m
    return _nan_max(part_max)


@njit(cache=True, parallel=True)
def finish_step(force_buf, torque_buf, force, torque, pos, vel, omega, mass, inertia, gravity, dt, fixed, pos_ref,
                go_on):
    """The end of a step in one pass over the particles: F = sum of the per-chunk buffers (left zero for
    the next step), the second half-kick, and, if ``go_on``, the first half of the next step
    (the same half-kick again, then the drift); otherwise F and T are stored in ``force``/``torque``.

    One pass instead of three (sum the buffers, second half, first half): the particle arrays are
    streamed once. Wall forces are added into buffer 0 beforehand. Returns the largest squared
    displacement since pos_ref (0 when not ``go_on``; NaN if any).
    """
    n = force.shape[0]
    nb = force_buf.shape[0]
    n_parts = max(1, min(n, INTEGRATION_PARTS))
    part_max = np.zeros(n_parts)
    for c in prange(n_parts):
        m = 0.0
        for i in range(c * n // n_parts, (c + 1) * n // n_parts):
            fx = fy = fz = tx = ty = tz = 0.0
            for b in range(nb):
                fx += force_buf[b, i, 0]
                fy += force_buf[b, i, 1]
                fz += force_buf[b, i, 2]
                tx += torque_buf[b, i, 0]
                ty += torque_buf[b, i, 1]
                tz += torque_buf[b, i, 2]
                force_buf[b, i, 0] = force_buf[b, i, 1] = force_buf[b, i, 2] = 0.0
                torque_buf[b, i, 0] = torque_buf[b, i, 1] = torque_buf[b, i, 2] = 0.0
            if not go_on:
                # the state keeps the forces for the next block's first half and for loggers; within
                # a block they live in registers only (48 B per particle and step less traffic)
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
                d2 = _drift(pos, pos_ref, dt, i, vx, vy, vz)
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


__all__ = ["pair_forces", "wall_forces", "first_half", "finish_step", "collect_events", "N_HIST", "N_EV"]
