"""A rock takes up the collisions it is in: breakage at its fracture energy, damage below it, the energy split."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from millsim.breakage.in_dem.dem_breakage import BREAKAGE_ENERGY, DAMAGE, FRACTURE_ENERGY, INITIAL_FRACTURE_ENERGY

from .conftest import collision, one_rock_and_a_ball


def tavares_damage(r, gamma):
    """D of the implicit damage equation, solved here by bracketing (not by the library's solver)."""
    return brentq(lambda d: d - (2 * gamma / (2 * gamma - 5 * d + 5) * r) ** (2 * gamma / 5), 0.0, 1.0 - 1e-15,
                  xtol=1e-15)


def rock_state(sim):
    c = sim.state.columns
    return {k: float(c[k][0]) for k in (FRACTURE_ENERGY, INITIAL_FRACTURE_ENERGY, DAMAGE, BREAKAGE_ENERGY)}


def test_a_rock_hit_exactly_at_its_fracture_energy_breaks():
    sim, _ = one_rock_and_a_ball(split="mass")  # split by mass, a wall leaves the whole energy to the rock
    m, e_f = float(sim.state.mass[0]), rock_state(sim)[FRACTURE_ENERGY]
    sim.events.append(collision(0, -1, loading=e_f * m))
    assert rock_state(sim)[BREAKAGE_ENERGY] == pytest.approx(e_f, rel=1e-14)


def test_a_hit_below_it_damages_the_rock_as_the_damage_equation_says():
    sim, _ = one_rock_and_a_ball(split="mass")
    m, e_f = float(sim.state.mass[0]), rock_state(sim)[FRACTURE_ENERGY]
    sim.events.append(collision(0, -1, loading=0.4 * e_f * m))
    d = tavares_damage(0.4, 3.0)
    after = rock_state(sim)
    assert after[BREAKAGE_ENERGY] == 0.0
    assert after[FRACTURE_ENERGY] == pytest.approx(e_f * (1 - d), rel=1e-10)
    assert after[DAMAGE] == pytest.approx(d, rel=1e-10)


def test_repeated_identical_hits_break_after_the_predicted_number_tavares():
    sim, _ = one_rock_and_a_ball(split="mass")
    m, e_f = float(sim.state.mass[0]), rock_state(sim)[FRACTURE_ENERGY]
    e_k = 0.3 * e_f
    expected, energy = 0, e_f  # impacts until E_k >= E_n, the fracture energy falling by (1 - D_n) each time
    while e_k < energy:
        energy *= 1 - tavares_damage(e_k / energy, 3.0)
        expected += 1
    expected += 1  # the impact that breaks it
    hits = 0
    while rock_state(sim)[BREAKAGE_ENERGY] == 0.0:
        sim.events.append(collision(0, -1, loading=e_k * m))
        hits += 1
        assert hits < 1000
    assert expected > 2
    assert hits == expected


def test_repeated_identical_hits_break_after_the_predicted_number_incremental():
    sim, _ = one_rock_and_a_ball("incremental", split="mass", elastic_threshold=2.0)
    m, e_b = float(sim.state.mass[0]), rock_state(sim)[INITIAL_FRACTURE_ENERGY]
    e_k = 2.0 + 0.15 * e_b
    hits = 0
    while rock_state(sim)[BREAKAGE_ENERGY] == 0.0:
        sim.events.append(collision(0, -1, loading=e_k * m))
        hits += 1
        assert hits < 1000
    assert hits == math.ceil(1 / 0.15 - 1e-12)  # sum of (E_k - E_0)/E_b reaches 1
    assert rock_state(sim)[BREAKAGE_ENERGY] == pytest.approx(hits * 0.15 * e_b, rel=1e-12)


def test_hits_below_the_elastic_threshold_leave_no_damage():
    sim, bk = one_rock_and_a_ball("incremental", split="mass", elastic_threshold=50.0)
    m = float(sim.state.mass[0])
    for _ in range(100):
        sim.events.append(collision(0, -1, loading=49.0 * m))
    assert rock_state(sim)[DAMAGE] == 0.0
    assert bk.summary()["collisions_by_class"]["rock-wall"]["below_minimum"] == 100


def test_below_the_minimum_energy_nothing_happens():
    sim, bk = one_rock_and_a_ball(minimum_energy_j=1e-3)
    before = rock_state(sim)
    sim.events.append(collision(0, -1, loading=0.99e-3))
    assert rock_state(sim) == before
    assert bk.summary()["collisions_below_minimum"] == 1


@pytest.mark.parametrize("split", ["stiffness", "mass"])
def test_a_rock_ball_collision_is_shared_as_the_split_says(split):
    # a rock four times as compliant as the steel: by stiffness it takes 4/5; by mass, m_r/(m_r + m_b)
    sim, _ = one_rock_and_a_ball(split=split, rock_youngs=0.5e9, steel_youngs=2e9)
    m_r, m_b = sim.state.mass[:2]
    e_f = rock_state(sim)[FRACTURE_ENERGY]
    share = 0.8 if split == "stiffness" else m_r / (m_r + m_b)
    energy = 0.999 * e_f * m_r / share  # just below breakage ...
    sim.events.append(collision(1, 0, loading=energy))
    assert rock_state(sim)[BREAKAGE_ENERGY] == 0.0
    assert rock_state(sim)[DAMAGE] == pytest.approx(tavares_damage(0.999, 3.0), rel=1e-9)
    sim2, _ = one_rock_and_a_ball(split=split, rock_youngs=0.5e9, steel_youngs=2e9)
    sim2.events.append(collision(1, 0, loading=1.001 * e_f * m_r / share))  # ... and just above
    assert rock_state(sim2)[BREAKAGE_ENERGY] == pytest.approx(1.001 * e_f, rel=1e-12)


def test_a_rock_on_a_liner_as_stiff_takes_half_by_stiffness():
    sim, _ = one_rock_and_a_ball()  # rock and liner both at 1 GPa, Poisson 0.3
    m, e_f = float(sim.state.mass[0]), rock_state(sim)[FRACTURE_ENERGY]
    sim.events.append(collision(0, -1, loading=1.999 * e_f * m))
    assert rock_state(sim)[BREAKAGE_ENERGY] == 0.0
    sim.events.append(collision(0, -1, loading=2.001 * e_f * m))
    assert rock_state(sim)[BREAKAGE_ENERGY] > 0.0


def test_balls_and_walls_take_no_damage_and_collisions_of_gone_bodies_are_skipped():
    sim, bk = one_rock_and_a_ball()
    sim.events.append(collision(1, -1, loading=1e3))  # ball on the floor
    sim.events.append(collision(7, -1, loading=1e3))  # a body that is not there
    assert rock_state(sim)[DAMAGE] == 0.0
    assert bk.counts.sum() == 0
    assert np.isnan(sim.state.columns[FRACTURE_ENERGY][1]) or sim.state.columns["ore"][1] == 0
