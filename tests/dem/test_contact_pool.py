"""Contact history pooled per contact: nothing lost across rebuilds, no contact dropped, wall slots only near walls."""

import numpy as np
import pytest

from millsim.dem import Cylinder, Plane
from tests.dem.conftest import make_sim, steel

R = 0.005


def touching_lattice(n_side):
    """A simple cubic bed whose neighbours overlap by 0.1 % of R: every lattice pair touches at step 1."""
    g = np.arange(n_side) * 2 * R * (1 - 5e-4)
    return np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)


def test_a_bed_placed_touching_starts_every_contact_in_the_first_step():
    n_side = 16
    sim = make_sim(steel(e=0.5, mu=0.3, youngs=1e8), "hertz")
    sim.add_particles(touching_lattice(n_side), R, "steel")
    sim.run(steps=1)
    assert sim.pair_contacts_dropped == 0
    assert sim.n_contacts() == 3 * n_side**2 * (n_side - 1)  # the lattice's nearest-neighbour bonds


def _chain(in_use, free_pairs, gap, speed):
    """A chain of spheres along x, each listing its right neighbour: the first ``in_use`` pairs touching (with a
    history row), the other ``free_pairs`` without a row, their surfaces ``gap`` apart, the odd spheres moving
    at ``speed`` along y."""
    n = in_use + free_pairs + 1
    x = np.concatenate([2 * R * np.arange(in_use + 1), 2 * R * in_use + (2 * R + gap) * np.arange(1, free_pairs + 1)])
    pos = np.column_stack([x, np.zeros(n), np.zeros(n)])
    vel = np.zeros((n, 3))
    vel[1::2, 1] = speed
    start = np.concatenate([np.arange(n), [n - 1]]).astype(np.int64)
    pj = np.arange(1, n).astype(np.int32)
    src = np.where(np.arange(n - 1) < in_use, 0, -1).astype(np.int64)
    return pos, vel, np.full(n, R), start, pj, src, np.array([0, n], np.int64)


def _head_on_pairs():
    """2025 pairs of spheres at rest a hundredth of the skin apart, which get no rows beyond the minimum at the first
    rebuild; then set moving head-on towards each other along x (not at a rebuild), all touch in the second step."""
    sim = make_sim(steel(e=0.5, mu=0.3, youngs=1e8), "hertz")
    gap = 0.01 * R  # the skin is 0.75 R
    x, y = np.meshgrid(np.arange(45) * 6 * R, np.arange(45) * 3 * R, indexing="ij")
    left = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
    right = left + (2 * R + gap, 0.0, 0.0)
    ids = sim.add_particles(np.vstack([left, right]), R, "steel")
    sim.run(steps=1)
    speed = 0.75 * gap / sim.time_step  # each pair closes 1.5 gaps a step
    sim.state.velocity[:, 0] = np.where(np.isin(sim.state.particle_id, ids[:2025]), speed, -speed)  # rows sorted
    return sim


def test_contacts_that_start_beyond_the_pool_are_reported_and_get_rows_at_the_next_rebuild():
    sim = _head_on_pairs()
    with pytest.warns(RuntimeWarning, match="computed for that step from a spare row"):
        sim.run(steps=2)
    assert 0 < sim.pair_contacts_dropped < 2025 and sim.rebuilds_by_cause["pair_pool"] >= 1
    assert sim.n_contacts() == 2025  # every pair has a row after the rebuild
    sim.run(steps=1)
    assert sim.n_contacts() == 2025


def test_contacts_beyond_the_pool_push_on_time_as_with_room_for_all(monkeypatch):
    # head-on Hertz contacts without tangential motion: the force of a step depends on the overlap and its rate
    # alone, so the contacts computed from the spare row at their first step give the velocities of a pool with
    # room for all, to the last bit, and the collisions end as they do there
    import millsim.dem.simulation as simulation

    short = _head_on_pairs()
    with pytest.warns(RuntimeWarning):
        short.run(steps=40)
    monkeypatch.setattr(simulation, "PAIR_POOL_MIN_FREE", 4096)
    roomy = _head_on_pairs()
    roomy.run(steps=40)
    assert short.pair_contacts_dropped > 1000 and roomy.pair_contacts_dropped == 0
    a, b = np.argsort(short.state.particle_id), np.argsort(roomy.state.particle_id)
    for name in ("position", "velocity"):
        assert np.array_equal(getattr(short.state, name)[a], getattr(roomy.state, name)[b]), name
    assert np.all(short.state.velocity[a][:2025, 0] < 0)  # the left spheres rebounded


def _free_rows_beyond_headroom(in_use, imminent, min_free):
    """The free rows a rebuild gives one pool segment with ``in_use`` rows and ``imminent`` contacts about to
    start, less its headroom (a quarter of the rows in use, at least ``min_free``)."""
    from millsim.dem.pool import relayout, segment_headroom

    _, _, _, _, _, n_free = relayout(np.zeros(in_use, np.int64), np.zeros(in_use, np.int8),
                                     np.array([0, in_use], np.int64), np.zeros((1, 4)), np.zeros(1, np.int8),
                                     np.zeros(0, np.int64), np.asarray(imminent, np.int64), min_free)
    return int(n_free[0]) - segment_headroom(in_use, min_free)


@pytest.mark.parametrize("in_use, about_to_touch, extra", [
    (0, 1000, 1000),  # a bed placed touching: room for all its contacts, the minimum of 256 besides
    (9000, 1000, 0),  # a moving charge: its headroom of 2250 rows holds them
    (4000, 2000, 1256),  # headroom 1000: the larger, 2000 + 256, is given
])
def test_a_pool_segment_gets_the_larger_of_its_headroom_and_the_contacts_about_to_start(in_use, about_to_touch,
                                                                                       extra):
    from millsim.dem.pool import PAIR_POOL_MIN_FREE, imminent_pair_contacts

    imminent = imminent_pair_contacts(*_chain(in_use, about_to_touch, 0.0, 0.0), 1e-6, 1e-4, False, 0.0)
    assert imminent.tolist() == [about_to_touch]
    assert _free_rows_beyond_headroom(in_use, imminent, PAIR_POOL_MIN_FREE) == extra


@pytest.mark.parametrize("speed, about_to_touch", [
    (0.0, 0),  # at rest 10 micrometres apart: none can touch
    (0.08, 0),  # 1 micrometre of round-off allowed, 0.08 m/s x 1e-4 s = 8 more: none closes its gap in time
    (0.10, 1000),  # 1 + 10 micrometres: all of them may
])
def test_pairs_count_as_about_to_touch_when_their_relative_speed_can_close_the_gap(speed, about_to_touch):
    from millsim.dem.pool import imminent_pair_contacts

    got = imminent_pair_contacts(*_chain(0, 1000, 1e-5, speed), 1e-6, 1e-4, False, 0.0)
    assert got.tolist() == [about_to_touch]


@pytest.mark.parametrize("touching, free, extra", [
    (0, 1000, 1000),  # a bed landing on a floor: a row for each near particle, the minimum of 64 besides
    (900, 100, 0),  # a moving charge: its headroom of 225 rows holds the 100 not yet touching
    (400, 600, 564),  # headroom 100: the larger, 600 + 64, is given
])
def test_a_wall_pool_segment_gets_the_larger_of_its_headroom_and_a_row_per_near_particle_not_touching(touching,
                                                                                                   free, extra):
    from millsim.dem.pool import WALL_POOL_MIN_FREE, imminent_wall_contacts

    slots = 3
    src = np.full((touching + free, slots), -1, np.int64)
    src[:touching, 1] = np.arange(touching)  # one contact each, in the middle slot
    imminent = imminent_wall_contacts(src.ravel(), np.array([0, touching + free], np.int64), slots)
    assert imminent.tolist() == [free]
    assert _free_rows_beyond_headroom(touching, imminent, WALL_POOL_MIN_FREE) == extra


def test_a_bed_landing_on_a_floor_starts_every_wall_contact_in_one_step():
    # a 40 x 40 layer released a tenth of the skin above a plane: all land in the same step, 100 in each of the
    # wall pool's 16 segments on two threads (200 in 8 on one), more than its minimum of 64
    sim = make_sim(steel(e=0.5, mu=0.3, youngs=1e8), "hertz", gravity=(0, 0, -9.81), skin=R)
    sim.add_wall(Plane((0, 0, 0), (0, 0, 1), "wall"))
    g = np.arange(40) * 2.2 * R
    xx, yy = np.meshgrid(g, g, indexing="ij")
    sim.add_particles(np.column_stack([xx.ravel(), yy.ravel(), np.full(1600, 1.1 * R)]), R, "steel",
                      velocities=np.tile([0.0, 0.0, -0.5], (1600, 1)))
    sim.run(steps=1)
    while sim.n_contacts() == 0 and sim.state.velocity[0, 2] < 0:
        sim.run(steps=1)
    assert sim.n_contacts() == 1600
    assert sim.wall_contact_overflow == 0 and sim.wall_contacts_lost == 0


def test_history_survives_any_number_of_rebuilds():
    # a sphere pressed on a plane by gravity and dragged sideways at constant speed sticks and then
    # slides: with a skin so small that the list is rebuilt every few steps the tangential spring
    # and the energy integrals come out as with a skin that never rebuilds
    results = []
    for skin in (1e-7, 1e-2):
        sim = make_sim(steel(e=0.5, mu=0.3, youngs=1e8), "hertz", gravity=(0, 0, -9.81), skin=skin,
                       time_step_fraction=0.1)
        sim.add_wall(Plane((0, 0, 0), (0, 0, 1), "wall"))
        sim.add_particles([[0, 0, R], [3 * R, 0, R]], R, "steel")
        sim.run(0.02)
        sim.state.velocity[:, 0] = 0.01
        sim.state.velocity[:, 1] = 0.004
        sim.run(0.05)
        results.append((sim.n_rebuilds, sim.state.velocity.copy(), sim.state.angular_velocity.copy(),
                        sim.contact_work_in_progress()))
    (reb_small, v_small, w_small, e_small), (reb_big, v_big, w_big, e_big) = results
    assert reb_small > 100 and reb_big < 5
    np.testing.assert_allclose(v_small, v_big, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(w_small, w_big, rtol=1e-9, atol=1e-9)
    assert e_small == pytest.approx(e_big, rel=1e-9)
    assert e_big > 0.0


def test_only_particles_near_a_wall_hold_wall_slots_and_none_is_lost():
    # a settled bed in a rotating drum: the bed's core never meets the shell, so it holds no wall
    # slots; the open wall contacts all survive the rebuilds
    sim = make_sim(steel(e=0.5, mu=0.5, youngs=1e7), "hertz", gravity=(0, -9.81, 0), periodic_z=(0.0, 0.042))
    sim.add_wall(Cylinder(0.1, "wall", angular_speed=3.0))
    g = np.arange(-0.085, 0.086, 0.0105)
    xx, yy, zz = np.meshgrid(g, g, np.arange(4) * 0.0105, indexing="ij")
    pos = np.stack([xx.ravel(), yy.ravel(), zz.ravel()], 1)
    pos = pos[np.hypot(pos[:, 0], pos[:, 1]) < 0.09]
    sim.add_particles(pos + np.random.default_rng(2).uniform(-2e-4, 2e-4, pos.shape), R, "steel")
    sim.run(0.5)
    n = len(sim.state)
    assert sim.n_rebuilds > 10
    assert sim.wall_contacts_lost == 0 and sim.wall_contact_overflow == 0 and sim.pair_contacts_dropped == 0
    near = sim.near_wall_count()
    ref = sim._pairs.reference_position  # positions at the last rebuild
    rho = np.hypot(ref[:, 0], ref[:, 1])
    # a particle fast at the rebuild has a skin s_i of its own and reaches (s_i - skin) / 2 farther
    own_skin = sim.skin / np.sqrt(sim._pairs.reference_weight)
    reach = R + 0.5 * (own_skin - sim.skin) + sim.skin
    # exactly the particles that were within their reach of the shell are listed
    assert near == np.count_nonzero(0.1 - rho < reach + 1e-12) and near < 0.6 * n


def test_user_columns_follow_their_particles_through_sorting_removal_and_addition():
    """A column the engine never reads (say a rock's fracture energy) stays with its particle when the state is
    re-sorted for locality at rebuilds, when particles are removed and when others are added without it."""
    from millsim.dem import Materials, Simulation

    mats = Materials().add("steel", 7800.0, 1e8, 0.3)
    mats.set_pair("steel", "steel", 0.6, 0.3, 0.0)
    sim = Simulation(mats, gravity=(0, 0, 0))
    rng = np.random.default_rng(2)
    pos = np.stack(np.meshgrid(*[np.arange(6) * 0.03] * 3, indexing="ij"), -1).reshape(-1, 3)
    ids = sim.add_particles(pos, 0.01, "steel", velocities=rng.normal(0, 0.5, (216, 3)),
                            columns={"fracture_energy": np.arange(216) * 1.5})
    sim.run(steps=400)  # rebuilds sort the particles
    assert not np.array_equal(sim.state.particle_id, ids)
    np.testing.assert_array_equal(sim.state.columns["fracture_energy"], sim.state.particle_id * 1.5)
    sim.remove_particles(ids[:10])
    sim.add_particles([[1.0, 1.0, 1.0]], 0.01, "steel")
    e = sim.state.columns["fracture_energy"]
    new = sim.state.particle_id == ids.max() + 1
    assert np.isnan(e[new]).all() and np.array_equal(e[~new], sim.state.particle_id[~new] * 1.5)


def _touches_a_wall(sim, i):
    """Whether particle i touches some wall now (the wall kernel's own detection)."""
    from millsim.dem.detection import MAX_CELL_TRIANGLES, MAX_WALL_CANDIDATES, wall_candidates

    m, t = MAX_WALL_CANDIDATES, MAX_CELL_TRIANGLES
    scratch = (np.empty(m, np.int64), np.empty((m, 3)), np.empty((m, 3)), np.empty(m), np.empty(m, np.int64),
               np.empty(m, np.int64), np.empty(t, np.int64), np.empty(t, np.int64), np.empty((t, 3)), np.empty(t))
    zlo, zhi = sim.periodic_z
    x, y, z = sim.state.position[i]
    z = zlo + (z - zlo) % (zhi - zlo)
    nw = len(sim.walls)  # no triangle lists: every mesh's grid is searched
    lists = (np.zeros(nw + 1, np.int64), np.zeros(0, np.int64), np.zeros(nw, np.int8), 0)
    return wall_candidates(x, y, z, sim.state.radius[i], sim.model.walls, sim._wall_kin, *scratch, *lists) > 0


def lifter_drum(angular_speed, positions):
    from millsim.geometry import lifter_liner_mesh

    sim = make_sim(steel(e=0.5, mu=0.5, youngs=1e7), "hertz", periodic_z=(0.0, 0.04))
    sim.add_wall(lifter_liner_mesh(0.2, 0.04, 6, 0.02, 0.02, "wall", angular_speed=angular_speed, n_z=2))
    sim.add_particles(positions, R, "steel")
    return sim


def test_a_turning_lifter_mesh_lists_only_particles_within_reach_and_every_touching_one():
    # spheres at rest between the lifters, which turn into them at 2 m/s at the shell: at every step each
    # sphere that touches the mesh is in the near-wall list (the list follows the turning mesh), and the
    # list holds fewer than the annulus between lifter tips and shell that a turn-proof test would keep
    from matplotlib.path import Path

    from millsim.geometry.liners import lifter_liner_profile

    g = np.arange(-0.093, 0.094, 0.0101)
    xx, yy, zz = np.meshgrid(g, g, np.arange(3) * 0.0131 + 0.006, indexing="ij")
    pos = np.stack([xx.ravel(), yy.ravel(), zz.ravel()], 1)
    pos = pos[np.hypot(pos[:, 0], pos[:, 1]) > 0.06]
    # in the cavity (inside the profile) and clear of every shell and lifter face by 0.1 mm
    prof = lifter_liner_profile(0.2, 6, 0.02, 0.02)
    a, b = prof, np.roll(prof, -1, axis=0)
    ab = b - a
    t = np.clip(np.einsum("pkd,kd->pk", pos[:, None, :2] - a, ab) / np.einsum("kd,kd->k", ab, ab), 0.0, 1.0)
    gap = np.linalg.norm(pos[:, None, :2] - (a + t[..., None] * ab), axis=-1).min(axis=1)
    pos = pos[Path(prof).contains_points(pos[:, :2]) & (gap > R + 1e-4)]
    sim = lifter_drum(20.0, pos)
    sim.run(steps=1)
    missed, listed, annulus = [], [], []

    def check(s):
        near = set(s._wall_contacts.near.tolist())
        missed.extend(i for i in range(len(s.state)) if _touches_a_wall(s, i) and i not in near)
        listed.append(len(near))
        r = np.hypot(s._pairs.reference_position[:, 0], s._pairs.reference_position[:, 1])
        annulus.append(np.count_nonzero(r > 0.08 - R - s.skin))

    sim.attach(check, sim.time_step)
    sim.run(0.03)  # a tenth of a turn
    assert missed == []
    # the first rebuilds are the mesh's alone (the spheres still at rest), the later ones those of the spheres
    # it has knocked into motion
    assert sim.rebuilds_by_cause["wall_motion"] >= 2 and sim.wall_contacts_lost == 0
    assert sim.wall_contact_overflow == 0 and np.count_nonzero(sim.events["j"] < 0) > 20  # lifters hit spheres
    assert max(n / a for n, a in zip(listed, annulus)) < 0.7  # 0.38-0.56 of it


def test_a_turning_mesh_asks_for_a_rebuild_each_time_its_rim_would_move_half_the_skin():
    """One sphere at rest on the axis, far from the mesh: only the mesh moves. After a rebuild at angle a0 the
    step whose next angle a0 + (m + 1) omega dt puts the rim (rho_out) more than skin / 2 away rebuilds: a
    rebuild every m steps."""
    omega = 20.0
    sim = lifter_drum(omega, [[0.0, 0.0, 0.02]])
    sim.run(steps=1)
    rho_out = float(sim.model.walls.radial_extent[0, 1])
    assert rho_out == pytest.approx(0.1, rel=1e-9)
    dt = sim.time_step
    m = int(np.floor(0.5 * sim.skin / (rho_out * omega * dt))) - 1
    while rho_out * omega * (m + 1) * dt <= 0.5 * sim.skin:
        m += 1
    start = dict(sim.rebuilds_by_cause)
    n_steps = 50 * m
    sim.run(steps=n_steps)
    causes = {name: sim.rebuilds_by_cause[name] - start[name] for name in start}
    assert causes["wall_motion"] in (n_steps // m - 1, n_steps // m)
    assert causes["displacement"] == 0 and sim.near_wall_count() == 0
