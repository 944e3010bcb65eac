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
