"""Head-on impacts: restitution in = restitution out for every normal law; Hertz contact duration."""

import math

import numpy as np
import pytest

from millsim.dem import Plane
from millsim.dem.contact_laws import hertz_contact_duration, linear_contact_duration
from tests.dem.conftest import make_sim, steel

R = 0.005
LAWS = ["linear", "hertz", "hysteretic"]


def run_until_separated(sim, max_chunks=200):
    # a hysteretic contact at low e separates slowly after its force has vanished
    for _ in range(max_chunks):
        sim.run(steps=2000)
        if len(sim.events):
            return


def _dt(normal, e, mats):
    # resolve each contact finely so that the test measures the law, not the integrator: the
    # damping force jumps at first touch, so the error falls only as 1/steps (0.1-hertz: -2.3 % at
    # 100 steps per contact, -0.6 % at 400)
    m = 7800 * 4 / 3 * math.pi * R**3
    if normal == "hertz":
        y_eff = 1e8 / (2 * (1 - 0.09))
        return hertz_contact_duration(m / 2, R / 2, y_eff, 2.0) / 400
    return linear_contact_duration(2e5, m / 2, e) / 1000


@pytest.mark.parametrize("normal", LAWS)
@pytest.mark.parametrize("e", [0.1, 0.3, 0.5, 0.7, 0.9])
def test_sphere_sphere_restitution_in_equals_out(normal, e):
    mats = steel(e=e, mu=0.0, kn=2e5 if normal != "hertz" else 0.0)
    sim = make_sim(mats, normal, time_step=_dt(normal, e, mats))
    sim.add_particles([[0, 0, 0], [2 * R + 1e-4, 0, 0]], R, "steel", velocities=[[1, 0, 0], [-1, 0, 0]])
    run_until_separated(sim)
    assert len(sim.events) == 1
    v_rel = sim.state.velocity[1, 0] - sim.state.velocity[0, 0]
    assert v_rel / 2.0 == pytest.approx(e, rel=0.01)
    # the event saw the approach speed
    assert sim.events["v_impact"][0] == pytest.approx(2.0, rel=1e-3)


@pytest.mark.parametrize("normal", LAWS)
@pytest.mark.parametrize("e", [0.2, 0.6, 0.9])
def test_sphere_wall_restitution_in_equals_out(normal, e):
    mats = steel(e=e, mu=0.0, kn=2e5 if normal != "hertz" else 0.0)
    sim = make_sim(mats, normal, time_step=_dt(normal, e, mats) / 2)
    sim.add_wall(Plane((0, 0, 0), (0, 0, 1), "wall"))
    sim.add_particles([[0, 0, R + 1e-4]], R, "steel", velocities=[[0, 0, -1.5]])
    run_until_separated(sim)
    assert len(sim.events) == 1 and sim.events["j"][0] == -1.0
    assert sim.state.velocity[0, 2] / 1.5 == pytest.approx(e, rel=0.01)


def test_liggghts_damping_option_reproduces_its_known_offset():
    # EDEM/LIGGGHTS closed-form beta at e = 0.6 with clipped attraction rebounds at 0.632 (continuous time)
    mats = steel(e=0.6, mu=0.0)
    sim = make_sim(mats, "hertz", damping="liggghts", time_step=_dt("hertz", 0.6, mats))
    sim.add_particles([[0, 0, 0], [2 * R + 1e-4, 0, 0]], R, "steel", velocities=[[1, 0, 0], [-1, 0, 0]])
    sim.run(steps=2000)
    e_out = (sim.state.velocity[1, 0] - sim.state.velocity[0, 0]) / 2.0
    assert e_out == pytest.approx(0.632, abs=0.004)


@pytest.mark.parametrize("speed", [0.5, 2.0, 5.0])
def test_hertz_contact_duration_matches_analytic(speed):
    mats = steel(e=1.0, mu=0.0)
    m = 7800 * 4 / 3 * math.pi * R**3
    y_eff = 1e8 / (2 * (1 - 0.09))
    t_c = hertz_contact_duration(m / 2, R / 2, y_eff, speed)
    sim = make_sim(mats, "hertz", time_step=t_c / 200)
    sim.add_particles([[0, 0, 0], [2 * R + 1e-5, 0, 0]], R, "steel",
                      velocities=[[speed / 2, 0, 0], [-speed / 2, 0, 0]])
    sim.run(steps=1000)
    duration = sim.events["t_end"][0] - sim.events["t_start"][0]
    assert duration == pytest.approx(t_c, rel=0.02)
    assert (sim.state.velocity[1, 0] - sim.state.velocity[0, 0]) == pytest.approx(speed, rel=1e-4)


def test_linear_contact_duration_matches_analytic():
    mats = steel(e=0.5, mu=0.0, kn=5e3)
    m = 7800 * 4 / 3 * math.pi * R**3
    t_c = linear_contact_duration(5e3, m / 2, 0.5)
    sim = make_sim(mats, "linear", limit_force=False, time_step=t_c / 200)
    sim.add_particles([[0, 0, 0], [2 * R + 1e-5, 0, 0]], R, "steel", velocities=[[0.5, 0, 0], [-0.5, 0, 0]])
    sim.run(steps=1000)
    assert sim.events["t_end"][0] - sim.events["t_start"][0] == pytest.approx(t_c, rel=0.02)
