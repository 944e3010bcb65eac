"""The population balance against its analytic limits: the linear PBM (expm), Whiten's steady state, mass."""

import numpy as np
import pytest
from scipy.linalg import expm


from millsim._validation import InputError
from millsim.breakage import FractureEnergyDistribution, appearance_function
from millsim.pbm import (
    BedsOverloaded,
    Environment,
    Feed,
    GrateDischarge,
    OreBreakage,
    PbmGrid,
    PopulationBalance,
    Stressing,
    SurfaceBreakage,
    build_operators,
    sqrt2_size_edges_mm,
    whiten_steady_state,
)

ORE = OreBreakage(FractureEnergyDistribution(44.9, 4.3, 1.28, 0.46), gamma=3.0, a_max=60.4, b_prime=0.051)
# b' so large that t10 = A for every broken particle, and gamma so large that nothing is damaged:
# the model must then reduce to the linear population balance with b = appearance_function(t10 = A)
SATURATED = OreBreakage(ORE.distribution, gamma=1e6, a_max=40.0, b_prime=1e4)
HUGE = 1e9  # J/kg, above every fracture energy of the grid


def _grid(n_sizes=10, **kw):
    return PbmGrid(tuple(sqrt2_size_edges_mm(20.0, 20.0 / 2 ** ((n_sizes - 1) / 2))), **kw)


def _everything_breaks(grid, capture, rate_by_size):
    """One energy bin above every fracture energy: every stressed particle breaks."""
    C, N, _ = grid.shape
    rate = np.broadcast_to(np.asarray(rate_by_size, float)[None, :, None], (C, N, 1)).copy()
    return Stressing(capture, rate, np.full((C, N, 1), HUGE), "synthetic")


def _size_masses(traj):
    return traj.holdup_kg.sum(axis=(1, 3))


def test_batch_bed_breakage_equals_the_linear_pbm_exponential():
    """Damage off, fixed spectra: dm/dt = (B - I) S m with S_i = lambda m_c,i / W, solved by expm to 1e-8."""
    grid = _grid()
    N = grid.n_sizes
    lam_mc = np.linspace(0.8, 0.1, N)  # lambda m_c,i, kg/s
    lam_mc[-1] = 0.0
    env = Environment((_everything_breaks(grid, "bed", lam_mc),))
    pb = PopulationBalance(build_operators(grid, [SATURATED], env))
    w_total = 2.0
    m0 = np.zeros(N)
    m0[:3] = [0.5, 0.3, 0.2]
    w0 = pb.initial_state(size_fractions=m0, mass_kg=w_total)
    times = np.array([0.0, 1.0, 5.0, 20.0])
    traj = pb.integrate(w0, 20.0, times, rtol=1e-12, atol_relative=1e-15)
    s = lam_mc / w_total
    b = appearance_function(np.asarray(grid.size_edges_mm), 40.0)
    a = (b - np.eye(N)) @ np.diag(s)
    expected = np.stack([expm(a * t) @ (w_total * m0) for t in times])
    np.testing.assert_allclose(_size_masses(traj), expected, rtol=0, atol=1e-8 * w_total)
    assert traj.mass_balance_relative_error < 1e-12


def test_body_breakage_with_discharge_reaches_whitens_steady_state():
    """Damage off, body capture, a grate: the steady state equals Whiten's top-down solution to 1e-8."""
    grid = _grid(dem_cut_mm=5.0)
    N = grid.n_sizes
    s = np.linspace(0.05, 0.5, N)
    s[-1] = 0.0
    env = Environment((_everything_breaks(grid, "body", s),))
    fractions = np.zeros((1, N))
    fractions[0, :4] = [0.4, 0.3, 0.2, 0.1]
    feed = Feed(2.0, (1.0,), fractions)
    grate = GrateDischarge(0.02, 1.0, 8.0)
    pb = PopulationBalance(build_operators(grid, [SATURATED], env), feed, grate)
    w = pb.steady_state().reshape(grid.shape).sum(axis=2)[0]
    d = grate.rates(grid.representative_size_mm)
    d = np.where(d > 0, d, 1e-300)  # Whiten's form needs d > 0; classes above the grate have p = 0
    b = appearance_function(np.asarray(grid.size_edges_mm), 40.0)
    _, holdup = whiten_steady_state(2.0 * fractions[0], s, d, b)
    np.testing.assert_allclose(w, holdup, rtol=1e-8, atol=1e-10 * holdup.sum())


def test_dynamic_run_approaches_the_steady_state_and_keeps_mass():
    grid = _grid(n_sizes=12, components=("soft", "hard"), dem_cut_mm=6.0)
    C, N, J = grid.shape
    lam = np.geomspace(2000.0, 1.0, 30)
    energies = np.geomspace(0.5, 2000.0, 30)
    dem = grid.dem_size.astype(float)
    body = Stressing("body", np.broadcast_to((lam * 2e-4)[None, None, :] * dem[None, :, None], (C, N, 30)).copy(),
                     np.broadcast_to(energies, (C, N, 30)).copy(), "rock impacts")
    bed = Stressing("bed", np.broadcast_to((lam * 1e-4)[None, None, :] * (1 - dem)[None, :, None], (C, N, 30)).copy(),
                    np.broadcast_to(energies / 5, (C, N, 30)).copy(), "beds")
    surface = SurfaceBreakage(np.broadcast_to(2e-3 * dem, (C, N)).copy())
    hard = OreBreakage(FractureEnergyDistribution(150.0, 4.3, 1.28, 0.46), 3.0, 60.4, 0.051)
    ops = build_operators(grid, [ORE, hard], Environment((body, bed), surface))
    for m in (ops.body, ops.bed, ops.surface):
        assert np.abs(m.sum(axis=0)).max() < 1e-12 * np.abs(m).max()
    fractions = np.zeros((C, N))
    fractions[:, :3] = 1 / 3
    feed = Feed(1.0, (0.7, 0.3), fractions)
    pb = PopulationBalance(ops, feed, GrateDischarge(0.05, 0.5, 6.0, 12.0, 0.1))
    steady = pb.steady_state()
    assert np.abs(pb.derivative(steady)).max() < 1e-10 * feed.rate_kg_per_s
    traj = pb.integrate(pb.initial_state(size_fractions=fractions, mass_kg=10.0), 3000.0,
                        np.array([0.0, 100.0, 3000.0]), rtol=1e-8)
    assert traj.mass_balance_relative_error < 1e-10
    np.testing.assert_allclose(traj.holdup_kg[-1].sum(), steady.sum(), rtol=1e-3)
    # the tougher component builds up in the hold-up beyond its 30 % of the feed
    hard_share = traj.holdup_kg[-1, 1].sum() / traj.holdup_kg[-1].sum()
    assert hard_share > 0.3
    # the steady state solved by forward substitution over the J x J blocks is the dense LU's
    assert pb._block == J
    pb._block = None
    np.testing.assert_allclose(pb.steady_state(), steady, rtol=0, atol=1e-10 * steady.sum())


def test_batch_gets_finer_with_time():
    grid = _grid()
    C, N, _ = grid.shape
    energies = np.geomspace(1.0, 500.0, 20)
    rate = np.broadcast_to(np.geomspace(5.0, 0.01, 20), (C, N, 20)).copy()
    env = Environment((Stressing("bed", rate, np.broadcast_to(energies, (C, N, 20)).copy()),))
    pb = PopulationBalance(build_operators(grid, [ORE], env))
    m0 = np.zeros(N)
    m0[0] = 1.0
    traj = pb.integrate(pb.initial_state(size_fractions=m0, mass_kg=1.0), 60.0, np.linspace(0, 60, 7))
    passing = np.cumsum(_size_masses(traj)[:, ::-1], axis=1)[:, ::-1]  # mass finer than each class's top
    assert np.all(np.diff(passing[:, 1:], axis=0) > 0)


def test_feed_and_grate_inputs_are_checked():
    grid = _grid()
    N = grid.n_sizes
    with pytest.raises(InputError, match="sum to 1"):
        Feed(1.0, (1.0,), np.full((1, N), 0.5))
    with pytest.raises(InputError, match="feed rate"):
        Feed(-1.0, (1.0,), np.eye(1, N))
    ops = build_operators(grid, [ORE], Environment())
    with pytest.raises(InputError, match="grate_aperture_mm"):
        PopulationBalance(ops, Feed(1.0, (1.0,), np.eye(1, N)), GrateDischarge(0.1, 10.0, 25.0))
    with pytest.raises(InputError, match="one ore per component"):
        build_operators(_grid(components=("a", "b")), [ORE], Environment())
    with pytest.raises(InputError, match="batch"):
        PopulationBalance(ops).steady_state()




def test_a_feed_beyond_what_the_beds_can_break_has_no_steady_state():
    """A bed has a fixed mass, so beds break at most lambda m_c kg/s of what cannot leave: feed more, the mill fills."""
    grid = _grid()
    N = grid.n_sizes
    lam_mc = np.full(N, 0.01)  # kg/s captured per class
    lam_mc[-1] = 0.0
    env = Environment((_everything_breaks(grid, "bed", lam_mc),))
    ops = build_operators(grid, [SATURATED], env)
    top = np.eye(1, N)  # all feed in the top class, far above the grate
    grate = GrateDischarge(0.05, 0.1, 1.0)
    assert PopulationBalance(ops, Feed(0.005, (1.0,), top), grate).steady_state().sum() > 0
    with pytest.raises(BedsOverloaded, match="grows without bound"):
        PopulationBalance(ops, Feed(0.02, (1.0,), top), grate).steady_state()
