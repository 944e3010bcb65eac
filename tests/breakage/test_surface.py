import numpy as np
import pytest

from millsim._validation import InputError
from millsim.breakage import (
    abrasion_appearance,
    abrasion_mass_loss,
    abrasion_shrinkage_rate,
    superficial_abrasion_rate,
    ta_from_tumbling_t10,
)


def test_abrasion_loss_is_proportional_to_shear_energy_and_capped():
    assert abrasion_mass_loss(10.0, 1e-6) == pytest.approx(1e-5)
    assert abrasion_mass_loss(1e9, 1e-6, particle_mass_kg=0.5) == 0.5


def test_jk_ta_is_a_tenth_of_tumbling_t10():
    assert ta_from_tumbling_t10(12.3) == pytest.approx(1.23)


def test_abraded_material_reports_below_a_tenth_of_the_parent():
    edges = 100.0 * 2.0 ** (-np.arange(21) / 2)
    frac = abrasion_appearance(edges, 0)
    parent = np.sqrt(edges[0] * edges[1])
    assert frac.sum() == pytest.approx(1.0, abs=1e-14)
    coarse = edges[1:] >= parent / 10 * (1 + 1e-12)  # classes whose lower edge is above d/10
    assert frac[coarse].sum() == 0.0


def test_a_worn_rock_leaves_a_sqrt2_class_at_the_wear_rate_over_1_04():
    """3 ln(sqrt 2) = 1.0397 of ln m per sqrt(2) class: the parents cross its lower edge at a / 1.0397."""
    assert abrasion_shrinkage_rate(1e-3, 64.0, 64.0 / np.sqrt(2)) == pytest.approx(1e-3 / 1.0397208, rel=1e-7)
    assert abrasion_shrinkage_rate(1e-3, 64.0, 32.0) == pytest.approx(1e-3 / (3 * np.log(2.0)), rel=1e-14)


def test_a_superficial_breakage_rate_of_8_per_kwh_per_m2_wears_a_126_mm_rock_at_15_w_per_kg():
    """Yahyaei et al. (2015): a 126 mm rock (m / A = rho d / 6 = 56.7 kg/m2) taking 15 W/kg gets 15 * 56.7 = 850.5
    W/m2 of its surface, 0.8505 kWh/m2 an hour; at R = 8 per kWh/m2 it would lose 6.804 times its mass an hour
    at that rate: 1.89e-3 1/s."""
    a = superficial_abrasion_rate(8.0, 15.0, 0.126, 2700.0)
    assert a == pytest.approx(8.0 * 15.0 * 2700.0 * 0.126 / 6 / 3.6e6, rel=1e-14)
    assert a == pytest.approx(1.89e-3, rel=1e-12)
    assert superficial_abrasion_rate(8.0, 15.0, 0.252, 2700.0) == pytest.approx(2 * a, rel=1e-14)


def test_bad_abrasion_input():
    with pytest.raises(InputError, match="shear_energy_j"):
        abrasion_mass_loss(-1.0, 1e-6)
    with pytest.raises(InputError, match="parent_class"):
        abrasion_appearance([10.0, 5.0, 1.0], 5)
    with pytest.raises(InputError, match="need 0 < lower < upper"):
        abrasion_shrinkage_rate(1e-3, 10.0, 20.0)
