"""Sliding, rolling and rolling resistance on a plane; oblique impacts; a sphere carried up a drum."""

import math

import numpy as np
import pytest

from millsim.dem import Cylinder, Plane
from tests.dem.conftest import make_sim, steel

R = 0.005
G = 9.81


def sliding_sphere(mu=0.3, mur=0.0, rolling="none", v0=1.0, normal="hertz"):
    mats = steel(e=0.5, mu=mu, mur=mur, youngs=1e9)
    sim = make_sim(mats, normal, rolling=rolling, gravity=(0, 0, -G), time_step_fraction=0.1)
    sim.add_wall(Plane((0, 0, 0), (0, 0, 1), "wall"))
    # rest it at its static overlap first so that no impact disturbs the sliding phase
    sim.add_particles([[0, 0, R]], R, "steel")
    sim.run(0.02)
    sim.state.velocity[:] = 0.0
    sim.state.angular_velocity[:] = 0.0
    sim.state.velocity[0, 0] = v0
    return sim


def test_sliding_sphere_decelerates_at_mu_g_and_ends_rolling_at_5_7():
    mu, v0 = 0.3, 1.0
    sim = sliding_sphere(mu=mu, v0=v0)
    t_slide = 2 * v0 / (7 * mu * G)  # sliding ends when v = R omega
    t0 = sim.time
    samples = []
    sim.attach(lambda s: samples.append((s.time - t0, s.state.velocity[0, 0], s.state.angular_velocity[0, 1])),
               every=t_slide / 50)
    sim.run(1.5 * t_slide)
    t, v, w = map(np.array, zip(*samples))
    sliding = t < 0.8 * t_slide
    slope = np.polyfit(t[sliding], v[sliding], 1)[0]
    assert -slope == pytest.approx(mu * G, rel=0.01)
    rolling = t > 1.1 * t_slide
    assert v[rolling].mean() == pytest.approx(5 / 7 * v0, rel=0.01)
    assert (w[rolling] * R).mean() == pytest.approx(5 / 7 * v0, rel=0.01)


@pytest.mark.parametrize("rolling", ["cdt", "epsd2"])
def test_rolling_resistance_stops_sphere_at_analytic_distance(rolling):
    mu, mur, v0 = 0.3, 0.05, 0.5
    sim = sliding_sphere(mu=mu, mur=mur, rolling=rolling, v0=v0)
    x0 = sim.state.position[0, 0]
    # sliding phase: friction mu g decelerates, the rolling torque mu_r N R opposes the spin-up
    #   v' = -mu g;  I w' = mu m g R - mu_r m g R  ->  w' = 5 (mu - mu_r) g / (2 R)
    t_slide = v0 / (mu * G + 2.5 * (mu - mur) * G)
    v_roll = v0 - mu * G * t_slide
    s_slide = v0 * t_slide - 0.5 * mu * G * t_slide**2
    # rolling phase: a = -5/7 mu_r g
    s_roll = v_roll**2 / (2 * 5 / 7 * mur * G)
    stop = []

    def watch(s):
        if not stop and s.state.velocity[0, 0] <= 0.0:
            stop.append(s.state.position[0, 0] - x0)

    sim.attach(watch, every=1e-4)
    sim.run(1.3 * (t_slide + v_roll / (5 / 7 * mur * G)))
    assert stop, "the sphere never stopped"
    assert stop[0] == pytest.approx(s_slide + s_roll, rel=0.02)


@pytest.mark.parametrize("psi", [4.0, 6.0, 10.0])
def test_oblique_impact_in_gross_sliding_follows_the_analytic_rebound(psi):
    # Thornton et al. (2013) benchmark: normalised incidence psi = v_t / (mu (1 + e) v_n). Above
    # psi = 7/2 the sphere slides throughout: v_t' = v_t - mu (1 + e) v_n, R w' = 5/2 mu (1 + e) v_n.
    mu, e, vn = 0.3, 0.6, 1.0
    vt = psi * mu * (1 + e) * vn
    mats = steel(e=e, mu=mu, youngs=1e9)
    sim = make_sim(mats, "hertz", time_step_fraction=0.05)
    sim.add_wall(Plane((0, 0, 0), (0, 0, 1), "wall"))
    sim.add_particles([[0, 0, R + 1e-5]], R, "steel", velocities=[[vt, 0, -vn]])
    sim.run(0.005)
    assert len(sim.events) == 1
    v = sim.state.velocity[0]
    assert v[2] == pytest.approx(e * vn, rel=0.01)
    assert v[0] == pytest.approx(vt - mu * (1 + e) * vn, rel=0.05)
    assert sim.state.angular_velocity[0, 1] * R == pytest.approx(2.5 * mu * (1 + e) * vn, rel=0.05)
    # the rebound angle tan(theta') = v_t'/v_n'
    assert math.atan2(v[0], v[2]) == pytest.approx(math.atan2(vt - mu * (1 + e) * vn, e * vn), rel=0.05)


def test_liggghts_tangential_cap_slides_the_same_and_sticks_harder():
    # in gross sliding both caps hold |F_t| = mu F_n once the spring has reached the limit
    mu, e, vn = 0.3, 0.6, 1.0
    results = {}
    for cap in ("coulomb", "liggghts"):
        vt = 6.0 * mu * (1 + e) * vn
        sim = make_sim(steel(e=e, mu=mu, youngs=1e9), "hertz", time_step_fraction=0.05, tangential_cap=cap)
        sim.add_wall(Plane((0, 0, 0), (0, 0, 1), "wall"))
        sim.add_particles([[0, 0, R + 1e-5]], R, "steel", velocities=[[vt, 0, -vn]])
        sim.run(0.005)
        results[cap] = (sim.state.velocity[0, 0], sim.events["e_tangential"][0])
    assert results["liggghts"][0] == pytest.approx(vt - mu * (1 + e) * vn, rel=0.05)
    # LIGGGHTS adds the dashpot below the spring's limit, so it can only take more tangential energy
    assert results["liggghts"][1] >= results["coulomb"][1] * (1 - 1e-9)


def test_locked_sphere_is_carried_up_a_drum_to_the_friction_angle():
    mu = 0.4
    mats = steel(e=0.3, mu=mu, youngs=1e9)
    sim = make_sim(mats, "hertz", gravity=(0, -G, 0), time_step_fraction=0.2)
    drum = 0.1
    # slowly: at rim speed v the sphere overshoots the slip angle by about v sqrt(cos(theta)/(g R))
    sim.add_wall(Cylinder(drum, "wall", angular_speed=0.05))
    sim.add_particles([[0, -drum + R, 0]], R, "steel")
    sim.state.inertia[:] = np.inf  # rotation locked: the sphere can only slide
    angles = []
    sim.attach(lambda s: angles.append(math.degrees(math.atan2(s.state.position[0, 0], -s.state.position[0, 1]))),
               every=0.01)
    sim.run(9.0)
    assert max(angles) == pytest.approx(math.degrees(math.atan(mu)), abs=2.0)
