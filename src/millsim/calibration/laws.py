"""Closed-form results of the virtual calibration tests, for checking the DEM set-ups against."""

from __future__ import annotations

import math

from millsim.constants import G


def rebound_distance_frictionless(drop_height_m, incline_rad, restitution, impact_height_m, radius_m, g=G):
    """Horizontal distance (m) from where a sphere dropped from rest strikes a plate inclined at ``incline_rad``
    to where it lands on the floor ``impact_height_m`` below the strike, for a frictionless impact.

    The sphere falls ``drop_height_m`` (its centre, from rest) and strikes at V = sqrt(2 g h). With the plate's
    normal n = (sin a, 0, cos a) and downslope tangent t = (cos a, 0, -sin a), a frictionless impact keeps the
    tangential velocity and reverses the normal one times e: v = e V cos a n + V sin a t, i.e.
    v_x = (1 + e) V sin a cos a, v_z = V (e cos^2 a - sin^2 a). The centre, R n from the strike, then flies
    until it is R above the floor; the landing point is below it. Newtonian impact with restitution e
    (e.g. Brach 2007, ch. 3), ballistic flight.
    """
    v = math.sqrt(2.0 * g * drop_height_m)
    s, c = math.sin(incline_rad), math.cos(incline_rad)
    vx, vz = (1.0 + restitution) * v * s * c, v * (restitution * c * c - s * s)
    x0, z0 = radius_m * s, radius_m * c  # the centre at the strike, from the strike point
    drop = z0 + impact_height_m - radius_m  # the centre's fall to its landing height
    t = (vz + math.sqrt(vz * vz + 2.0 * g * drop)) / g
    return x0 + vx * t


def sliding_angle_rigid(friction):
    """Plate angle (rad) at which a body that cannot roll starts to slide: tan(theta) = mu (Coulomb)."""
    return math.atan(friction)
