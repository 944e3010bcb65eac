import numpy as np
import pytest

from millsim.breakage import FractureEnergyDistribution
from millsim.breakage.in_dem import BreakageSettings, DemBreakage, MaterialBreakage
from millsim.dem import ContactModel, Materials, Plane, Simulation
from millsim.dem.layout import EV_E_LOADING, EV_E_NORMAL, EV_E_TANGENTIAL, EV_I, EV_J, N_EV

ROCK, BALL = 1, 0
WEAK_ORE = FractureEnergyDistribution(e_inf=5.0, d0_mm=4.3, phi=1.28, sigma=0.46)


def materials(rock_youngs=1e9, steel_youngs=1e9):
    mats = Materials().add("steel", 7800.0, steel_youngs, 0.3).add("ore", 2600.0, rock_youngs, 0.3)
    mats.add("liner", 7800.0, steel_youngs, 0.3)
    for a, b, e in (("steel", "steel", 0.6), ("steel", "ore", 0.5), ("ore", "ore", 0.3), ("steel", "liner", 0.6),
                    ("ore", "liner", 0.5)):
        mats.set_pair(a, b, e, 0.5, 0.05)
    return mats


def one_rock_and_a_ball(damage_model="tavares", split="stiffness", rock_youngs=1e9, steel_youngs=1e9, **settings):
    """A 40 mm rock (id 0) and a 40 mm ball (id 1) apart above a floor (wall 0), with breakage attached."""
    sim = Simulation(materials(rock_youngs, steel_youngs), ContactModel("hertz"), gravity=(0, 0, 0))
    sim.add_particles([[0.0, 0.1, 0.0]], 0.02, "ore", particle_type=ROCK)
    sim.add_particles([[0.2, 0.1, 0.0]], 0.02, "steel", particle_type=BALL)
    sim.add_wall(Plane((0, 0, 0), (0, 1, 0), "liner"))
    ore = MaterialBreakage("ore", WEAK_ORE, gamma=3.0, a_max=60.4, b_prime=0.051,
                      elastic_threshold=settings.pop("elastic_threshold", 0.0),
                      abrasion_rate=settings.pop("abrasion_rate", 0.0))
    s = BreakageSettings({"ore": ore}, min_fragment_size_m=settings.pop("min_fragment_size_m", 0.01),
                         damage_model=damage_model, split=split, **settings)
    return sim, DemBreakage(sim, s, rock_type=ROCK, ball_type=BALL)


def collision(i, j, loading=0.0, normal=0.0, tangential=0.0):
    """One event row: particle ids i, j (j = -1 - wall for a wall) and energies (J)."""
    row = np.zeros((1, N_EV))
    row[0, EV_I], row[0, EV_J] = i, j
    row[0, EV_E_LOADING], row[0, EV_E_NORMAL], row[0, EV_E_TANGENTIAL] = loading, normal, tangential
    return row


@pytest.fixture
def rock_and_ball():
    return one_rock_and_a_ball


def small_drum_with_breakage(e_inf=2.0, abrasion_rate=1e-4, damage_model="tavares", seed=3, breakage=True,
                             min_fragment_size_m=0.01):
    """A 0.5 m drum, a 0.1 m periodic slice: 60 balls of 30 mm and 150 rocks of 20-40 mm of a weak ore, settled
    for 0.3 s and then turning at 75 % of critical. ``min_fragment_size_m`` None: the smallest rock's size."""
    import math

    from millsim.dem import Cylinder
    from millsim.mill.charge import place_randomly

    sim = Simulation(materials(), ContactModel("hertz", rolling="epsd2"), gravity=(0, -9.81, 0), periodic_z=(0, 0.1))
    radius = 0.25
    rng = np.random.default_rng(1)
    d_ball, d_rock = np.full(60, 0.03), rng.uniform(0.02, 0.04, 150)
    pos = place_randomly(np.concatenate([d_ball, d_rock]), radius, 0.1, rng, periodic=True)
    sim.add_particles(pos[:60], d_ball / 2, "steel", particle_type=BALL)
    sim.add_particles(pos[60:], d_rock / 2, "ore", particle_type=ROCK)
    wall = sim.add_wall(Cylinder(radius, "liner"))
    bk = None
    if breakage:
        ore = MaterialBreakage("ore", FractureEnergyDistribution(e_inf, 4.3, 1.28, 0.46), 3.0, 60.4, 0.051,
                          abrasion_rate=abrasion_rate, elastic_threshold=0.5 if damage_model == "incremental" else 0)
        s = BreakageSettings({"ore": ore}, min_fragment_size_m=min_fragment_size_m or float(d_rock.min()),
                             damage_model=damage_model,
                             seed=seed)
        bk = DemBreakage(sim, s, rock_type=ROCK, ball_type=BALL,
                         clearance=lambda p, r: np.hypot(p[:, 0], p[:, 1]) + r - radius)
    sim.run(0.3)
    sim.set_wall_angular_speed(wall, 0.75 * math.sqrt(9.81 / radius))
    return sim, bk
