"""The compiled step loop: runs steps until a neighbour rebuild, a logger, a full event buffer or the end.

Python calls :func:`run_block` once per block of steps, never per particle or per step.
"""

from __future__ import annotations

import math
import time as clock

import numpy as np
from numba import njit, objmode

from millsim.dem.kernels import (
    collect_events,
    collect_listed_events,
    finish_step,
    first_half,
    pair_forces,
    wall_forces,
)
from millsim.dem.detection import rotate_about_axis
from millsim.dem.layout import (
    K_ANGLE,
    K_AXIS,
    K_COS,
    K_FREE,
    K_MASS,
    K_SHIFT,
    K_SHIFT_BUILT,
    K_SIN,
    K_SPEED,
    K_VELOCITY,
    K_WORLD_VELOCITY,
)
from millsim.dem.pool import PAIR_POOL_MIN_FREE, WALL_POOL_MIN_FREE, pool_low

ENDED_LIST_CAPACITY = 256  # ended contacts listed per chunk and step before the full scan takes over ...
ENDED_PER_PARTICLE = 1 / 32  # ... plus this many per particle of the chunk's share: in a dense charge some
# 0.5 % of the particles end a contact each step, and an overflowing list falls back to a serial scan over
# every pair (its cost at 1M particles: VALIDATION.md, scaling)


@njit(cache=True)
def ended_list_capacity(n_particles, n_chunks):
    """Ended contacts a chunk can list in one step before :func:`collect_events`' full scan is needed."""
    return ENDED_LIST_CAPACITY + int(ENDED_PER_PARTICLE * n_particles / max(n_chunks, 1))

STOP_DONE = 0
STOP_REBUILD = 1
STOP_EVENTS_FULL = 2
STOP_NAN = 3
STOP_FLUSH_AND_REBUILD = 4

# what run_block counts (one int64 array the driver sums over calls)
C_WALL_CONTACTS_DROPPED = 0  # no free slot (raise wall_slots) or pool row
C_PAIR_CONTACTS_DROPPED = 1  # no pool row (should stay 0)
C_EVENT_FULL_SCANS = 2  # steps whose ended contacts overflowed their lists (a slow serial scan)
C_REBUILD_DISPLACEMENT = 3  # rebuilds asked because a particle moved half the skin ...
C_REBUILD_PAIR_POOL = 4  # ... because a pair-pool segment ran low ...
C_REBUILD_WALL_POOL = 5  # ... because a wall-pool segment ran low ...
C_REBUILD_WALL_MOTION = 6  # ... because a mesh would turn by half the skin (a rebuild with several causes counts in each)
N_COUNTERS = 7

# where a step's time goes when the driver profiles (float64 seconds, summed over calls)
T_PAIRS = 0  # pair_forces
T_WALLS = 1  # wall_forces and the per-wall sums
T_EVENTS = 2  # ended contacts to event rows
T_INTEGRATION = 3  # finish_step (buffers summed, second half-kick, next first half) and the first half of a block
T_REBUILD = 4  # neighbour rebuilds (timed by the driver, in Python)
N_TIMERS = 5


@njit(cache=True)
def _now():
    """time.perf_counter() from compiled code (about 1 microsecond a call; only when profiling)."""
    with objmode(t="float64"):
        t = clock.perf_counter()
    return t


@njit(cache=True, inline="always")
def wall_surface_travel(kin, rho_out, built_angle, dt):
    """How far a wall's surface will have moved at the next step since its near-wall list was made (m), at most:
    a mesh turns by rho_out |angle - built| at its farthest point from the axis (a plane's or cylinder's rho_out
    is 0: their surface does not move as they turn), and a floating mesh's translation adds its own length to
    that radius and its change since then."""
    turn = abs(kin[K_ANGLE] + kin[K_SPEED] * dt - built_angle)
    if kin[K_MASS] == 0.0:
        return rho_out * turn
    dx = kin[K_SHIFT] + kin[K_VELOCITY] * dt
    dy = kin[K_SHIFT + 1] + kin[K_VELOCITY + 1] * dt
    dz = kin[K_SHIFT + 2] + kin[K_VELOCITY + 2] * dt
    reach = rho_out + math.sqrt(dx * dx + dy * dy + dz * dz)
    dx -= kin[K_SHIFT_BUILT]
    dy -= kin[K_SHIFT_BUILT + 1]
    dz -= kin[K_SHIFT_BUILT + 2]
    return reach * turn + math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True, inline="always")
def wall_moved_since_built(kin, built_angle):
    """Whether a wall turned, or a floating mesh moved, since its near-wall list was made."""
    return kin[K_ANGLE] != built_angle or (kin[K_MASS] > 0.0 and (
        kin[K_SHIFT] != kin[K_SHIFT_BUILT] or kin[K_SHIFT + 1] != kin[K_SHIFT_BUILT + 1]
        or kin[K_SHIFT + 2] != kin[K_SHIFT_BUILT + 2]))


@njit(cache=True, inline="always")
def float_translate(kin, dt):
    """A floating mesh's drift of a leapfrog step: shift += v dt (own frame), and v turned into the world frame
    for the contacts' relative velocity (walls.Floating)."""
    for a in range(3):
        kin[K_SHIFT + a] += kin[K_VELOCITY + a] * dt
    wx, wy, wz = rotate_about_axis(kin[K_VELOCITY], kin[K_VELOCITY + 1], kin[K_VELOCITY + 2], kin[K_AXIS],
                                   kin[K_AXIS + 1], kin[K_AXIS + 2], kin[K_COS], kin[K_SIN])
    kin[K_WORLD_VELOCITY], kin[K_WORLD_VELOCITY + 1], kin[K_WORLD_VELOCITY + 2] = wx, wy, wz


@njit(cache=True, inline="always")
def float_kick(kin, fx, fy, fz, gravity, dt):
    """A floating mesh's kick of a leapfrog step: v += P R(-angle) (F + m g) dt / m, F the particles' force on it
    (world frame), P the projection on its free axes (walls.Floating)."""
    m = kin[K_MASS]
    ax, ay, az = rotate_about_axis(fx / m + gravity[0], fy / m + gravity[1], fz / m + gravity[2], kin[K_AXIS],
                                   kin[K_AXIS + 1], kin[K_AXIS + 2], kin[K_COS], -kin[K_SIN])
    kin[K_VELOCITY] += kin[K_FREE] * ax * dt
    kin[K_VELOCITY + 1] += kin[K_FREE + 1] * ay * dt
    kin[K_VELOCITY + 2] += kin[K_FREE + 2] * az * dt


@njit(cache=True, error_model="numpy")
def run_block(n_steps, dt, time0, skin, model, law, particles, pairs, contacts, loads, buffers, events, n_events,
              counters, timers, profile):
    """Advance up to ``n_steps``; returns (steps done, stop reason, events now in the buffer).

    ``model``: the Model (laws' tables, walls, box, gravity); ``law``: the LawChoice the loop is compiled for
    (millsim.dem.law_choice); ``particles``, ``pairs`` (the neighbour list and its history pool), ``contacts``
    (the wall-contact slots and theirs), ``loads`` (the walls' kinematics and the loads on them), ``buffers``:
    millsim.dem.structures. Accumulates per wall: force and torque of the last step, their time integrals
    (impulse and angular impulse about the wall's origin) and the work the wall's rotation did (torque . Omega dt).
    ``counters`` (C_*): contacts dropped, full event scans and the causes of the rebuilds asked for. A particle
    that moved half the skin since the last neighbour build, or a mesh that would turn or float by half the skin at
    its rim (the near-wall list holds the particles within the skin of a wall where it was), ends the block with a
    rebuild; so does a history pool running low, which the rebuild lays out with fresh headroom. With ``profile``,
    each kernel's wall time is added to ``timers`` (T_*).

    Each step: the walls turn to the new time (a floating mesh drifts by its rate); pair forces, then wall
    forces (into the first pair buffer), summed per wall (a floating mesh is kicked by its sum and its weight);
    ended contacts become events (before the velocities change); then the second half-kick and, unless the
    block ends, the first half of the next step.
    """
    if n_steps <= 0:
        return 0, STOP_DONE, n_events
    pos, vel, omega = particles.position, particles.velocity, particles.angular_velocity
    force, torque, mass, inertia = particles.force, particles.torque, particles.mass, particles.inertia
    fixed, particle_id = particles.fixed, particles.particle_id
    pos_ref, ref_weight, gravity = pairs.reference_position, pairs.reference_weight, model.gravity
    n = pos.shape[0]
    wall_force_buf, wall_torque_buf = buffers.wall_force, buffers.wall_torque
    wall_kin, wall_force, wall_torque, wall_work = loads.kinematics, loads.force, loads.torque, loads.work
    wall_impulse, wall_angular_impulse = loads.impulse, loads.angular_impulse
    half_skin = 0.5 * skin
    half_skin_sq = half_skin * half_skin
    rho_out = model.walls.radial_extent[:, 1]
    built_angle = contacts.built_angle
    n_walls = model.walls.type.size
    n_pair_chunks = pairs.chunks.size - 1
    n_wall_chunks = contacts.chunks.size - 1
    pair_ended = np.zeros(n_pair_chunks, np.int64)
    wall_ended = np.zeros(n_wall_chunks, np.int64)
    pair_cap = ended_list_capacity(pos.shape[0], n_pair_chunks)
    wall_cap = ended_list_capacity(contacts.near.size, n_wall_chunks)
    pair_ended_rows = np.zeros((n_pair_chunks, pair_cap, 2), np.int64)
    wall_ended_rows = np.zeros((n_wall_chunks, wall_cap, 2), np.int64)
    wall_over = np.zeros(n_wall_chunks, np.int64)
    pair_dropped = np.zeros(n_pair_chunks, np.int64)
    for w in range(n_walls):
        # a mesh turned or moved (or set turning faster) since its near-wall list was made, beyond what the list
        # covers at the first step: rebuild before any step
        if wall_moved_since_built(wall_kin[w], built_angle[w]) and wall_surface_travel(
                wall_kin[w], rho_out[w], built_angle[w], dt) > half_skin:
            counters[C_REBUILD_WALL_MOTION] += 1
            return 0, STOP_REBUILD, n_events
    t0 = _now() if profile else 0.0
    max_d2 = first_half(pos, vel, omega, force, torque, mass, inertia, gravity, dt, fixed, pos_ref, ref_weight)
    if profile:
        timers[T_INTEGRATION] += _now() - t0
    for s in range(n_steps):
        if profile:
            t0 = _now()
        time = time0 + (s + 1) * dt
        # advance wall angles (and floating meshes) to the new time
        for w in range(n_walls):
            wall_kin[w, K_ANGLE] += wall_kin[w, K_SPEED] * dt
            wall_kin[w, K_COS] = math.cos(wall_kin[w, K_ANGLE])
            wall_kin[w, K_SIN] = math.sin(wall_kin[w, K_ANGLE])
            if wall_kin[w, K_MASS] > 0.0:
                float_translate(wall_kin[w], dt)
        pair_forces(particles, pairs, model.contact, law, model.box, dt, time, buffers, pair_ended, pair_ended_rows,
                    pair_dropped)
        counters[C_PAIR_CONTACTS_DROPPED] += pair_dropped.sum()
        if profile:
            t1 = _now()
            timers[T_PAIRS] += t1 - t0
            t0 = t1
        if n_walls > 0:
            # into the first pair buffer (all particles, from row 0): the pair kernel is done with it, and each
            # near particle is visited by one wall chunk only
            wall_forces(particles, model.walls, wall_kin, contacts, model.contact, law, model.box, dt, time,
                        buffers.force[:n], buffers.torque[:n], wall_force_buf, wall_torque_buf, wall_ended, wall_over,
                        wall_ended_rows)
            for w in range(n_walls):
                for a in range(3):
                    f = 0.0
                    t = 0.0
                    for c in range(wall_force_buf.shape[0]):
                        f += wall_force_buf[c, w, a]
                        t += wall_torque_buf[c, w, a]
                    wall_force[w, a] = f
                    wall_torque[w, a] = t
                    wall_impulse[w, a] += f * dt
                    wall_angular_impulse[w, a] += t * dt
                om = wall_kin[w, K_SPEED]
                wall_work[w] += om * (wall_torque[w, 0] * wall_kin[w, K_AXIS] + wall_torque[w, 1] * wall_kin[w, K_AXIS + 1]
                                      + wall_torque[w, 2] * wall_kin[w, K_AXIS + 2]) * dt
                if wall_kin[w, K_MASS] > 0.0:
                    float_kick(wall_kin[w], wall_force[w, 0], wall_force[w, 1], wall_force[w, 2], gravity, dt)
            counters[C_WALL_CONTACTS_DROPPED] += wall_over.sum()
        if profile:
            t1 = _now()
            timers[T_WALLS] += t1 - t0
            t0 = t1
        # events need only the contact histories, so they are collected before the velocities change
        if pair_ended.sum() + wall_ended.sum() > 0:
            k = collect_listed_events(pairs, pair_ended, pair_ended_rows, contacts, wall_ended, wall_ended_rows,
                                      particle_id, mass, time, events[n_events:])
            if k < 0:
                counters[C_EVENT_FULL_SCANS] += 1
                k = collect_events(pairs, contacts, particle_id, mass, time, events[n_events:])
            n_events += min(k, events.shape[0] - n_events)
        else:
            k = 0
        if profile:
            t1 = _now()
            timers[T_EVENTS] += t1 - t0
            t0 = t1
        # the buffer is handed over while there is still room for twice this step's events: the
        # lists' collection then never finds it too small (the full scan it would fall back to is
        # serial over every pair)
        full = n_events + 2 * k + 64 > events.shape[0]
        # why the block ends after this step, if it does (the displacement test is on the positions
        # this step's forces were computed at, as before the first half of the next step; a mesh's on the
        # angle of the next step, so that no step's wall forces see a mesh turned further than half the skin
        # at its farthest point from the axis since the near-wall list was made)
        reason = -1
        moved = max_d2 > half_skin_sq
        wall_moved = False
        for w in range(n_walls):
            if wall_surface_travel(wall_kin[w], rho_out[w], built_angle[w], dt) > half_skin:
                wall_moved = True
        pair_pool_low = pool_low(pairs.pool_n_free, PAIR_POOL_MIN_FREE)
        wall_pool_low = pool_low(contacts.pool_n_free, WALL_POOL_MIN_FREE)
        if not math.isfinite(max_d2):
            reason = STOP_NAN
        elif moved or wall_moved or pair_pool_low or wall_pool_low:
            # a rebuild is never skipped, even when the event buffer filled in the same step
            reason = STOP_FLUSH_AND_REBUILD if full else STOP_REBUILD
            if moved:
                counters[C_REBUILD_DISPLACEMENT] += 1
            if wall_moved:
                counters[C_REBUILD_WALL_MOTION] += 1
            if pair_pool_low:
                counters[C_REBUILD_PAIR_POOL] += 1
            if wall_pool_low:
                counters[C_REBUILD_WALL_POOL] += 1
        elif full:
            reason = STOP_EVENTS_FULL
        elif s == n_steps - 1:
            reason = STOP_DONE
        # the second half of this step and, unless the block ends here, the first half of the next
        max_d2 = finish_step(buffers, force, torque, pos, vel, omega, mass, inertia, gravity, dt, fixed, pos_ref,
                             ref_weight, reason < 0)
        if profile:
            timers[T_INTEGRATION] += _now() - t0
        if reason >= 0:
            return s + 1, reason, n_events
    return n_steps, STOP_DONE, n_events
