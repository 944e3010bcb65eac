import math

import numpy as np
import pytest

from millsim.dem import ContactModel, Materials, Simulation


def steel(e=0.6, mu=0.35, mur=0.0, youngs=1e8, wall_e=None, wall_mu=None, wall_mur=None, kn=0.0):
    mats = Materials().add("steel", 7800.0, youngs, 0.3).add("wall", 7800.0, youngs, 0.3)
    mats.set_pair("steel", "steel", e, mu, mur, normal_stiffness=kn)
    mats.set_pair("steel", "wall", wall_e if wall_e is not None else e, wall_mu if wall_mu is not None else mu,
                  wall_mur if wall_mur is not None else mur, normal_stiffness=kn)
    return mats


@pytest.fixture
def steel_materials():
    return steel


def make_sim(mats, normal="hertz", rolling="none", gravity=(0, 0, 0), **kw):
    contact_kw = {k: kw.pop(k) for k in list(kw) if k in ("limit_force", "damping", "characteristic_velocity",
                                                             "tangential_cap", "wall_rolling",
                                                             "tangential_stiffness_ratio")}
    return Simulation(mats, ContactModel(normal, rolling=rolling, **contact_kw), gravity=gravity, **kw)


def tumbling_lifter_drum(angular_speed, speed_spread, **sim_kw):
    """123 spheres of 5 to 9.5 mm thrown about a 0.3 m lifter drum 0.06 m long and periodic along its axis, with
    gravity along the axis too, so that the charge slides through the periodic ends against the liner; not run."""
    from millsim.geometry import lifter_liner_mesh

    sim = make_sim(steel(e=0.5, mu=0.5, mur=0.05, youngs=1e7), "hertz", rolling="epsd2", periodic_z=(0.0, 0.06),
                   gravity=(0.0, -9.81, 3.0), **sim_kw)
    sim.add_wall(lifter_liner_mesh(0.3, 0.06, 8, 0.02, 0.02, "wall", angular_speed=angular_speed, n_z=3))
    rng = np.random.default_rng(5)
    pos, rad = [], []
    for x in np.arange(-0.1, 0.1, 0.021):
        for y in np.arange(-0.12, 0.0, 0.021):
            for z in (0.005, 0.025, 0.045):
                if math.hypot(x, y) < 0.11:
                    pos.append((x, y, z))
                    rad.append(rng.uniform(0.005, 0.0095))
    sim.add_particles(pos, rad, "steel", velocities=rng.normal(0.0, speed_spread, (len(pos), 3)))
    return sim
