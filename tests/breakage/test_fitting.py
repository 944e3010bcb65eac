import numpy as np
import pytest

from millsim._validation import InputError
from millsim.breakage import (
    FractureEnergyDistribution,
    fit_fracture_energy,
    fit_t10_jk,
    fit_t10_tavares,
    t10_jk,
    t10_tavares,
)

TRUE = FractureEnergyDistribution(44.9, 4.3, 1.28, 0.46)
SIZES = np.array([1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0])


def synthetic_fracture_energies(n_per_size=400, seed=5):
    rng = np.random.default_rng(seed)
    sizes = np.repeat(SIZES, n_per_size)
    return sizes, TRUE.sample(sizes, rng=rng)


def test_recovers_seed002_parameters_from_individual_fracture_energies():
    sizes, energies = synthetic_fracture_energies()
    fit = fit_fracture_energy(sizes, energies)
    for key, true in dict(e_inf=44.9, d0_mm=4.3, phi=1.28, sigma=0.46).items():
        assert np.isfinite(fit.stderr[key]) and fit.stderr[key] > 0
        assert abs(fit[key] - true) < 3.5 * fit.stderr[key], key
    assert fit["sigma"] == pytest.approx(0.46, rel=0.05)
    assert fit.distribution.median(5.0) == pytest.approx(81.9, rel=0.05)


def test_recovers_parameters_from_broken_or_not_drop_weight_outcomes():
    rng = np.random.default_rng(9)
    sizes = np.repeat(SIZES, 300)
    trial_energy = TRUE.median(sizes) * np.exp(rng.normal(0, 0.6, sizes.size))
    broke = TRUE.sample(sizes, rng=rng) <= trial_energy
    fit = fit_fracture_energy(sizes, trial_energy, broken=broke)
    assert fit["sigma"] == pytest.approx(0.46, rel=0.15)
    assert fit.distribution.median(2.0) == pytest.approx(TRUE.median(2.0), rel=0.06)
    assert fit.distribution.median(64.0) == pytest.approx(TRUE.median(64.0), rel=0.06)


def test_fit_t10_tavares_recovers_a_and_b_prime():
    x = np.geomspace(0.5, 50, 12)
    rng = np.random.default_rng(2)
    y = t10_tavares(x, 1.0, 60.4, 0.051) + rng.normal(0, 0.3, x.size)
    fit = fit_t10_tavares(x, y)
    assert abs(fit["A"] - 60.4) < 3 * fit.stderr["A"]
    assert abs(fit["b_prime"] - 0.051) < 3 * fit.stderr["b_prime"]


def test_fit_jk_recovers_m1_axb():
    ecs = np.array([0.1, 0.25, 0.4, 1.0, 2.5])
    y = t10_jk(ecs, 76.0, 2.81)
    fit = fit_t10_jk(ecs, y)
    assert fit["Axb"] == pytest.approx(213.6, rel=1e-3)


def test_fitting_needs_two_sizes_and_some_broken_particles():
    with pytest.raises(InputError, match="two sizes"):
        fit_fracture_energy(np.full(10, 5.0), np.full(10, 80.0))
    sizes = np.repeat([5.0, 10.0], 5)
    with pytest.raises(InputError, match="no particle broke"):
        fit_fracture_energy(sizes, np.full(10, 10.0), broken=np.zeros(10, bool))
