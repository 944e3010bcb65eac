"""Collision events carry the contact point at separation (for mill zones and capture checks)."""

import pytest

from millsim.dem import Plane
from tests.dem.conftest import make_sim, steel
from tests.dem.test_restitution import run_until_separated

R = 0.005


def test_head_on_pair_meets_halfway():
    sim = make_sim(steel(e=0.6, mu=0.0), "hertz", time_step=2e-6)
    sim.add_particles([[0.1, 0.2, 0.3], [0.1 + 2 * R + 1e-4, 0.2, 0.3]], R, "steel",
                      velocities=[[1, 0, 0], [-1, 0, 0]])
    run_until_separated(sim)
    # symmetric impact: the bodies touch where they started to, halfway between the centres
    assert sim.events["x"][0] == pytest.approx(0.1 + R + 5e-5, abs=1e-6)
    assert sim.events["y"][0] == pytest.approx(0.2, abs=1e-12)
    assert sim.events["z"][0] == pytest.approx(0.3, abs=1e-12)


def test_wall_contact_point_lies_on_the_wall():
    sim = make_sim(steel(e=0.6, mu=0.0), "hertz", time_step=2e-6)
    sim.add_wall(Plane((0, 0, 0.05), (0, 0, 1), "wall"))
    sim.add_particles([[0.01, -0.02, 0.05 + R + 1e-4]], R, "steel", velocities=[[0, 0, -1.0]])
    run_until_separated(sim)
    # taken in the step of separation: off the wall by at most one step's motion (0.6 m/s x 2 us)
    assert sim.events["z"][0] == pytest.approx(0.05, abs=1.2e-6)
    assert sim.events["x"][0] == pytest.approx(0.01, abs=1e-12)


def test_contact_point_across_the_periodic_boundary_is_inside_the_box():
    sim = make_sim(steel(e=0.6, mu=0.0), "hertz", time_step=2e-6, periodic_z=(0.0, 0.1))
    # i near z = 0.1 moves up, j near z = 0 (its image just above 0.1) moves down: they meet across z = 0.1
    sim.add_particles([[0, 0, 0.1 - R - 1e-4], [0, 0, 1e-4 + R]], R, "steel", velocities=[[0, 0, 1], [0, 0, -1]])
    run_until_separated(sim)
    z = sim.events["z"][0]
    assert 0.0 <= z < 0.1
    assert min(z, 0.1 - z) == pytest.approx(0.0, abs=2e-4)
