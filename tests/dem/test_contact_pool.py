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
    # exactly the particles that were within r + skin of the shell are listed
    assert near == np.count_nonzero(0.1 - rho < R + sim.skin + 1e-12) and near < 0.6 * n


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
