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


def _dop853_rebound(gamma_d, hertz, limit_force):
    """The dimensionless reference contact integrated independently (scipy DOP853, rtol 1e-11)."""
    from scipy.integrate import solve_ivp

    def force(d, v):
        d = max(d, 0.0)
        if hertz:
            return 4 / 3 * d**1.5 + 2 * math.sqrt(5 / 6) * gamma_d * math.sqrt(2) * d**0.25 * v
        return d + 2 * gamma_d * v

    def separated(t, y):
        return y[0]

    def attractive(t, y):
        return force(y[0], y[1]) if t > 1e-9 else 1.0

    for ev in (separated, attractive):
        ev.terminal, ev.direction = True, -1
    sol = solve_ivp(lambda t, y: [y[1], -force(y[0], y[1])], (0, 60), [0.0, 1.0], method="DOP853", rtol=1e-11,
                    atol=1e-13, events=[separated, attractive] if limit_force else [separated], max_step=0.01)
    return -next(ev[0][1] for ev in sol.y_events if len(ev))


@pytest.mark.parametrize("normal, limit_force", [("hertz", True), ("hertz", False), ("linear", True)])
@pytest.mark.parametrize("gamma_d", [0.02, 0.2, 0.6, 1.5])
def test_the_damping_calibration_integrates_the_contact_to_5e_7(normal, limit_force, gamma_d):
    from millsim.dem.contact_laws import achieved_restitution

    if normal == "hertz" and not limit_force and gamma_d > 1.0:
        pytest.skip("an unclipped Hertz contact this damped ends only after its force has turned attractive")
    ref = _dop853_rebound(gamma_d, normal == "hertz", limit_force)
    assert achieved_restitution(gamma_d, normal, limit_force) == pytest.approx(ref, abs=5e-7)


@pytest.mark.parametrize("e", [0.1, 0.35, 0.6, 0.95])
def test_the_damping_ratio_found_for_a_restitution_gives_it_back(e):
    """Linear, unclipped: the closed form gamma_d = -ln e / sqrt(pi^2 + ln^2 e); the others: the root found
    gives e again (to 1e-9), and e falls as gamma_d rises."""
    from millsim.dem.contact_laws import achieved_restitution, damping_ratio_for_restitution

    closed = -math.log(e) / math.sqrt(math.pi**2 + math.log(e) ** 2)
    assert damping_ratio_for_restitution(e, "linear", False) == pytest.approx(closed, rel=1e-12)
    assert achieved_restitution(closed, "linear", False) == pytest.approx(e, abs=2e-7)
    for normal, limit in (("hertz", True), ("hertz", False), ("linear", True)):
        g = damping_ratio_for_restitution(e, normal, limit)
        assert achieved_restitution(g, normal, limit) == pytest.approx(e, abs=1e-9)
        assert achieved_restitution(1.1 * g, normal, limit) < e


# At the production time step (0.2 of the Rayleigh time for Hertz, 1/20 of the contact for the linear
# laws: 10-25 steps per contact) the rebound falls short of e by a share that grows as the damping does,
# about 0.04-0.05 (1/e - 1) at worst: the damping force rises within the first step, and where in that step the
# contact starts decides how much of it the integrator sees (e = 0.1: 30 %, e = 0.3: 8 %, e = 0.6: 2.5 %).
# The hysteretic law has no dashpot, and its stiffer unloading gives it a finer step: within 0.5 %.
PRODUCTION_BOUND = {"hertz": lambda e: 0.04 * (1 / e - 1) + 0.004,
                    "linear": lambda e: 0.05 * (1 / e - 1) + 0.003,
                    "hysteretic": lambda e: 0.005}


@pytest.mark.parametrize("normal", LAWS)
@pytest.mark.parametrize("e", [0.1, 0.3, 0.6, 0.9])
def test_restitution_at_the_production_time_step_within_its_stated_bound(normal, e):
    """Nine head-on pairs at 0.5, 2 and 5 m/s, each meeting at another point of a time step."""
    mats = steel(e=e, mu=0.0, kn=2e5 if normal != "hertz" else 0.0)
    sim = make_sim(mats, normal)  # the default time step
    speeds = np.repeat([0.5, 2.0, 5.0], 3)
    gaps = 1e-4 * (1 + np.tile([0.0, 0.13, 0.29], 3))
    for k, (v, gap) in enumerate(zip(speeds, gaps)):
        y = 0.05 * k  # pairs far apart: they never meet each other
        sim.add_particles([[0, y, 0], [2 * R + gap, y, 0]], R, "steel", velocities=[[v / 2, 0, 0], [-v / 2, 0, 0]])
    run_until_separated(sim)
    sim.run(steps=4000)
    assert len(sim.events) == 9
    v = sim.state.velocity[np.argsort(sim.state.particle_id), 0].reshape(9, 2)
    e_out = (v[:, 1] - v[:, 0]) / speeds
    assert np.max(np.abs(e_out / e - 1)) <= PRODUCTION_BOUND[normal](e)


@pytest.mark.parametrize("speed", [0.5, 2.0, 5.0])
def test_hertz_contact_duration_at_the_production_time_step_within_one_step(speed):
    """At 0.2 of the Rayleigh time (10-16 steps per contact here) the contact lasts the analytic time to within
    one step (a contact's start and end fall on step boundaries)."""
    mats = steel(e=1.0, mu=0.0)
    m = 7800 * 4 / 3 * math.pi * R**3
    t_c = hertz_contact_duration(m / 2, R / 2, 1e8 / (2 * (1 - 0.09)), speed)
    sim = make_sim(mats, "hertz")
    sim.add_particles([[0, 0, 0], [2 * R + 1e-4, 0, 0]], R, "steel",
                      velocities=[[speed / 2, 0, 0], [-speed / 2, 0, 0]])
    run_until_separated(sim)
    assert len(sim.events) == 1 and t_c / sim.time_step < 20
    assert abs(sim.events["t_end"][0] - sim.events["t_start"][0] - t_c) <= sim.time_step
