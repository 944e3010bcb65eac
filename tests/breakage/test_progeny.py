import math

import numpy as np
import pytest

from millsim._validation import InputError
from millsim.breakage import (
    JK_DEFAULT_TN_TABLE,
    IncompleteBetaTn,
    TabulatedTn,
    appearance_function,
    progeny_cumulative,
    sample_fragments,
    t10_jk,
    t10_tavares,
)


def test_t10_at_e50b_for_seed002_parameters():
    # notes section 1.9: 60.4 (1 - e^-0.051) = 3.0 % at E = E50b, 24 % at 10 E50b
    assert t10_tavares(50.0, 50.0, 60.4, 0.051) == pytest.approx(60.4 * (1 - math.exp(-0.051)), rel=1e-14)
    assert t10_tavares(50.0, 50.0, 60.4, 0.051) == pytest.approx(3.00, abs=0.01)
    assert t10_tavares(500.0, 50.0, 60.4, 0.051) == pytest.approx(24.2, abs=0.1)


def test_t10_never_exceeds_a():
    e = np.geomspace(1e-3, 1e7, 100)
    assert np.all(t10_tavares(e, 50.0, 60.4, 0.051) <= 60.4)
    assert np.all(t10_jk(e, 76.0, 2.81) <= 76.0)
    assert t10_jk(1e6, 76.0, 2.81) == pytest.approx(76.0)


def test_jk_t10_worked_value():
    # M1 of seed 001 (A = 76.0, b = 2.81) at 1 kWh/t
    assert t10_jk(1.0, 76.0, 2.81) == pytest.approx(76.0 * (1 - math.exp(-2.81)), rel=1e-14)


def test_tabulated_tn_is_the_table_at_its_nodes_and_monotone_between_them():
    """At a node the lookup returns the JK table's entry (an arithmetic check of the lookup); between nodes the
    monotone cubic (PCHIP) stays between the neighbouring entries and rises with t10."""
    tab = TabulatedTn()
    tn = tab.tn(30.0)
    assert tn[2.0] == pytest.approx(92.49) and tn[75.0] == pytest.approx(6.893)
    grid = np.asarray(JK_DEFAULT_TN_TABLE["t10"], float)
    for lo, hi in zip(grid[:-1], grid[1:]):
        mid = tab.tn(0.5 * (lo + hi))
        a, b = tab.tn(lo), tab.tn(hi)
        for n in tab.sizes_n:
            assert a[n] - 1e-12 <= mid[n] <= b[n] + 1e-12 and a[n] < b[n]


def test_incomplete_beta_fit_reproduces_jk_table_within_3_points():
    model = IncompleteBetaTn.jk_default()
    for k, t10 in enumerate(JK_DEFAULT_TN_TABLE["t10"][1:], start=1):
        tn = model.tn(t10)
        for n in (2.0, 4.0, 25.0, 50.0, 75.0):
            # the two-parameter family misses t2 at t10 = 50 by 2.8 points, the rest by under 1.0
            assert tn[n] == pytest.approx(JK_DEFAULT_TN_TABLE[n][k], abs=3.0 if n == 2.0 else 1.1)


@pytest.mark.parametrize("model", [TabulatedTn(), IncompleteBetaTn.jk_default()])
def test_progeny_passes_through_t10_and_tn_and_is_monotone(model):
    t10 = 20.0
    assert progeny_cumulative(0.1, t10, model) == pytest.approx(0.20, rel=1e-12)
    tn = model.tn(t10)
    for n, v in tn.items():
        assert progeny_cumulative(1.0 / n, t10, model) == pytest.approx(v / 100.0, rel=1e-9)
    x = np.geomspace(1e-4, 1.0, 400)
    p = progeny_cumulative(x, t10, model)
    assert np.all(np.diff(p) >= -1e-15)
    assert p[-1] == 1.0 and 0 < p[0] < tn[75.0] / 100.0


def test_appearance_columns_sum_to_one_on_any_grid():
    rng = np.random.default_rng(4)
    for _ in range(20):
        n = int(rng.integers(3, 30))
        edges = np.sort(rng.uniform(0.05, 200.0, n))[::-1]
        edges = np.append(edges, 0.0 if rng.random() < 0.5 else edges[-1] / 2)
        t10 = rng.uniform(0.0, 60.0, n)
        b = appearance_function(edges, t10)
        np.testing.assert_allclose(b.sum(axis=0), 1.0, rtol=0, atol=1e-12)
        assert np.all(b >= -1e-15)
        assert np.allclose(np.triu(b, 1), 0.0)


def test_appearance_on_sqrt2_series_matches_t10():
    # with a root-2 series from the parent's upper edge, passing d/10 is about t10
    edges = 100.0 * 2.0 ** (-np.arange(16) / 2)
    b = appearance_function(edges, 25.0)
    parent = math.sqrt(edges[0] * edges[1])
    passing = 1.0 - np.cumsum(b[:, 0])
    below = np.interp(np.log(parent / 10), np.log(edges[1:][::-1]), passing[::-1])
    assert below == pytest.approx(0.25, abs=0.005)


def test_fragments_and_fines_add_up_to_the_parent():
    """An arithmetic check (the fines are what the fragments leave of the parent): no fragment is lost, none is
    negative, none is larger than the parent or smaller than the minimum size."""
    rng = np.random.default_rng(7)
    for _ in range(200):
        d = rng.uniform(0.01, 0.15)
        mass = 2700 * math.pi * d**3 / 6
        t10 = rng.uniform(1.0, 60.0)
        m, s, fines = sample_fragments(mass, d, t10, 2700.0, 0.004, rng=rng)
        assert m.sum() + fines == pytest.approx(mass, rel=1e-13, abs=0)
        assert fines >= 0 and np.all(m > 0)
        assert np.all(s <= d * (1 + 1e-12)) and np.all(s >= 0.004 * 0.999 if s.size else True)


@pytest.mark.parametrize("t10", [10.0, 30.0, 50.0])
def test_each_size_class_holds_the_mass_the_appearance_function_gives_it(t10):
    """A 100 mm parent, fragments down to 2 mm in sqrt(2) classes, 400 draws: on average every class, the coarse
    tail of rare large fragments included, holds parent mass x (P(x_k) - P(x_k+1)) of progeny_cumulative, and the
    fines P(2 mm / d); the means may differ from these only as the draws' scatter allows (4 standard errors)."""
    d, rho, d_min = 0.1, 2700.0, 0.002
    mass = rho * math.pi * d**3 / 6
    n_cls = int(math.ceil(2 * math.log2(d / d_min)))
    edges = d * 2.0 ** (-np.arange(n_cls + 1) / 2)
    edges[-1] = d_min
    passing = progeny_cumulative(edges / d, t10)
    share = np.r_[1.0, passing[1:]][:-1] - passing[1:]
    rng = np.random.default_rng(5)
    held, fine = [], []
    for _ in range(400):
        m, s, fines = sample_fragments(mass, d, t10, rho, d_min, rng=rng)
        k = np.searchsorted(-edges, -s, side="right") - 1  # the class of each fragment, by its size
        assert np.all((k >= 0) & (k < n_cls))
        held.append(np.bincount(k, m, n_cls) / mass)
        fine.append(fines / mass)
    held, fine = np.array(held), np.array(fine)
    se = held.std(axis=0, ddof=1) / np.sqrt(len(held))
    assert np.all(np.abs(held.mean(axis=0) - share) <= 4 * se + 1e-12), (held.mean(axis=0), share)
    p_fines = progeny_cumulative(np.array([d_min / d]), t10)[0]
    assert abs(fine.mean() - p_fines) <= 4 * fine.std(ddof=1) / np.sqrt(len(fine)) + 1e-12


def test_fragment_sizes_follow_the_progeny_distribution():
    d, rho = 0.1, 2700.0
    mass = rho * math.pi * d**3 / 6
    rng = np.random.default_rng(11)
    below = []
    for _ in range(300):
        m, s, fines = sample_fragments(mass, d, 30.0, rho, 0.002, rng=rng)
        below.append((m[s < d / 10].sum() + fines) / mass)
    assert np.mean(below) == pytest.approx(0.30, abs=0.03)


def test_bad_progeny_input():
    with pytest.raises(InputError, match="A"):
        t10_tavares(1.0, 1.0, 120.0, 0.05)
    with pytest.raises(InputError, match="A"):
        t10_jk(1.0, 0.0, 1.0)
    with pytest.raises(InputError, match="decreasing"):
        appearance_function([1.0, 2.0, 3.0], 10.0)
