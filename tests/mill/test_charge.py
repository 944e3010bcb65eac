"""Random charge placement: no overlaps, inside the drum, and low in it (so large mills settle from a small height)."""

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from millsim.mill.charge import place_randomly


def _segment_share(h):
    """Share of a unit disc below the level h - 1 (h in [0, 2] from the bottom): (acos(1-h) - (1-h) sqrt(2h-h^2)) / pi."""
    c = 1.0 - h
    return (math.acos(c) - c * math.sqrt(max(0.0, 1.0 - c * c))) / math.pi


def _check_no_overlap(pos, r, length):
    images = np.vstack([pos + [0, 0, s] for s in (0.0, length, -length)])
    tree = cKDTree(images)
    for i, j in tree.query_pairs(2 * r.max()):
        a, b = i % len(pos), j % len(pos)
        if a != b:
            assert np.linalg.norm(images[i] - images[j]) >= r[a] + r[b] - 1e-12


def test_a_sparse_charge_is_placed_below_the_level_that_holds_it_loosely():
    """2000 spheres of 50 mm in a 1 m radius, 0.5 m periodic slice: 0.131 m3 of solids at a 0.3 solids
    fraction fill the segment below y = -0.357 m (segment share 0.278)."""
    rng = np.random.default_rng(7)
    d = np.full(2000, 0.05)
    pos = place_randomly(d, 1.0, 0.5, rng)
    share = 2000 * math.pi * 0.05**3 / 6 / (0.3 * math.pi * 0.5)
    h = 0.5  # bisect the segment level independently of the code's root finder
    lo, hi = 0.0, 2.0
    for _ in range(60):
        h = 0.5 * (lo + hi)
        lo, hi = (h, hi) if _segment_share(h) < share else (lo, h)
    y_cap = h - 1.0
    assert share == pytest.approx(0.278, abs=1e-3) and y_cap == pytest.approx(-0.357, abs=2e-3)
    # random placement jams before 0.3 near walls, so the level rises by R/20 steps as rounds stall: most of
    # the charge still lies under the first level and all of it low in the drum (a uniform placement in the
    # disc would put 72 % above y_cap and reach y = +0.97 m)
    top = pos[:, 1] + 0.025
    assert np.mean(top <= y_cap + 1e-12) > 0.75 and top.max() < 0.15
    assert np.all(np.hypot(pos[:, 0], pos[:, 1]) <= 1.0 - 0.025 + 1e-12)
    assert np.all((pos[:, 2] >= 0) & (pos[:, 2] < 0.5))
    _check_no_overlap(pos, d / 2, 0.5)


def test_a_charge_that_does_not_fit_loosely_raises_its_level_until_it_fits():
    """A 30 % filling of 10 mm balls needs more than the loose level allows (random placement stops
    near 0.3 solids fraction): the level rises and everything is still placed without overlap."""
    rng = np.random.default_rng(3)
    r_inner, length = 0.14, 0.05
    n = int(0.3 * 0.6 * math.pi * 0.15**2 * length / (math.pi * 0.01**3 / 6))
    d = np.full(n, 0.01)
    pos = place_randomly(d, r_inner, length, rng)
    assert n == 1215
    assert np.all(np.hypot(pos[:, 0], pos[:, 1]) <= r_inner - 0.005 + 1e-12)
    _check_no_overlap(pos, d / 2, length)
    with pytest.raises(ValueError, match="loose_packing"):
        place_randomly(d, r_inner, length, rng, loose_packing=0.0)
    # still weighted to the bottom: a uniform placement in the disc would centre on y = 0
    assert pos[:, 1].mean() < -0.1 * r_inner


def _ball_mill(filling, slice_length="200 mm", **extra):
    from millsim.case import default_case

    return default_case().with_overrides({
        "mill.diameter": "800 mm", "mill.length": "1.2 m", "mill.slice_length": slice_length,
        "liner.count": 12, "liner.height": "40 mm", "liner.top_width": "40 mm",
        "charge.ball_sizes": ["15 mm"], "charge.ball_filling": filling, **extra})


@pytest.mark.parametrize("slice_length", ["200 mm", None])
def test_a_45_percent_ball_filling_of_15_mm_balls_fits_an_800_mm_mill(slice_length):
    """The fullest ball mills run at J_b = 0.45: 0.27 of the drum is steel, more than random placement
    reaches inside the lifter tips. The lattice places every ball, without overlap, inside the tips
    (and clear of the end walls of a full-length mill)."""
    from millsim.case import build_mill

    case = _ball_mill(0.45, slice_length, **({} if slice_length else {"mill.length": "200 mm"}))
    model = build_mill(case)
    st = model.sim.state
    n = int(round(0.45 * 0.6 * math.pi * 0.4**2 * 0.2 / (math.pi * 0.015**3 / 6)))
    assert len(st) == n == 15360
    assert model.ball_filling == pytest.approx(0.45, rel=1e-3)
    assert np.all(np.hypot(st.position[:, 0], st.position[:, 1]) <= 0.36 - 0.0075 + 1e-12)
    if slice_length is None:
        assert np.all((st.position[:, 2] >= 0.0075) & (st.position[:, 2] <= 0.2 - 0.0075))
    else:
        assert np.all((st.position[:, 2] >= 0) & (st.position[:, 2] < 0.2))
    _check_no_overlap(st.position, st.radius, 0.2 if slice_length else 1e3)


def test_a_50_percent_total_filling_of_balls_and_rocks_fits_and_puts_the_largest_lowest():
    from millsim.mill.charge import place_on_lattice

    rng = np.random.default_rng(1)
    r_inner, length = 0.36, 0.2
    balls = np.full(8000, 0.015)
    rocks = np.full(int(0.05 * 0.6 * math.pi * 0.4**2 * length / (math.pi * 0.01**3 / 6)), 0.01)
    d = np.concatenate([balls, rocks])
    pos = place_on_lattice(d, r_inner, length, rng)
    _check_no_overlap(pos, d / 2, length)
    assert np.all(np.hypot(pos[:, 0], pos[:, 1]) <= r_inner - d / 2 + 1e-12)
    # size groups fill rows from the bottom: every rock sits above every ball
    assert pos[8000:, 1].min() > pos[:8000, 1].max()


def test_random_placement_stays_the_default_where_the_bed_fits_loosely():
    """The embedded lab mill (J_b = 0.3 of 10 mm balls in a 300 mm drum: 0.21 of the disc inside the lifter
    tips is steel) keeps its random start."""
    from millsim.case import build_mill, default_case

    st = build_mill(default_case()).sim.state
    random = build_mill(default_case().with_overrides({"charge.placement": "random"})).sim.state
    assert len(st) == 1215 and np.array_equal(st.position, random.position)
    lattice = build_mill(default_case().with_overrides({"charge.placement": "lattice"})).sim.state
    assert len(lattice) == 1215 and not np.allclose(np.sort(lattice.position[:, 1]), np.sort(st.position[:, 1]))
