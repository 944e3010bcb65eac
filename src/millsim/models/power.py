"""Mill power models engineers use: critical speed, Hogg-Fuerstenau and Bond/Rowland (Morrell: morrell.py, Austin: austin.py).

Sources and their checks are listed in ../shared/notes/models.md (sections 4.4-4.5) and VALIDATION.md.
Units: SI unless a name says otherwise (Bond's formula is in kW per tonne of balls, D in m).
"""

from __future__ import annotations

import math

from scipy.optimize import brentq

from millsim.constants import G
from millsim._validation import InputError, require_positive, require_range


def critical_speed(diameter, ball_diameter=0.0):
    """Critical angular speed omega_c = sqrt(2 g / (D - d)), rad/s: a body of diameter d on the liner of a mill of
    inside diameter D (m) just centrifuges (d = 0: the inside-liner standard of Morrell and Bond)."""
    require_positive("diameter", diameter)
    if not 0 <= ball_diameter < diameter:
        raise InputError(f"ball_diameter = {ball_diameter!r} is invalid: it must lie in [0, D)")
    return math.sqrt(2.0 * G / (diameter - ball_diameter))


def critical_speed_rpm(diameter, ball_diameter=0.0):
    """N_c = 60/(2 pi) omega_c = 42.3 / sqrt(D - d) rpm (:func:`critical_speed`)."""
    return 60.0 / (2.0 * math.pi) * critical_speed(diameter, ball_diameter)


def segment_half_angle(filling):
    """Half-angle theta (rad) of the circular segment holding the filling J: J = (theta - sin theta cos theta)/pi."""
    require_range("filling", filling, 0.0, 1.0, low_open=True, high_open=True)
    return brentq(lambda t: (t - math.sin(t) * math.cos(t)) / math.pi - filling, 1e-9, math.pi - 1e-9, xtol=1e-14)


def segment_centroid_radius(radius, filling):
    """Distance (m) of the segment's centroid from the axis: r_c = 2 R sin^3 theta / (3 (theta - sin theta cos theta))."""
    th = segment_half_angle(filling)
    return 2.0 * radius * math.sin(th) ** 3 / (3.0 * (th - math.sin(th) * math.cos(th)))


def hogg_fuerstenau_power(charge_mass, radius, filling, angular_speed, repose_angle_deg):
    """Hogg & Fuerstenau (1972) torque-arm power P = M g r_c sin(alpha) omega (W).

    The charge of mass M (kg; per metre of mill gives W/m) is a circular segment of the filling J
    whose centroid, at r_c (:func:`segment_centroid_radius`), is turned by alpha (the dynamic angle
    of repose) away from the vertical below the axis.
    """
    require_positive("charge_mass", charge_mass)
    require_positive("angular_speed", abs(angular_speed))
    require_range("repose_angle_deg", repose_angle_deg, 0.0, 90.0)
    return charge_mass * G * segment_centroid_radius(radius, filling) * math.sin(math.radians(repose_angle_deg)) \
        * abs(angular_speed)


def bond_rowland_power_per_tonne(diameter, ball_filling, speed_fraction_critical, ball_size_mm=None):
    """Bond/Rowland ball-mill power per tonne of balls (kW/t), overflow wet grinding:

    kW/t = 4.879 D^0.3 (3.2 - 3 V_p) C_s (1 - 0.1 / 2^(9 - 10 C_s)) + S_s,
    S_s = 1.102 (B - 12.5 D) / 50.8 for D > 3.3 m (B the ball size in mm; else 0).
    D inside liners (m), V_p the ball filling, C_s the share of critical speed. Rowland (1982)
    as quoted in models.md 4.5.
    """
    require_positive("diameter", diameter)
    require_range("ball_filling", ball_filling, 0.0, 0.5, low_open=True)
    require_range("speed_fraction_critical", speed_fraction_critical, 0.0, 1.0, low_open=True)
    c = speed_fraction_critical
    kw = 4.879 * diameter**0.3 * (3.2 - 3.0 * ball_filling) * c * (1.0 - 0.1 / 2.0 ** (9.0 - 10.0 * c))
    if diameter > 3.3 and ball_size_mm is not None:
        kw += 1.102 * (ball_size_mm - 12.5 * diameter) / 50.8
    return kw


def bond_rowland_power(ball_mass, diameter, ball_filling, speed_fraction_critical, ball_size_mm=None):
    """Bond/Rowland net power (W) of ``ball_mass`` kg of balls (per metre of mill: W/m)."""
    require_positive("ball_mass", ball_mass)
    return 1000.0 * ball_mass / 1000.0 * bond_rowland_power_per_tonne(diameter, ball_filling,
                                                                      speed_fraction_critical, ball_size_mm)
