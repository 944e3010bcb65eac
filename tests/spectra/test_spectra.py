"""Spectra from a known set of synthetic collisions: classification, binning, frequency and percentiles, exactly."""

import numpy as np
import pytest

from millsim._validation import InputError
from millsim.spectra import (
    CONTACT_CLASSES,
    EnergyBins,
    SizeClasses,
    SpectraAccumulator,
    binned_quantile,
    body_shares,
    contact_class,
    synthetic_records,
)

BALL, ROCK, WALL = 0, 1, -1
EDGES = (1e-3, 1e-2, 1e-1, 1.0)  # J: three bins, plus underflow and overflow


def _records():
    # (kind_i, kind_j, wall, e_normal J, e_tangential J, diameter_i m, mass_i kg, diameter_j, mass_j)
    rows = [
        (BALL, BALL, -1, 2e-3, 0.0, 0.02, 3.0, 0.02, 3.0),
        (BALL, BALL, -1, 5e-3, 0.0, 0.02, 3.0, 0.02, 3.0),
        (BALL, BALL, -1, 2e-2, 0.0, 0.02, 3.0, 0.02, 3.0),
        (BALL, BALL, -1, 0.5, 0.0, 0.02, 3.0, 0.02, 3.0),
        (BALL, WALL, 0, 1e-4, 0.0, 0.02, 3.0, np.nan, np.inf),  # underflow
        (BALL, WALL, 0, 3.0, 0.0, 0.02, 3.0, np.nan, np.inf),  # overflow
        (ROCK, BALL, -1, 0.2, 0.0, 0.01, 1.0, 0.02, 3.0),  # ball-rock, written rock first
        (ROCK, ROCK, -1, 0.05, 0.01, 0.01, 1.0, 0.01, 1.0),
        (ROCK, WALL, 1, 0.2, 0.0, 0.01, 1.0, np.nan, np.inf),  # wall 1 is an end wall
    ]
    a = np.array(rows, dtype=float)
    return synthetic_records(len(rows), kind_i=a[:, 0], kind_j=a[:, 1], wall=a[:, 2], e_normal=a[:, 3],
                             e_tangential=a[:, 4], diameter_i=a[:, 5], mass_i=a[:, 6], diameter_j=a[:, 7],
                             mass_j=a[:, 8], material_i=np.where(a[:, 0] == ROCK, 1, 0),
                             material_j=np.where(a[:, 1] == ROCK, 1, np.where(a[:, 1] == BALL, 0, 2)),
                             component_j=np.where(a[:, 1] < 0, -1, 0))


def _spectra(split="mass", batches=1):
    acc = SpectraAccumulator(SizeClasses.from_mm([8, 16, 32]), 1, split, youngs=[200e9, 50e9, 200e9],
                             poisson=[0.3, 0.25, 0.3], collision_bins=EnergyBins(EDGES),
                             specific_bins=EnergyBins((1e-3, 1e-2, 1e-1, 1.0)), wall_roles=["liner", "end"])
    for _ in range(batches):
        acc.open_batch()
        acc.add(_records())
        acc.add_holdup([0.01, 0.01, 0.02], [1.0, 1.0, 3.0], [ROCK, ROCK, BALL], [0, 0, 0])
        acc.close_batch(duration=2.0, work_in=10.0)
    return acc.result()


def test_contact_classes_by_kinds_and_wall_role():
    got = contact_class([BALL, BALL, ROCK, ROCK, BALL, ROCK, BALL, ROCK], [BALL, ROCK, BALL, ROCK, WALL, WALL, WALL, WALL],
                        [0, 0, 0, 0, 0, 0, 1, 1])
    assert [CONTACT_CLASSES[k] for k in got] == ["ball-ball", "ball-rock", "ball-rock", "rock-rock", "ball-liner",
                                                 "rock-liner", "ball-end", "rock-end"]


def test_collision_frequency_per_class():
    ds = _spectra()
    f = ds.collision_frequency
    assert f.sel(contact_class="ball-ball") == 2.0  # 4 collisions in 2 s
    assert f.sel(contact_class="ball-liner") == 1.0  # the underflow and overflow collisions count
    assert f.sel(contact_class="ball-rock") == 0.5
    assert f.sel(contact_class="rock-rock") == 0.5
    assert f.sel(contact_class="rock-end") == 0.5
    assert f.sel(contact_class="rock-liner") == 0.0
    assert float(f.sum()) == 4.5


def test_cumulative_frequency_at_the_edges_is_exact():
    ds = _spectra()
    cf = ds.cumulative_frequency.sel(measure="normal")
    np.testing.assert_array_equal(cf.sel(contact_class="ball-ball").values, [2.0, 1.0, 0.5, 0.0])
    np.testing.assert_array_equal(cf.sel(contact_class="ball-liner").values, [0.5, 0.5, 0.5, 0.5])
    # rock-rock: total = normal 0.05 + shear 0.01
    assert ds.cumulative_frequency.sel(contact_class="rock-rock", measure="total").values.tolist() == [0.5, 0.5, 0, 0]
    # an energy on an edge (shear 0.01 J) counts as >= it
    assert ds.cumulative_frequency.sel(contact_class="rock-rock", measure="shear").values.tolist() == [0.5, 0.5, 0, 0]


def test_energy_weighted_spectrum_and_balance():
    ds = _spectra()
    w = ds.dissipation_rate.sel(contact_class="ball-ball", measure="normal").values  # W per bin, with under/overflow
    np.testing.assert_allclose(w, [0.0, 7e-3 / 2, 2e-2 / 2, 0.5 / 2, 0.0], rtol=1e-15)
    total_j = 2e-3 + 5e-3 + 2e-2 + 0.5 + 1e-4 + 3.0 + 0.2 + 0.06 + 0.2
    assert ds.attrs["dissipation_w"] == pytest.approx(total_j / 2.0, rel=1e-14)
    assert ds.attrs["energy_balance"] == pytest.approx(total_j / 10.0, rel=1e-14)


def test_percentiles_log_interpolated_in_the_bin():
    ds = _spectra()
    p = ds.energy_percentile_j.sel(contact_class="ball-ball", measure="normal")
    # F at the edges: 0, 0.5, 0.75, 1.0
    assert float(p.sel(quantile=0.5)) == pytest.approx(1e-2, rel=1e-12)
    assert float(p.sel(quantile=0.8)) == pytest.approx(0.1 * 10**0.2, rel=1e-12)
    assert float(p.sel(quantile=0.9)) == pytest.approx(0.1 * 10**0.6, rel=1e-12)
    # half the ball-liner collisions lie below the lowest edge: their median is not resolved
    assert np.isnan(ds.energy_percentile_j.sel(contact_class="ball-liner", measure="normal", quantile=0.5))


def test_binned_quantile_nan_without_collisions():
    assert np.isnan(binned_quantile(np.zeros(5), EDGES, 0.8))


def test_body_specific_energy_split_by_mass():
    ds = _spectra("mass")
    sf = ds.specific_cumulative_frequency.sel(measure="normal", component=0)
    # ball-rock 0.2 J over 1 + 3 kg: both bodies take 0.05 J/kg; the rock is in 8-16 mm, the ball 16-32 mm
    rock = sf.sel(contact_class="ball-rock", kind="rock", size_class="8-16 mm").values
    ball = sf.sel(contact_class="ball-rock", kind="ball", size_class="16-32 mm").values
    np.testing.assert_array_equal(rock, [0.5, 0.5, 0.0, 0.0])
    np.testing.assert_array_equal(ball, [0.5, 0.5, 0.0, 0.0])
    assert float(sf.sel(contact_class="ball-rock", kind="ball", size_class="8-16 mm")[0]) == 0.0
    # a wall takes nothing: the rock at the end wall takes 0.2 J / 1 kg
    end = sf.sel(contact_class="rock-end", kind="rock", size_class="8-16 mm").values
    np.testing.assert_array_equal(end, [0.5, 0.5, 0.5, 0.0])


def test_specific_power_of_a_size_class():
    ds = _spectra("mass")
    ws = ds.specific_power_cumulative.sel(kind="rock", size_class="8-16 mm", component=0, measure="normal").values
    # energy taken by rocks of 8-16 mm: ball-rock 0.05 J, rock-rock 0.05 J (0.025 J to each rock), rock-end
    # 0.2 J; hold-up 2 kg of them; 2 s
    assert ws[0] == pytest.approx((0.05 + 0.05 + 0.2) / (2.0 * 2.0), rel=1e-14)
    # with specific energy >= 0.1 J/kg only the end-wall collision (0.2 J/kg) is left
    assert ws[2] == pytest.approx(0.2 / 4.0, rel=1e-14)
    assert np.isnan(ds.specific_power_cumulative.sel(kind="rock", size_class="16-32 mm", component=0,
                                                     measure="normal")).all()


def test_stiffness_split_gives_the_softer_body_more():
    rec = _records()
    s_i, s_j = body_shares(rec, "stiffness", [200e9, 50e9, 200e9], [0.3, 0.25, 0.3])
    k_steel, k_rock = 200e9 / (1 - 0.09), 50e9 / (1 - 0.0625)
    # record 6: rock (i) against a ball (j): E_rock = E k_steel / (k_rock + k_steel)
    assert s_i[6] == pytest.approx(k_steel / (k_rock + k_steel), rel=1e-14)
    assert s_i[6] + s_j[6] == pytest.approx(1.0, rel=1e-15)
    # a wall is a body of its own material for this rule, and takes no share in the spectra
    assert s_j[4] == 0.0 and s_i[4] == pytest.approx(0.5, rel=1e-14)


def test_batches_give_standard_errors():
    ds = _spectra(batches=3)
    assert ds.collision_frequency.sel(contact_class="ball-ball") == 2.0
    assert ds.collision_frequency_stderr.sel(contact_class="ball-ball") == 0.0  # identical batches
    assert _spectra(batches=1).collision_frequency_stderr.isnull().all()


def test_size_classes_sqrt2_series_and_unclassified_particles():
    sc = SizeClasses.sqrt2(0.008, 0.1)
    assert sc.edges_m[0] == 0.008 and sc.edges_m[-1] >= 0.1
    np.testing.assert_allclose(np.diff(np.log(sc.edges_m)), np.log(2) / 2, rtol=1e-12)
    assert sc.index([0.008, 0.0113, 0.1]).tolist() == [0, 0, sc.n - 1]
    with pytest.raises(InputError, match="diameter 5 mm unclassified"):
        sc.index([0.005])


@pytest.mark.parametrize("edges", [(1e-3, 1e-3, 1.0), (1.0, 0.1), (-1.0, 1.0), (0.0, 1.0), (1e-3,)])
def test_bad_energy_bins(edges):
    with pytest.raises(InputError, match="edges"):
        EnergyBins(edges)


def test_bad_log_bins_and_split():
    with pytest.raises(InputError, match="positive and increasing"):
        EnergyBins.log(1.0, 0.1)
    with pytest.raises(InputError, match="energy_split"):
        SpectraAccumulator(SizeClasses.from_mm([1, 2]), energy_split="volume")
    with pytest.raises(InputError, match="strictly increasing"):
        SizeClasses.from_mm([2, 1])
