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
