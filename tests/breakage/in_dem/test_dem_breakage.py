"""Breakage inside a turning drum: mass conserved, the engine's lists valid across replacements, nothing changed
when nothing breaks."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from millsim.breakage.in_dem.dem_breakage import BREAKAGE_ENERGY, ORE

from .conftest import ROCK, one_rock_and_a_ball, small_drum_with_breakage


@pytest.fixture(scope="module")
def broken_drum():
    sim, bk = small_drum_with_breakage()
    history = []
    for _ in range(8):
        sim.run(0.25)
        history.append(bk.mass_balance_relative_error())
    return sim, bk, history


def test_mass_is_conserved_through_breakage_and_abrasion(broken_drum):
    sim, bk, history = broken_drum
    s = bk.summary()
    assert s["breakage_events"] >= 5 and s["fragments_inserted"] >= 5
    assert s["abraded_kg"] > 0 and s["damage_events"] > 1000
    assert max(history) < 1e-13
    rocks = sim.state.columns[ORE] > 0
    held = sim.state.mass[rocks].sum() + s["pending_fragment_kg"] + s["fines_kg"]
    assert held == pytest.approx(s["mass_in_kg"], rel=1e-13)


def test_the_neighbour_list_holds_every_touching_pair_after_replacements(broken_drum):
    sim, bk, _ = broken_drum
    st = sim.state
    period = 0.1
    tree = cKDTree(np.c_[st.position[:, :2] + 1.0, np.mod(st.position[:, 2], period)], boxsize=[np.inf, np.inf, period])
    pairs = tree.query_pairs(2 * st.radius.max())
    touching = {(min(i, j), max(i, j)) for i, j in pairs
                if np.linalg.norm(_minimum_image(st.position[i] - st.position[j], period)) < st.radius[i] + st.radius[j]}
    start, partner = sim._pairs.start, sim._pairs.j
    listed = {(min(i, int(j)), max(i, int(j))) for i in range(len(st)) for j in partner[start[i]:start[i + 1]]}
    assert touching and touching <= listed
    assert sim.max_overlap() < 0.2  # the run went on stable, fragments among the rest


def test_collisions_after_replacement_name_bodies_that_exist(broken_drum):
    sim, bk, _ = broken_drum
    seen = []
    listener = sim.events.subscribe(lambda rows: seen.append(rows[:, :2].copy()))
    sim.run(0.05)
    sim.events.unsubscribe(listener)
    ids = set(sim.state.particle_id.tolist())
    ev = np.vstack(seen)
    assert ev.shape[0] > 100
    assert set(ev[:, 0].astype(int)) <= ids | set(bk.removed_ids)
    others = ev[:, 1][ev[:, 1] >= 0].astype(int)
    assert set(others) <= ids | set(bk.removed_ids)


def test_a_replacement_conserves_linear_momentum_and_adds_no_kinetic_energy():
    sim, bk = one_rock_and_a_ball(min_fragment_size_m=0.004)
    st = sim.state
    st.velocity[0] = (1.0, -2.0, 0.5)
    st.angular_velocity[0] = (30.0, -10.0, 20.0)
    m, v = float(st.mass[0]), st.velocity[0].copy()
    ke_before = 0.5 * m * v @ v + 0.5 * float(st.inertia[0]) * st.angular_velocity[0] @ st.angular_velocity[0]
    st.columns[BREAKAGE_ENERGY][0] = 50.0 * float(st.columns["fracture_energy_j_per_kg"][0])  # hit hard
    bk.apply()
    st = sim.state
    frag = (st.particle_type == ROCK) & (st.columns[ORE] > 0)
    assert frag.sum() >= 3
    momentum = st.mass[frag] @ st.velocity[frag] + (m - st.mass[frag].sum()) * v  # pending and fines carry v
    np.testing.assert_allclose(momentum, m * v, rtol=1e-13, atol=1e-15)
    ke_after = 0.5 * np.sum(st.mass[frag] * np.sum(st.velocity[frag] ** 2, 1)) + 0.5 * np.sum(
        st.inertia[frag] * np.sum(st.angular_velocity[frag] ** 2, 1)) + 0.5 * (m - st.mass[frag].sum()) * v @ v
    assert ke_after <= ke_before * (1 + 1e-12)
    assert bk.summary()["max_kinetic_energy_gain_share"] <= 1e-12
    assert bk.mass_balance_relative_error() < 1e-14


def test_a_drum_where_nothing_breaks_runs_bit_for_bit_as_without_breakage():
    plain, _ = small_drum_with_breakage(breakage=False)
    unbreakable, bk = small_drum_with_breakage(e_inf=1e12, abrasion_rate=0.0, min_fragment_size_m=None)
    plain.run(0.2)
    unbreakable.run(0.2)
    assert bk.summary()["damage_events"] > 100  # the rocks took their collisions ...
    assert unbreakable.time_step == plain.time_step
    for name in ("position", "velocity", "angular_velocity"):
        order_a, order_b = np.argsort(plain.state.particle_id), np.argsort(unbreakable.state.particle_id)
        assert np.array_equal(getattr(plain.state, name)[order_a], getattr(unbreakable.state, name)[order_b])


def _minimum_image(d, period):
    d = d.copy()
    d[2] -= period * np.round(d[2] / period)
    return d
