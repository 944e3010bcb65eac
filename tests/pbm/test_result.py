"""The features of the apparent breakage rates that seed 000's Figure 8 (right) shows, read off a rate curve."""

import numpy as np

from millsim.pbm import breakage_rate_features

SIZES = 150.0 / 2 ** (np.arange(1, 24) / 2)  # 106 mm down to 0.1 mm


def _figure8_like():
    """Rates in 1/min: rising to 0.8 at 16 mm, down to 0.1 at 45 mm, up to 0.5 at the top, mostly surface there."""
    x = SIZES
    bed = np.where(x < 25, 0.8 * (x / 16.0) ** 1.2 / (1 + (x / 16.0) ** 4), 0.0)
    body = np.where(x >= 25, 0.1 * (x / 45.0) ** 0.5, 0.0)
    surface = np.where(x >= 25, 0.4 * (x / 106.0) ** 2, 0.0)
    return bed, body, surface


def test_a_curve_with_figure_8s_shape_has_all_five_features():
    bed, body, surface = _figure8_like()
    features = breakage_rate_features(SIZES, body, bed, surface)
    assert [h for _, _, h in features] == [True] * 5
    assert features[1][1] == SIZES[np.argmax(bed)]  # the maximum's size


def test_each_feature_fails_alone_where_the_curve_lacks_it():
    bed, body, surface = _figure8_like()
    # rates that only rise with size: no maximum in 5-30 mm, no dip
    rising = breakage_rate_features(SIZES, np.zeros_like(SIZES), 0.01 * SIZES, np.zeros_like(SIZES))
    assert [h for _, _, h in rising] == [True, False, False, True, False]
    # body breakage above surface breakage at the top: only the last feature fails
    strong_body = breakage_rate_features(SIZES, body * 10 * (SIZES > 100), bed, surface)
    assert [h for _, _, h in strong_body] == [True, True, True, True, False]
    # rates falling beyond 45 mm: no rise to the top
    falling = np.where(SIZES > 45, 0.0, surface)
    no_rise = breakage_rate_features(SIZES, np.where(SIZES > 45, 0.02, body), bed, falling)
    assert not no_rise[3][2]
