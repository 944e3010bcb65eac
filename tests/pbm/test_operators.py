"""The rate matrices: what breaks, what is damaged and by how much, and how rates scale."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from millsim._validation import InputError
from millsim.breakage import FractureEnergyDistribution, breakage_probability
from millsim.pbm import Environment, OreBreakage, PbmGrid, Stressing, build_operators, sqrt2_size_edges_mm

ORE = OreBreakage(FractureEnergyDistribution(44.9, 4.3, 1.28, 0.46), gamma=3.0, a_max=60.4, b_prime=0.051)


def _grid(**kw):
    return PbmGrid(tuple(sqrt2_size_edges_mm(16.0, 1.0)), **kw)


def _stressing(grid, energy, rate=1.0, capture="body"):
    C, N, _ = grid.shape
    return Stressing(capture, np.full((C, N, 1), rate), np.full((C, N, 1), energy))


def _damage_by_root(r, gamma):
    """D = [2 gamma r / (2 gamma - 5 D + 5)]^(2 gamma / 5) by bracketing (Tavares & King 2002)."""
    c = 2 * gamma / 5
    return brentq(lambda d: d - (2 * gamma * r / (2 * gamma - 5 * d + 5)) ** c, 0.0, 1.0 - 1e-15, xtol=1e-15)


def test_pristine_fractions_follow_the_truncated_lognormal():
    grid = _grid()
    pi = grid.pristine_fractions(ORE.distribution)
    np.testing.assert_allclose(pi.sum(axis=1), 1.0, rtol=0, atol=1e-14)
    i = 3
    d = grid.representative_size_mm[i]
    e50 = ORE.distribution.median(d)
    edges = grid.energy_edges(e50)
    # the share below the 10th inner edge is P(E; d) there
    assert pi[i, :10].sum() == pytest.approx(breakage_probability(edges[10], e50, 0.46), rel=1e-12)


def test_energies_above_every_fracture_energy_break_everything_captured():
    grid = _grid()
    ops = build_operators(grid, [ORE], Environment((_stressing(grid, 1e9, rate=2.0),)))
    C, N, J = grid.shape
    a = ops.body.reshape(C, N, J, C, N, J)[0, :, :, 0, :, :]  # [to size, to class, from size, from class]
    for i in range(N - 1):
        for j in range(J):
            col = a[:, :, i, j]
            # nothing survives: what comes back to the same size class is the progeny that stays there, pristine
            stays = col[i].sum() + 2.0
            assert ops.body_loss.reshape(C, N, J)[0, i, j] == pytest.approx(2.0 - stays, rel=1e-12)
            np.testing.assert_allclose(col[i] - np.eye(J)[j] * (-2.0), stays * ops.pristine[0, i], rtol=1e-12,
                                       atol=1e-15)
            assert np.all(col[:i] == 0)  # nothing coarser appears


def test_energies_below_every_threshold_only_damage_by_the_closed_form_rule():
    grid = _grid()
    C, N, J = grid.shape
    i = 2
    e50 = ORE.distribution.median(grid.representative_size_mm[i])
    lo, hi = grid.energy_bounds(e50)
    e = 0.5 * lo[0]  # below the weakest particle
    ops = build_operators(grid, [ORE], Environment((_stressing(grid, e),)))
    a = ops.body.reshape(C, N, J, C, N, J)[0, :, :, 0, i, :]  # [to size, to class, from class]
    assert np.all(a[np.arange(N) != i] == 0)  # nothing breaks
    assert np.all(ops.body_loss == 0)
    centres = np.log(np.sqrt(lo * hi))
    for j in range(1, J):
        moved = a[i, :, j] + np.eye(J)[j]  # where the stressed mass of class j went (rate 1)
        assert moved.sum() == pytest.approx(1.0, rel=1e-13)
        e_j = math.sqrt(lo[j] * hi[j])
        expected = math.log(e_j * (1 - _damage_by_root(e / e_j, ORE.gamma)))
        # the fixed pivot keeps the mean of ln E: damaged to exactly the closed-form fracture energy
        assert moved @ centres == pytest.approx(expected, abs=1e-10)
        assert moved[j + 1:].sum() == 0  # damage only weakens


def test_stressings_below_the_minimum_energy_neither_damage_nor_break():
    """One stressing at 0.5 lo_0 of size class 2: with a minimum of 0.6 of each class's fracture energy it is
    below every class's minimum and class 2's column is untouched; a minimum just under e / E_j keeps the
    classes j it clears exactly as without a minimum, and leaves the others untouched."""
    grid = _grid()
    C, N, J = grid.shape
    i = 2
    e50 = ORE.distribution.median(grid.representative_size_mm[i])
    lo, hi = grid.energy_bounds(e50)
    e = 0.5 * lo[0]
    env = Environment((_stressing(grid, e),))
    free = build_operators(grid, [ORE], env).body.reshape(C, N, J, C, N, J)[0, :, :, 0, i, :]
    none = build_operators(grid, [ORE], env, minimum_energy_ratio=0.6).body.reshape(C, N, J, C, N, J)[0, :, :, 0, i, :]
    assert np.all(none == 0)
    centres = np.asarray(grid.representative_energy(e50))
    j_cut = J // 2
    ratio = e / centres[j_cut] * (1 - 1e-9)  # classes up to j_cut are stressed above the minimum
    some = build_operators(grid, [ORE], env, minimum_energy_ratio=ratio).body.reshape(C, N, J, C, N, J)[0, :, :, 0, i, :]
    np.testing.assert_array_equal(some[:, :, : j_cut + 1], free[:, :, : j_cut + 1])
    assert np.all(some[:, :, j_cut + 1:] == 0) and np.any(free[:, :, j_cut + 1:] != 0)
    with pytest.raises(InputError, match="minimum_energy_ratio"):
        build_operators(grid, [ORE], env, minimum_energy_ratio=1.0)


def test_breakage_rates_scale_linearly_with_collision_frequency():
    grid = _grid()
    C, N, J = grid.shape
    energies = np.geomspace(1.0, 1e3, 15)
    rate = np.broadcast_to(np.geomspace(100.0, 0.1, 15), (C, N, 15)).copy()
    env = Environment((Stressing("bed", rate, np.broadcast_to(energies, (C, N, 15)).copy()),))
    one = build_operators(grid, [ORE], env)
    three = build_operators(grid, [ORE], env.scaled(3.0))
    np.testing.assert_allclose(three.bed, 3.0 * one.bed, rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(three.bed_loss, 3.0 * one.bed_loss, rtol=1e-12)
    assert np.all(one.bed_loss.reshape(C, N, J)[0, :-1, :5] > 0)  # the weaker particles of every size break


def test_grid_and_stressing_inputs_are_checked():
    with pytest.raises(InputError, match="strictly decreasing"):
        PbmGrid((1.0, 2.0, 4.0, 0.0))
    with pytest.raises(InputError, match="last one 0"):
        PbmGrid((4.0, 2.0, 1.0))
    with pytest.raises(InputError, match="dem_cut_mm"):
        PbmGrid((4.0, 2.0, 1.0, 0.0), dem_cut_mm=8.0)
    with pytest.raises(InputError, match="capture"):
        Stressing("glue", np.ones((1, 1, 1)), np.ones((1, 1, 1)))
    with pytest.raises(InputError, match=">= 0"):
        Stressing("bed", -np.ones((1, 1, 1)), np.ones((1, 1, 1)))
    grid = _grid()
    with pytest.raises(InputError, match="covers"):
        build_operators(grid, [ORE], Environment((Stressing("bed", np.ones((1, 2, 1)), np.ones((1, 2, 1))),)))


def test_abraded_rocks_shrink_as_one_rock_does():
    """Abrasion alone at the relative rate a: each rock's mass is m0 exp(-a t), so the parents' mass falls as
    exp(-a t) and their mass-weighted mean ln m by exactly a t; they keep their fracture-energy class. On
    classes of equal width Delta in ln m the parents march down as a Poisson process of rate a / Delta."""
    from scipy.linalg import expm
    from scipy.stats import poisson

    from millsim.pbm import SurfaceBreakage

    step = 2.0 ** (1 / 12)  # fine classes, so the worn parents stay far above their products (< d/10)
    edges = 100.0 / step ** np.arange(61)
    grid = PbmGrid(tuple(np.append(edges, 0.0)), energy_ratio_edges=(0.5, 1.0, 2.0))
    C, N, J = grid.shape
    a = 2e-3  # 1/s
    ops = build_operators(grid, [ORE], Environment((), SurfaceBreakage(np.full((C, N), a))))
    assert np.abs(ops.surface.sum(axis=0)).max() < 1e-12 * np.abs(ops.surface).max()
    w0 = np.zeros(grid.shape)
    w0[0, 0, 2] = 1.0  # 1 kg of 100-94 mm rocks, all in fracture-energy class 2
    t = np.log(4.0) / a  # each rock keeps a quarter of its mass: 100 mm -> 63 mm
    w = (expm(ops.surface * t) @ w0.ravel()).reshape(grid.shape)[0]
    parents = w[:40]  # 100 to 10 mm; the worn material lies below a tenth of 94 mm
    assert parents[:, [0, 1, 3]].max() == 0.0
    delta = 3 * np.log(step)
    expected = 0.25 * poisson.pmf(np.arange(40), a * t / delta)
    np.testing.assert_allclose(parents[:, 2], expected, rtol=0, atol=1e-12)
    ln_m = -delta * np.arange(40)  # ln m of each class's centre, from the first's
    assert (ln_m * parents[:, 2]).sum() / parents.sum() == pytest.approx(-a * t, rel=1e-9)
    assert ops.surface_loss[grid.state_index(0, 0, 2)] == pytest.approx(a + a / delta, rel=1e-12)
