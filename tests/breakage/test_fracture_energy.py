import math

import numpy as np
import pytest
from scipy import stats

from millsim._validation import InputError
from millsim.breakage import (
    FractureEnergyDistribution,
    breakage_probability,
    fracture_energy_classes,
    fracture_energy_median,
    fracture_energy_quantile,
    median_broken_fracture_energy,
    sample_fracture_energy,
)

SEED002 = dict(e_inf=44.9, d0_mm=4.3, phi=1.28)


@pytest.mark.parametrize("size, expected", [(50.0, 46.8), (5.0, 81.9), (1.0, 335.0)])
def test_e50_of_seed002_set_at_50_5_1_mm(size, expected):
    # the notes' worked values, to their three significant figures
    assert fracture_energy_median(size, **SEED002) == pytest.approx(expected, abs=0.05 if size > 1 else 0.5)


def test_e50_tends_to_e_inf_for_large_particles():
    assert fracture_energy_median(1e6, **SEED002) == pytest.approx(44.9, rel=1e-6)


@pytest.mark.parametrize("e_max", [math.inf, 300.0])
def test_probability_monotone_zero_at_zero_one_at_emax(e_max):
    e = np.linspace(0.0, 299.0, 2000)
    p = breakage_probability(e, 80.0, 0.46, e_max)
    assert p[0] == 0.0
    assert np.all(np.diff(p) >= 0)
    assert breakage_probability(80.0, 80.0, 0.46, e_max) == pytest.approx(0.5, abs=1e-14)
    if math.isfinite(e_max):
        assert breakage_probability(e_max, 80.0, 0.46, e_max) == 1.0
        assert breakage_probability(e_max * (1 - 1e-9), 80.0, 0.46, e_max) > 0.999999


def test_probability_is_lognormal_cdf_without_truncation():
    e = np.geomspace(1.0, 1e3, 50)
    expected = stats.lognorm(s=0.46, scale=80.0).cdf(e)
    np.testing.assert_allclose(breakage_probability(e, 80.0, 0.46), expected, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("e_max", [math.inf, 250.0])
def test_quantile_inverts_probability(e_max):
    p = np.linspace(0.01, 0.99, 99)
    e = fracture_energy_quantile(p, 80.0, 0.46, e_max)
    np.testing.assert_allclose(breakage_probability(e, 80.0, 0.46, e_max), p, rtol=1e-10)


@pytest.mark.parametrize("e_max", [math.inf, 250.0])
def test_sampling_reproduces_distribution_ks_at_1_percent(e_max):
    sample = sample_fracture_energy(5000, 80.0, 0.46, e_max, rng=20261213)
    result = stats.kstest(sample, lambda x: breakage_probability(x, 80.0, 0.46, e_max))
    assert result.pvalue > 0.01
    assert np.all(sample < e_max)


def test_sampler_detects_a_wrong_distribution():
    # the KS check above can fail: a sample with another median is rejected
    sample = sample_fracture_energy(5000, 88.0, 0.46, rng=1)
    assert stats.kstest(sample, lambda x: breakage_probability(x, 80.0, 0.46)).pvalue < 0.01


def test_e50b_is_seed002_eq6_without_truncation():
    from scipy.special import erfinv

    e50, sigma = 46.8, 0.46
    for energy in (5.0, 46.8, 200.0):
        p = breakage_probability(energy, e50, sigma)
        eq6 = e50 * math.exp(math.sqrt(2) * sigma * erfinv(p - 1.0))
        assert median_broken_fracture_energy(energy, e50, sigma) == pytest.approx(eq6, rel=1e-12)


def test_e50b_halves_the_broken_fraction_with_truncation():
    e50b = median_broken_fracture_energy(120.0, 80.0, 0.46, 250.0)
    assert breakage_probability(e50b, 80.0, 0.46, 250.0) == pytest.approx(
        0.5 * breakage_probability(120.0, 80.0, 0.46, 250.0), rel=1e-10)
    assert e50b < 120.0


def test_energy_classes_have_equal_weight_and_bracket_their_representatives():
    edges, rep, frac = fracture_energy_classes(80.0, 0.46, 400.0, n_classes=10)
    assert frac.sum() == pytest.approx(1.0, abs=1e-15)
    assert edges[0] == 0.0 and edges[-1] == pytest.approx(400.0)
    assert np.all((rep > edges[:-1]) & (rep < edges[1:]))


def test_distribution_object_by_size():
    dist = FractureEnergyDistribution(44.9, 4.3, 1.28, 0.46, e_max_ratio=5.0)
    assert dist.e_max(5.0) == pytest.approx(5 * 81.917, rel=1e-4)
    energies = dist.sample(np.full(4000, 5.0), rng=3)
    assert stats.kstest(energies, lambda x: dist.probability(x, 5.0)).pvalue > 0.01


@pytest.mark.parametrize("kwargs, field", [
    (dict(e50=80.0, sigma=0.0), "sigma"),
    (dict(e50=80.0, sigma=-0.1), "sigma"),
    (dict(e50=0.0, sigma=0.4), "e50"),
    (dict(e50=80.0, sigma=0.4, e_max=50.0), "e_max"),
])
def test_bad_distribution_parameters_name_the_field(kwargs, field):
    with pytest.raises(InputError, match=field):
        breakage_probability(10.0, **kwargs)


def test_negative_energy_and_size_rejected():
    with pytest.raises(InputError, match="energy"):
        breakage_probability(-1.0, 80.0, 0.4)
    with pytest.raises(InputError, match="size_mm"):
        fracture_energy_median(0.0, **SEED002)


def test_emax_size_law_truncates_each_size_at_its_own_emax():
    dist = FractureEnergyDistribution(44.9, 4.3, 1.28, 0.46, e_max_inf=400.0)
    for size in (1.0, 5.0, 50.0):
        e_max = 400.0 * (1 + (4.3 / size) ** 1.28)
        assert dist.e_max(size) == pytest.approx(e_max)
        assert dist.probability(e_max, size) == 1.0
        sample = dist.sample(np.full(3000, size), rng=int(size))
        assert sample.max() < e_max
        assert stats.kstest(sample, lambda x: dist.probability(x, size)).pvalue > 0.01


def test_emax_choices_are_exclusive():
    with pytest.raises(InputError, match="not both"):
        FractureEnergyDistribution(44.9, 4.3, 1.28, 0.46, e_max_ratio=5.0, e_max_inf=400.0)
