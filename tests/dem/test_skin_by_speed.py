"""The neighbour-list skin: its default, a skin per particle set by its speed, and a tumbling drum that misses no
contact with it."""

import numpy as np
import pytest

from millsim._validation import InputError
from millsim.dem.neighbor import skins_by_speed
from millsim.dem.simulation import default_skin
from tests.dem.conftest import make_sim, steel, tumbling_lifter_drum
from tests.dem.test_contact_pool import _touches_a_wall


def test_the_default_skin_is_three_quarters_of_the_smallest_radius_for_one_size_and_the_radius_for_a_spread():
    one_size = np.array([0.0075, 0.0075, 0.01])  # within a factor 2: one level of the search's grids
    assert default_skin(one_size) == 0.75 * 0.0075
    assert default_skin(np.array([0.004, 0.005, 0.05])) == 0.004  # a SAG charge's 4 to 50 mm
    assert default_skin(np.array([0.0075, 0.0149])) == 0.75 * 0.0075
    assert default_skin(np.array([0.0075, 0.015])) == 0.0075  # twice the smallest: two levels
    # fragments expected under half the smallest make the charge a spread, the skin still taken from the bodies there
    assert default_skin(one_size, expected_radii=[0.003]) == 0.0075
    sim = make_sim(steel(), "hertz")
    sim.add_particles(np.array([[0.0, 0.0, 0.0], [0.03, 0.0, 0.0]]), 0.006, "steel")
    sim.run(steps=1)
    assert sim.skin == 0.75 * 0.006
    given = make_sim(steel(), "hertz", skin=0.002)
    given.add_particles(np.array([[0.0, 0.0, 0.0], [0.03, 0.0, 0.0]]), 0.006, "steel")
    given.run(steps=1)
    assert given.skin == 0.002


def test_a_particle_s_skin_grows_with_its_speed_to_twice_the_skin_for_the_fastest_tenth():
    sim = make_sim(steel(), "hertz", skin=0.002)  # skin_by_speed is the default
    speeds = np.concatenate([np.full(95, 0.5), [1.0, 2.0, 3.0, 4.0, 5.0]])
    n = speeds.size
    sim.add_particles(np.column_stack([0.02 * np.arange(n), np.zeros(n), np.zeros(n)]), 0.005, "steel",
                      velocities=np.column_stack([np.zeros(n), speeds, np.zeros(n)]))
    sim.run(steps=1)
    # skin clip(v / v_ref, 1, 2) with v_ref = max(v_max / 2, v_90) = 2.5 m/s here
    expected = np.clip(sim.state.velocity[:, 1] / 2.5, 1.0, 2.0)
    np.testing.assert_allclose(sim.particle_skins(), 0.002 * expected, rtol=1e-12)
    assert np.count_nonzero(expected > 1.0) == 3
    sim.state.velocity[:] = (0.0, -3.0, 0.0)
    assert sim.particle_skins() is None  # a charge falling as one keeps the one skin
    sim.state.velocity[:] = 0.0
    assert sim.particle_skins() is None  # and so does one at rest
    with pytest.raises(InputError, match="skin_by_speed"):
        make_sim(steel(), "hertz", skin_by_speed="yes")


def test_the_skins_are_the_numpy_rule_to_the_last_bit():
    # v_ref = max(v_max / 2, np.quantile(|v|, 0.9)): a skin a bit off would list another pair at the margin
    def rule(vel):
        speed = np.sqrt((vel[:, 0] * vel[:, 0] + vel[:, 2] * vel[:, 2]) + vel[:, 1] * vel[:, 1])  # einsum's order
        v_max = float(speed.max())
        with np.errstate(invalid="ignore"):  # inf - inf in the quantile's interpolation
            v_ref = max(0.5 * v_max, float(np.quantile(speed, 0.9)))
        return 0.0075 * np.clip(speed / v_ref, 1.0, 2.0) if v_max > v_ref and np.isfinite(v_max) else None

    rng = np.random.default_rng(3)
    with_skins = 0
    for n in [1, 2, 3, 7, 10, 11, 999, 1000, 1001, 10240]:
        for case in range(6):
            vel = rng.normal(0.0, 1.0, (n, 3)) * rng.uniform(0.0, 3.0, (n, 1))
            if case == 1:
                vel[: n // 2] = vel[0]  # ties
            elif case == 2:
                vel[n // 2] = np.nan
            elif case == 3:
                vel[n // 2] = np.inf
            elif case == 4:
                vel[:] = (0.0, -3.0, 0.0)  # falling as one
            expected, skins = rule(vel), skins_by_speed(vel, 0.0075, 2.0, 0.9)
            if expected is None:
                assert skins.size == 0
            else:
                with_skins += 1
                assert np.array_equal(skins, expected)
    assert with_skins >= 25
    assert skins_by_speed(np.zeros((0, 3)), 0.0075, 2.0, 0.9).size == 0


def _tumbling(skin_by_speed, lists=True, check=None):
    sim = tumbling_lifter_drum(6.0, 0.5, skin_by_speed=skin_by_speed)
    sim.mesh_triangle_lists = lists
    if check is not None:
        sim.attach(check, 1e-9)  # after every step
    sim.run(0.3)
    return sim


def test_a_tumbling_charge_with_skins_by_speed_misses_no_contact_and_rebuilds_less():
    """At every step each touching pair is in the list and each particle touching the liner in the near-wall list;
    the listed triangles give the grid search's contacts bit for bit (the lists cover the wider reach); the list
    lasts longer than with one skin."""
    missed_pairs, missed_walls, wide = [], [], []

    def check(s):
        st = s.state
        d = st.position[:, None, :] - st.position[None, :, :]
        d[..., 2] -= 0.06 * np.round(d[..., 2] / 0.06)
        touching = np.linalg.norm(d, axis=-1) < st.radius[:, None] + st.radius[None, :]
        i, j = np.nonzero(np.triu(touching, 1))
        start, pj = s._pairs.start, s._pairs.j
        listed = {(min(a, b), max(a, b)) for a in range(len(st)) for b in pj[start[a]:start[a + 1]].tolist()}
        missed_pairs.extend(p for p in zip(i.tolist(), j.tolist()) if p not in listed)
        near = set(s._wall_contacts.near.tolist())
        # only a sphere past the lifter tips (0.13 m from the axis) can touch the liner
        outer = np.flatnonzero(np.hypot(st.position[:, 0], st.position[:, 1]) > 0.13 - st.radius - 1e-3)
        missed_walls.extend(k for k in outer.tolist() if k not in near and _touches_a_wall(s, k))
        wide.append(s._pairs.reference_weight.size > 1 and np.count_nonzero(s._pairs.reference_weight < 1.0))

    by_speed = _tumbling(True, check=check)
    assert missed_pairs == [] and missed_walls == []
    assert by_speed.wall_contacts_lost == 0 and by_speed.wall_contact_overflow == 0
    assert by_speed.pair_contacts_dropped == 0
    assert by_speed.rebuilds_by_cause["pair_pool"] == 0 and by_speed.rebuilds_by_cause["wall_pool"] == 0
    assert max(wide) >= 5  # some particles had the wider skins (at most a tenth: 12 of the 123)
    searched = _tumbling(True, lists=False)
    assert by_speed._wall_contacts.listed.any() and not searched._wall_contacts.listed.any()
    assert np.array_equal(by_speed.state.position, searched.state.position)
    assert np.array_equal(by_speed.wall_torque, searched.wall_torque) and by_speed.wall_torque[0, 2] != 0.0
    one_skin = _tumbling(False)
    assert by_speed.n_rebuilds < 0.85 * one_skin.n_rebuilds
