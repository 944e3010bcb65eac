"""The step loop's bookkeeping: the fused end of step, and contacts that all end in the same step."""

import numpy as np
import pytest

from millsim.dem.kernels import buffer_windows, finish_step, first_half
from millsim.dem.structures import StepBuffers
from tests.dem.conftest import make_sim, steel

R = 0.005


def whole_buffers(force_buf, torque_buf):
    """StepBuffers whose chunks' windows all span every particle, from (chunks, N, 3) arrays (views of them)."""
    nb, n, _ = force_buf.shape
    return StepBuffers(force_buf.reshape(nb * n, 3), torque_buf.reshape(nb * n, 3), np.arange(nb + 1) * n,
                       np.zeros(nb, np.int64), np.zeros((1, 1, 3)), np.zeros((1, 1, 3)))


def arrays(n, rng):
    return dict(force_buf=rng.normal(size=(2, n, 3)), torque_buf=rng.normal(size=(2, n, 3)) * 1e-3,
                pos=rng.uniform(size=(n, 3)), vel=rng.normal(size=(n, 3)), omega=rng.normal(size=(n, 3)),
                mass=rng.uniform(0.5, 2.0, n), inertia=rng.uniform(0.5, 2.0, n) * 1e-5)


def verlet_by_hand(a, gravity, dt, fixed, pos_ref, go_on):
    """F = sum of buffers; v += (F/m + g) dt/2 (twice if going on), x += v dt; omega likewise."""
    f = a["force_buf"].sum(axis=0)
    t = a["torque_buf"].sum(axis=0)
    dv = (f / a["mass"][:, None] + gravity) * 0.5 * dt
    dw = t / a["inertia"][:, None] * 0.5 * dt
    move = ~fixed[:, None]
    kicks = 2 if go_on else 1
    vel = a["vel"] + kicks * dv * move
    omega = a["omega"] + kicks * dw * move
    pos = a["pos"] + (vel * dt * move if go_on else 0.0)
    d2 = ((pos - pos_ref) ** 2).sum(axis=1)
    return f, t, pos, vel, omega, (d2[~fixed].max() if go_on else 0.0)


@pytest.mark.parametrize("go_on", [True, False])
def test_fused_end_of_step_is_the_sum_of_buffers_then_both_half_kicks_and_the_drift(go_on):
    rng = np.random.default_rng(2)
    n = 1000
    a = arrays(n, rng)
    fixed = np.zeros(n, np.bool_)
    fixed[::97] = True
    gravity = np.array([0.0, -9.81, 0.0])
    dt = 1e-4
    pos_ref = a["pos"] - rng.uniform(-1e-3, 1e-3, (n, 3))
    f_ref, t_ref, pos_ref_out, vel_ref, omega_ref, d2_ref = verlet_by_hand(a, gravity, dt, fixed, pos_ref, go_on)
    force, torque = np.zeros((n, 3)), np.zeros((n, 3))
    d2 = finish_step(whole_buffers(a["force_buf"], a["torque_buf"]), force, torque, a["pos"], a["vel"], a["omega"],
                     a["mass"], a["inertia"], gravity, dt, fixed, pos_ref, np.ones(1), go_on)
    if go_on:  # within a block the forces live in registers; the state gets them at the block's end
        assert not force.any() and not torque.any()
    else:
        np.testing.assert_allclose(force, f_ref, rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(torque, t_ref, rtol=1e-14, atol=1e-17)
    np.testing.assert_allclose(a["vel"], vel_ref, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(a["omega"], omega_ref, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(a["pos"], pos_ref_out, rtol=1e-14, atol=1e-15)
    assert d2 == pytest.approx(d2_ref, rel=1e-12)
    assert not a["force_buf"].any() and not a["torque_buf"].any()  # left zero for the next step


def test_a_chunk_s_buffer_window_adds_to_its_particles_only_and_is_left_zero():
    # chunk 1 writes to particles 400..699: its 300 rows add to those, the rest of the sum is chunk 0's
    rng = np.random.default_rng(5)
    n, first = 1000, 400
    a = arrays(n, rng)
    whole_f, whole_t = a["force_buf"].copy(), a["torque_buf"].copy()
    window = first + np.arange(300)
    outside = np.setdiff1d(np.arange(n), window)
    whole_f[1, outside] = whole_t[1, outside] = 0.0
    windowed = StepBuffers(np.concatenate([whole_f[0], whole_f[1, window]]),
                           np.concatenate([whole_t[0], whole_t[1, window]]), np.array([0, n, n + 300]),
                           np.array([0, first]), np.zeros((1, 1, 3)), np.zeros((1, 1, 3)))
    force, torque = np.zeros((n, 3)), np.zeros((n, 3))
    args = (a["pos"], a["vel"], a["omega"], a["mass"], a["inertia"], np.zeros(3), 1e-4, np.zeros(n, np.bool_),
            a["pos"].copy(), np.ones(1), False)
    finish_step(windowed, force, torque, *args)
    assert np.array_equal(force, whole_f.sum(axis=0)) and np.array_equal(torque, whole_t.sum(axis=0))
    assert not windowed.force.any() and not windowed.torque.any()


def test_a_chunk_s_buffer_window_spans_the_particles_it_writes_to_and_is_addressed_by_particle():
    from millsim.dem.kernels import buffer_window

    # 100 particles; chunk 1 (50..79) writes to its own and, from its pairs, to 31 and 92; chunk 2 (80..99) has no
    # pairs: its own particles
    counts = np.zeros(100, np.int64)
    counts[60] = 2
    pair_start = np.concatenate([[0], np.cumsum(counts)])
    start, first = buffer_windows(pair_start, np.array([31, 92], np.int32), np.array([0, 50, 80, 100]))
    assert first.tolist() == [0, 31, 80] and start.tolist() == [0, 100, 162, 182]
    buffers = StepBuffers(np.zeros((182, 3)), np.zeros((182, 3)), start, first, np.zeros((1, 1, 3)),
                          np.zeros((1, 1, 3)))
    # chunk c's view: row p for particle p, so its window's first particle (31, 80) at the window's first row
    assert [buffer_window(buffers, c) for c in range(3)] == [(0, 100), (100 - 31, 162), (162 - 80, 182)]
    # one chunk: the state's rows alone
    start, first = buffer_windows(pair_start, np.array([31, 92], np.int32), np.array([0, 100]))
    assert first.tolist() == [0] and start.tolist() == [0, 100]


def test_the_displacement_that_ends_a_block_is_weighted_by_each_particle_s_own_skin():
    # a particle with twice the skin moves twice as far before the list must be rebuilt: (skin / s_i)^2 = 1/4
    rng = np.random.default_rng(4)
    n = 1000
    a = arrays(n, rng)
    fixed = np.zeros(n, np.bool_)
    gravity, dt = np.array([0.0, -9.81, 0.0]), 1e-4
    pos_ref = a["pos"] - rng.uniform(-1e-3, 1e-3, (n, 3))
    weight = np.where(rng.random(n) < 0.1, 0.25, 1.0)
    *_, pos, _, _, _ = verlet_by_hand(a, gravity, dt, fixed, pos_ref, True)
    d2 = finish_step(whole_buffers(a["force_buf"], a["torque_buf"]), np.zeros((n, 3)), np.zeros((n, 3)), a["pos"],
                     a["vel"], a["omega"], a["mass"], a["inertia"], gravity, dt, fixed, pos_ref, weight, True)
    assert d2 == pytest.approx((((pos - pos_ref) ** 2).sum(axis=1) * weight).max(), rel=1e-12)


def test_a_nan_anywhere_is_the_largest_displacement():
    rng = np.random.default_rng(3)
    n = 500
    a = arrays(n, rng)
    a["force_buf"][1, 321, 2] = np.nan
    args = (a["pos"], a["vel"], a["omega"], a["mass"], a["inertia"], np.zeros(3), 1e-4, np.zeros(n, np.bool_),
            a["pos"].copy(), np.ones(1))
    assert np.isnan(finish_step(whole_buffers(a["force_buf"], a["torque_buf"]), np.zeros((n, 3)), np.zeros((n, 3)),
                                *args, True))
    # the NaN force is in the state now; the next block's first half finds it too
    assert np.isnan(first_half(a["pos"], a["vel"], a["omega"], a["force_buf"][1], a["torque_buf"][1],
                               a["mass"], a["inertia"], np.zeros(3), 1e-4, np.zeros(n, np.bool_), a["pos"].copy(),
                               np.ones(1)))


@pytest.mark.parametrize("n_pairs", [40, 1500])
def test_contacts_ending_in_one_step_all_become_events(n_pairs):
    # head-on pairs on a grid, all touching, bouncing and separating in the same steps: 1500 pairs
    # overflow the per-chunk lists of ended contacts (the full scan takes over), 40 do not
    side = int(np.ceil(np.sqrt(n_pairs)))
    k = np.arange(n_pairs)
    x, y = (k % side) * 4 * R, (k // side) * 4 * R
    gap = 0.004 * R  # closer than 1 % of the skin: the history pool makes room for them all at once
    a = np.column_stack([x, y, np.zeros(n_pairs)])
    b = np.column_stack([x, y, np.full(n_pairs, 2 * R + gap)])
    v = 0.5
    sim = make_sim(steel(e=0.6, mu=0.0), "hertz", time_step_fraction=0.05)
    sim.add_particles(np.vstack([a, b]), R, "steel",
                      velocities=np.vstack([np.tile([0, 0, v], (n_pairs, 1)), np.tile([0, 0, -v], (n_pairs, 1))]))
    e0 = sim.kinetic_energy()
    sim.run(0.01)  # some 10 contact durations
    ev = sim.events
    assert len(ev) == n_pairs and sim.pair_contacts_dropped == 0
    ids = np.sort(np.column_stack([ev["i"], ev["j"]]), axis=1)
    np.testing.assert_array_equal(np.sort(ids[:, 1] - ids[:, 0]), np.full(n_pairs, n_pairs))  # a with its b
    # identical isolated collisions: identical energies; their sum is the kinetic energy lost
    lost = 0.5 * (sim.state.mass[0] / 2) * (2 * v) ** 2 * (1 - 0.6 ** 2)
    np.testing.assert_allclose(ev["e_normal"], ev["e_normal"][0], rtol=1e-9)
    assert ev["e_normal"][0] == pytest.approx(lost, rel=0.02)  # restitution 0.6 within 1 %
    assert ev.dissipated_energy == pytest.approx(e0 - sim.kinetic_energy(), rel=1e-9)
    assert (sim.event_full_scans > 0) == (n_pairs == 1500)


def test_a_lone_sphere_asks_for_a_rebuild_each_time_it_has_moved_half_the_skin():
    """A sphere gliding at v through an empty periodic box: the displacement test fires after the first step
    k with k v dt > skin / 2, so N steps give N // k rebuilds, each for displacement, none for a pool."""
    sim = make_sim(steel(), "hertz", periodic_z=(0.0, 1.0), skin=0.004, time_step=1e-4)
    sim.add_particles([[0.0, 0.0, 0.5], [0.5, 0.5, 0.5]], R, "steel", velocities=[[0.0, 0.0, 1.3], [0.0, 0.0, 1.3]])
    sim.run(steps=1)
    start = dict(sim.rebuilds_by_cause)
    sim.run(steps=600)
    k = int(0.002 / (1.3 * 1e-4)) + 1  # 16 steps of 0.13 mm move a sphere past 2 mm
    causes = {name: sim.rebuilds_by_cause[name] - start[name] for name in start}
    assert causes == {"displacement": 600 // k, "wall_motion": 0, "pair_pool": 0, "wall_pool": 0,
                      "set_up_or_changed": 0}


def test_the_kernel_profile_accounts_for_the_step_loop_and_is_off_by_default():
    import time

    sim = make_sim(steel(), "hertz", gravity=(0, -9.81, 0))
    from millsim.dem import Plane

    sim.add_wall(Plane((0, 0, 0), (0, 1, 0), "wall"))
    g = np.arange(5) * 0.0105
    xx, yy, zz = np.meshgrid(g, g + 0.006, g, indexing="ij")
    sim.add_particles(np.stack([xx.ravel(), yy.ravel(), zz.ravel()], 1), R, "steel")
    sim.run(steps=200)
    assert sum(sim.kernel_profile().values()) == 0.0
    from millsim._validation import InputError

    with pytest.raises(InputError, match="profile = 'yes' is invalid"):
        sim.profile = "yes"
    sim.profile = True
    t0 = time.perf_counter()
    sim.run(steps=400)
    wall = time.perf_counter() - t0
    prof = sim.kernel_profile()
    assert set(prof) == {"pairs", "walls", "events", "integration", "rebuild"}
    assert prof["pairs"] > 0 and prof["walls"] > 0 and prof["integration"] > 0
    assert 0 < sum(prof.values()) <= wall


def _settling_bed():
    from millsim.dem import Plane
    from tests.dem.test_contact_pool import touching_lattice

    sim = make_sim(steel(e=0.5, mu=0.3), "hertz", gravity=(0.0, 0.0, -9.81))
    sim.add_wall(Plane((0, 0, -R), (0, 0, 1), "wall"))
    sim.add_particles(touching_lattice(6), R, "steel")
    return sim


def test_the_state_s_forces_held_in_the_first_force_buffer_are_the_whole_sum_and_survive_a_restore():
    whole, restored = _settling_bed(), _settling_bed()
    whole.run(0.01)
    whole.run(0.01)
    restored.run(0.01)
    # a checkpoint restored gives the state arrays of its own, no longer the buffer's
    restored.state.force = restored.state.force.copy()
    restored.state.torque = restored.state.torque.copy()
    restored.run(0.01)
    for name in ("position", "velocity", "angular_velocity", "force", "torque"):
        assert np.array_equal(getattr(whole.state, name), getattr(restored.state, name)), name
    assert np.shares_memory(restored.state.force, restored._buffers.force)
    # pair forces cancel: the particles' forces sum to minus the plane's load (pair and wall buffers both in)
    np.testing.assert_allclose(whole.state.force.sum(axis=0), -whole.wall_force[0], rtol=1e-9, atol=1e-9)
    assert whole.wall_force[0, 2] < -0.5 * 216 * whole.state.mass[0] * 9.81  # the bed rests on the plane
    arrays = [a for a in (*whole._pairs, *whole._wall_contacts, whole._buffers.force, whole._buffers.torque)
              if isinstance(a, np.ndarray)]
    separate = whole.state.nbytes() + sum(a.nbytes for a in arrays)
    assert separate - whole.memory_bytes() == 48 * 216  # the state's forces counted once


def test_a_simulation_restored_from_a_pickle_counts_the_state_s_forces_once_and_goes_on_bit_for_bit():
    import pickle

    whole = _settling_bed()
    whole.run(0.01)
    # protocol 5, as the checkpoints write: the buffers come back as views of arrays of their own
    restored = pickle.loads(pickle.dumps(whole, protocol=pickle.HIGHEST_PROTOCOL))
    whole.run(0.01)
    restored.run(0.01)
    for name in ("position", "velocity", "angular_velocity", "force", "torque"):
        assert np.array_equal(getattr(whole.state, name), getattr(restored.state, name)), name
    assert restored.state.force.ctypes.data == restored._buffers.force[0].ctypes.data
    assert restored.memory_bytes() == whole.memory_bytes()
