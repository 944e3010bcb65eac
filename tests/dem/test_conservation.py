"""Energy and momentum: elastic drift, the event energy balance, momentum in a periodic box."""

import numpy as np
import pytest

from millsim.dem import Plane
from tests.dem.conftest import make_sim, steel

R = 0.005


def box_walls(sim, half=0.05, z_walls=True):
    for axis in range(3 if z_walls else 2):
        for sign in (1, -1):
            normal = np.zeros(3)
            normal[axis] = sign
            sim.add_wall(Plane(-half * normal, normal, "wall"))


def gas(n_side=5, spacing=0.016, speed=1.0, seed=3):
    g = (np.arange(n_side) - (n_side - 1) / 2) * spacing
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    rng = np.random.default_rng(seed)
    vel = rng.normal(0, speed, pos.shape)
    return pos, vel


def test_elastic_frictionless_box_drifts_less_than_0p1_percent_over_1000_collisions():
    mats = steel(e=1.0, mu=0.0, youngs=1e9)
    sim = make_sim(mats, "hertz", time_step_fraction=0.1)
    box_walls(sim)
    pos, vel = gas()
    sim.add_particles(pos, R, "steel", velocities=vel)
    e0 = sim.kinetic_energy()
    while len(sim.events) < 1000:
        sim.run(0.01)
    assert abs(sim.kinetic_energy() + sim.contact_work_in_progress() - e0) / e0 < 1e-3
    # and the elastic contacts dissipated next to nothing
    assert abs(sim.events.dissipated_energy) / e0 < 1e-3


@pytest.mark.parametrize("normal, rolling", [("hertz", "epsd2"), ("linear", "cdt"), ("hysteretic", "epsd")])
def test_event_dissipation_equals_loss_of_mechanical_energy(normal, rolling):
    # at the default time step: the contact works are the integrator's own discrete work (Hertz
    # closed to 1.2e-4 at 0.2 of the Rayleigh time; before the first and last steps of a contact
    # spanned their whole drift it closed to 1-3 % at 0.1)
    mats = steel(e=0.5, mu=0.4, mur=0.05, youngs=1e9, kn=2e5 if normal != "hertz" else 0.0)
    sim = make_sim(mats, normal, rolling=rolling, gravity=(0, 0, -9.81))
    box_walls(sim)
    pos, vel = gas(speed=0.8)
    sim.add_particles(pos, R, "steel", velocities=vel)
    e0 = sim.kinetic_energy() + sim.potential_energy()
    sim.run(0.4)
    loss = e0 - (sim.kinetic_energy() + sim.potential_energy())
    dissipated = sim.events.dissipated_energy + sim.contact_work_in_progress()
    assert len(sim.events) > 500
    assert loss > 0.5 * sim.kinetic_energy()  # a real test: most energy was lost
    assert dissipated == pytest.approx(loss, rel=0.001)


def test_momentum_conserved_to_round_off_in_a_periodic_box():
    mats = steel(e=0.5, mu=0.5, mur=0.1, youngs=1e9)
    sim = make_sim(mats, "hertz", rolling="epsd2", periodic_z=(-0.04, 0.04), time_step_fraction=0.1)
    pos, vel = gas(n_side=5, spacing=0.0105)
    sim.add_particles(pos, R, "steel", velocities=vel, angular_velocities=vel * 50)
    st = sim.state

    def momenta():
        p = (st.mass[:, None] * st.velocity).sum(0)
        lz = np.sum(st.mass * (st.position[:, 0] * st.velocity[:, 1] - st.position[:, 1] * st.velocity[:, 0])
                    + st.inertia * st.angular_velocity[:, 2])
        return p, lz

    p0, l0 = momenta()
    sim.run(0.05)
    p1, l1 = momenta()
    assert len(sim.events) > 50
    scale = np.sum(st.mass * np.linalg.norm(st.velocity, axis=1))
    np.testing.assert_allclose(p1, p0, rtol=0, atol=1e-12 * scale)
    assert l1 == pytest.approx(l0, abs=1e-12 * scale * 0.05)


def test_a_small_event_buffer_loses_no_event_and_no_energy():
    # the buffer fills every few steps: events are flushed, contacts still flagged are collected,
    # and neighbour rebuilds due in the same step are not skipped
    mats = steel(e=0.5, mu=0.4, mur=0.05, youngs=1e9)
    results = []
    for size in (100_000, 7):
        sim = make_sim(mats, "hertz", rolling="epsd2", gravity=(0, 0, -9.81), time_step_fraction=0.03,
                       event_buffer_size=size)
        box_walls(sim)
        pos, vel = gas(speed=0.8)
        sim.add_particles(pos, R, "steel", velocities=vel)
        e0 = sim.kinetic_energy() + sim.potential_energy()
        sim.run(0.1)
        loss = e0 - (sim.kinetic_energy() + sim.potential_energy())
        assert sim.events.dissipated_energy + sim.contact_work_in_progress() == pytest.approx(loss, rel=0.005)
        results.append(len(sim.events))
    assert results[0] > 100


@pytest.mark.parametrize("target", ["sphere", "plane"])
@pytest.mark.parametrize("mu", [0.0, 0.3])
def test_one_impact_at_the_default_time_step_dissipates_what_its_events_say(target, mu):
    # 0.2 of the Rayleigh time (about 15 steps per contact): the events' work is the integrator's
    # own, from the gap before the first touching step to the gap after the last one
    from millsim.dem import Plane

    sim = make_sim(steel(e=0.6, mu=mu, mur=0.02), "hertz", rolling="epsd2")
    n = 20
    x = np.arange(n) * 4 * R
    if target == "plane":
        sim.add_wall(Plane([0, 0, 0], [0, 0, 1], "wall"))
        pos = np.column_stack([x, np.zeros(n), np.full(n, 1.2 * R)])
        vel = np.tile([0.4 if mu else 0.0, 0, -0.5], (n, 1))
    else:
        pos = np.vstack([np.column_stack([x, np.zeros(n), np.zeros(n)]),
                         np.column_stack([x + 0.3 * R * (mu > 0), np.zeros(n), np.full(n, 2.2 * R)])])
        vel = np.vstack([np.tile([0, 0, 0.25], (n, 1)), np.tile([0, 0, -0.25], (n, 1))])
    sim.add_particles(pos, R, "steel", velocities=vel)
    e0 = sim.kinetic_energy()
    sim.run(2.4 * R / 0.5)
    assert len(sim.events) == n and sim.contact_work_in_progress() == 0.0
    loss = e0 - sim.kinetic_energy()
    # exact for head-on impacts; with friction the normal turns during the contact (2.5e-4 measured)
    assert sim.events.dissipated_energy == pytest.approx(loss, rel=1e-9 if mu == 0 else 1e-3)
