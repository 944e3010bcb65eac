import numpy as np
import pytest

from millsim._validation import InputError
from millsim.breakage import damage, weakened_fracture_energy


@pytest.mark.parametrize("gamma", [1.0, 3.0, 8.0])
def test_damage_is_one_at_the_fracture_energy(gamma):
    assert damage(5.0, 5.0, gamma) == 1.0
    assert damage(5.0 * (1 - 1e-9), 5.0, gamma) == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize("gamma", [1.0, 3.0, 8.0])
def test_damage_solves_tavares_king_implicit_equation(gamma):
    r = np.linspace(1e-4, 0.999, 500)
    d = damage(r, 1.0, gamma)
    rhs = (2 * gamma / (2 * gamma - 5 * d + 5) * r) ** (2 * gamma / 5)
    np.testing.assert_allclose(d, rhs, rtol=1e-10, atol=1e-14)
    assert np.all(np.diff(d) > 0)  # monotone in E_k
    assert np.all((d > 0) & (d < 1))


def test_small_impacts_follow_the_asymptote():
    gamma = 3.0
    r = 1e-3
    assert damage(r, 1.0, gamma) == pytest.approx((2 * gamma * r / (2 * gamma + 5)) ** (2 * gamma / 5), rel=1e-3)


def test_larger_gamma_means_less_damage():
    assert damage(0.5, 1.0, 8.0) < damage(0.5, 1.0, 3.0) < damage(0.5, 1.0, 1.0)


def test_weakened_energy_never_negative_and_zero_at_breakage():
    e_k = np.linspace(0.0, 2.0, 201)
    weakened = weakened_fracture_energy(e_k, 1.0, 3.0)
    assert np.all(weakened >= 0)
    assert np.all(weakened[e_k >= 1.0] == 0.0)
    assert weakened[0] == 1.0


@pytest.mark.parametrize("args, field", [((1.0, 1.0, 0.0), "gamma"), ((1.0, 0.0, 3.0), "fracture_energy"),
                                         ((-1.0, 1.0, 3.0), "impact_energy")])
def test_bad_damage_input(args, field):
    with pytest.raises(InputError, match=field):
        damage(*args)
