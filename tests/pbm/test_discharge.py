"""Grate classification by hand at its break points, and the crash-stop fit recovering known parameters."""

import math

import numpy as np
import pytest

from millsim._validation import InputError
from millsim.pbm import GrateDischarge, fit_grate_discharge, grate_classification


def test_grate_classification_at_its_break_points():
    xm, xg = 2.0, 32.0
    assert grate_classification(1.0, xm, xg) == 1.0
    assert grate_classification(xm, xm, xg) == 1.0
    assert grate_classification(math.sqrt(xm * xg), xm, xg) == pytest.approx(0.5, rel=1e-14)
    assert grate_classification(xg, xm, xg) == pytest.approx(0.0, abs=1e-15)
    assert grate_classification(50.0, xm, xg) == 0.0


def test_pebble_ports_pass_coarse_rocks_in_proportion_to_their_open_area():
    xm, xg, xp, fp = 2.0, 32.0, 64.0, 0.2
    assert grate_classification(math.sqrt(xm * xg), xm, xg, xp, fp) == pytest.approx(0.2 + 0.8 * 0.5, rel=1e-14)
    assert grate_classification(xg, xm, xg, xp, fp) == pytest.approx(fp, rel=1e-14)  # continuous at the aperture
    assert grate_classification(math.sqrt(xg * xp), xm, xg, xp, fp) == pytest.approx(fp / 2, rel=1e-14)
    assert grate_classification(xp, xm, xg, xp, fp) == 0.0
    grate = GrateDischarge(0.01, xm, xg, xp, fp)
    share = grate.pebble_share(np.array([40.0, 16.0]))
    assert share[0] == 1.0  # above the aperture only the ports pass rocks
    assert share[1] == pytest.approx(fp / grate.classification(16.0), rel=1e-14)


def test_fit_recovers_the_discharge_function_of_a_synthetic_crash_stop():
    true = GrateDischarge(0.004, 1.5, 20.0)
    sizes = 150.0 / np.sqrt(2.0) ** np.arange(1, 20)
    holdup = np.exp(-np.log(sizes / 10.0) ** 2) + 0.01
    product = true.rates(sizes) * holdup
    fitted, measured = fit_grate_discharge(sizes, holdup, product)
    assert fitted.max_rate_per_s == pytest.approx(0.004, rel=1e-6)
    assert fitted.fine_size_mm == pytest.approx(1.5, rel=1e-6)
    assert fitted.grate_aperture_mm == pytest.approx(20.0, rel=1e-6)
    np.testing.assert_allclose(measured, product / holdup)


def test_grate_inputs_are_checked():
    with pytest.raises(InputError, match="below the grate aperture"):
        grate_classification(1.0, 10.0, 5.0)
    with pytest.raises(InputError, match="pebble_port_mm"):
        grate_classification(1.0, 1.0, 5.0, 4.0, 0.1)
    with pytest.raises(InputError, match="max_rate_per_s"):
        GrateDischarge(-1.0, 1.0, 5.0)
