"""The virtual tests against closed forms: a frictionless rebound as Newton's impact law and ballistics say, and
balls that cannot roll sliding where tan(angle) = friction; both outputs monotone in their coefficient."""

import math

import pytest

from millsim.calibration import (FastenedBallsTest, ReboundTest, CalibrationMaterials, rebound_distance_frictionless,
                                 sliding_angle_rigid)

SOFT = 1e9  # Pa: softened, as the seed cases (neither output depends on it)


def _materials(e, mu, normal="hertz"):
    return CalibrationMaterials({"ore": (2700.0, SOFT, 0.25), "steel": (7800.0, SOFT, 0.3)},
                         {("ore", "steel"): {"restitution": e, "friction": mu, "rolling_friction": 0.0},
                          ("steel", "steel"): {"restitution": e, "friction": mu, "rolling_friction": 0.0}},
                         {"normal": normal})


REBOUND = ReboundTest(particle_diameter_m=0.011, drop_height_m=0.1, incline_deg=45.0, impact_height_m=0.145,
                      particle_material="ore", plate_material="steel")


@pytest.mark.parametrize("e", [0.4, 0.7, 0.9])
def test_a_frictionless_rebound_lands_where_the_impact_law_and_ballistics_say(e):
    result = REBOUND.run(_materials(e, 0.0))
    expected = rebound_distance_frictionless(0.1, math.radians(45.0), e, 0.145, 0.0055)
    # the restitution of a contact resolved at 0.05 of the Rayleigh time is within 0.3 % of the one asked
    assert result.value == pytest.approx(expected, rel=0.005)
    assert result.traces["impact_speed_m_per_s"] == pytest.approx(math.sqrt(2 * 9.81 * 0.1), rel=1e-12)


def test_the_rebound_grows_with_restitution_and_friction_shortens_it():
    d = [REBOUND.run(_materials(e, 0.5, normal="hysteretic")).value for e in (0.4, 0.6, 0.8)]
    assert d[0] < d[1] < d[2]
    assert REBOUND.run(_materials(0.6, 0.5)).value < REBOUND.run(_materials(0.6, 0.0)).value


@pytest.mark.parametrize("mu", [0.3, 0.5])
def test_balls_that_cannot_roll_slide_where_tan_angle_is_the_friction(mu):
    test = FastenedBallsTest(ball_diameter_m=0.08, ball_material="steel", plate_material="steel",
                             start_angle_deg=math.degrees(sliding_angle_rigid(mu)) - 3.0, max_angle_deg=50.0)
    result = test.run(_materials(0.9, mu))
    # past Coulomb's angle the slip accelerates at g cos(a) (1 + mu^2) x (tilt rate x t): the 0.2 mm/s threshold
    # is passed 0.033 s, 0.066 deg at 2 deg/s, after the slide begins (0.068 deg measured)
    assert result.value - math.degrees(sliding_angle_rigid(mu)) == pytest.approx(0.066, abs=0.02)


def test_balls_that_do_not_slide_by_the_largest_angle_say_so():
    from millsim._validation import InputError

    test = FastenedBallsTest(ball_diameter_m=0.08, ball_material="steel", plate_material="steel",
                             start_angle_deg=20.0, max_angle_deg=25.0)
    with pytest.raises(InputError, match="did not slide by max_angle = 25.0 deg"):
        test.run(_materials(0.9, 0.8))
