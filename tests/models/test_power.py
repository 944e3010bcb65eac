"""Power models against worked numbers: the drum-slice case M of ../shared/bench (analyze.py, an
independent implementation) and the 5.0 x 7.0 m ball mill of models.md 4.5."""

import math

import pytest

from millsim.models import bond_rowland_power, bond_rowland_power_per_tonne, critical_speed_rpm, \
    hogg_fuerstenau_power, morrell_charge_angles, segment_centroid_radius, segment_half_angle

# case M: 705.7 kg of balls per metre, D = 0.80 m, J = 0.30, omega = 3.7376 rad/s, 75 % of critical. The
# bench prints M to 0.05 kg (0.4 W) and the powers to 0.5 W: 1 W tolerances
M_PER_M, R, J, OMEGA = 705.7, 0.40, 0.30, 3.7376


def test_critical_speed_is_42p3_over_sqrt_d():
    assert critical_speed_rpm(1.0) == pytest.approx(42.3, abs=0.01)
    assert critical_speed_rpm(4.0) == pytest.approx(42.3 / 2, abs=0.01)


def test_segment_of_case_m():
    assert math.degrees(segment_half_angle(J)) == pytest.approx(71.4, abs=0.05)
    assert segment_centroid_radius(R, J) == pytest.approx(0.2407, abs=5e-5)
    # a half-full mill: theta = 90 deg, r_c = 4 R / (3 pi)
    assert segment_centroid_radius(R, 0.5) == pytest.approx(4 * R / (3 * math.pi), rel=1e-9)


@pytest.mark.parametrize("alpha, watts_per_m", [(35, 3572), (40, 4003), (45, 4404)])
def test_hogg_fuerstenau_reproduces_the_bench_table(alpha, watts_per_m):
    assert hogg_fuerstenau_power(M_PER_M, R, J, OMEGA, alpha) == pytest.approx(watts_per_m, abs=1.0)


def test_bond_rowland_reproduces_the_bench_table_and_the_5x7_m_mill():
    assert bond_rowland_power(M_PER_M, 0.80, J, 0.75) == pytest.approx(5359, abs=1.0)
    # models.md 4.5: 5.0 x 7.0 m at 75 % of critical and 35 % filling draws "about 2.7 MW" (Bond);
    # balls at a bulk density of 4.65 t/m3
    balls_t = 0.35 * math.pi * 5.0**2 / 4 * 7.0 * 4.65
    assert bond_rowland_power_per_tonne(5.0, 0.35, 0.75) * balls_t / 1000 == pytest.approx(2.7, abs=0.1)


def test_morrell_toe_and_shoulder_at_30_percent_filling_and_75_percent_of_critical():
    """Morrell (1996) Part 2 evaluated by hand: phi_c = 0.35 (3.364 - 0.3) = 1.0724;
    theta_T = 2.5307 x 0.9796 x (1 - exp(-19.42 x 0.3224)) + pi/2 = 4.04514 rad (231.77 deg);
    theta_S = pi/2 - 2.47434 x (0.41668 - 0.11564) = 0.82594 rad (47.32 deg)."""
    toe, shoulder = morrell_charge_angles(0.30, 0.75)
    assert toe == pytest.approx(4.04514, abs=2e-5) and shoulder == pytest.approx(0.82594, abs=2e-5)
    # the equations' own limit: at phi_c the toe stands at pi/2 and the charge is centrifuged
    assert morrell_charge_angles(0.30, 0.35 * (3.364 - 0.30))[0] == pytest.approx(math.pi / 2, abs=1e-12)
