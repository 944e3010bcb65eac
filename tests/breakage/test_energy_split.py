import numpy as np
import pytest

from millsim._validation import InputError
from millsim.breakage import energy_split_mass, energy_split_stiffness


def test_ore_takes_most_of_the_energy_against_a_steel_ball():
    # steel Y = 200 GPa, nu = 0.3 against ore Y = 70 GPa, nu = 0.25: k = Y/(1 - nu^2)
    k_steel, k_ore = 200e9 / (1 - 0.09), 70e9 / (1 - 0.0625)
    e_ore, e_steel = energy_split_stiffness(1.0, 70e9, 0.25, 200e9, 0.3)
    assert e_ore == pytest.approx(k_steel / (k_steel + k_ore), rel=1e-14)
    assert 0.70 < e_ore < 0.80
    assert e_ore + e_steel == pytest.approx(1.0, rel=1e-15)


def test_identical_bodies_share_equally_and_a_rigid_wall_gives_all_to_the_particle():
    assert energy_split_stiffness(2.0, 50e9, 0.3, 50e9, 0.3) == pytest.approx((1.0, 1.0))
    assert energy_split_stiffness(2.0, 50e9, 0.3, np.inf, 0.3) == pytest.approx((2.0, 0.0))


def test_mass_split_gives_equal_specific_energy():
    e1, e2 = energy_split_mass(3.0, 1.0, 2.0)
    assert e1 / 1.0 == pytest.approx(e2 / 2.0)
    assert e1 + e2 == pytest.approx(3.0)


def test_bad_moduli_rejected():
    with pytest.raises(InputError, match="youngs_modulus"):
        energy_split_stiffness(1.0, -5.0, 0.3, 1e9, 0.3)
    with pytest.raises(InputError, match="poisson_ratio"):
        energy_split_stiffness(1.0, 1e9, 0.6, 1e9, 0.3)
