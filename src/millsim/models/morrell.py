"""Morrell's C-model (continuum model) of tumbling-mill power: charge shape, net, no-load and gross power.

Morrell, S., 1996. Power draw of wet tumbling mills and its relationship to charge dynamics.
Part 1: a continuum approach to mathematical modelling of mill power draw; Part 2: an empirical
approach to modelling of charge shape, power draw and the effect of slurry. Trans. IMM C 105,
C43-C53 and C54-C62 (as in ../shared/notes/models.md 4.4 and Napier-Munn et al. 1996, JKMRC
Monograph 2, ch. 6).

Angles are in radians, counter-clockwise from the horizontal through the axis, for a mill turning
counter-clockwise (the toe near 230 deg, the shoulder near 45 deg). SI units throughout: lengths in
m, densities in kg/m3, speeds in rev/s, powers in W (Morrell's kW with t/m3 is the same formula).
What was checked, and against what, is in VALIDATION.md ("Power models").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from millsim.constants import G
from millsim._validation import InputError, require_nonnegative, require_positive, require_range
from millsim.models.power import critical_speed

WATER_DENSITY = 1000.0  # kg/m3
GRATE_SLURRY_TOE = 3.395  # rad: Morrell's slurry toe of grate-discharge mills
MORRELL_K = 1.26  # Morrell's lumped factor from net to gross power (industrial mills)


def morrell_charge_angles(total_filling, speed_fraction_critical):
    """Toe and shoulder angles (rad) of the charge, Morrell (1996) Part 2:

    theta_T = 2.5307 (1.2796 - J_t)(1 - exp(-19.42 (phi_c - phi))) + pi/2,
    phi_c = max(phi, 0.35 (3.364 - J_t)),
    theta_S = pi/2 - (theta_T - pi/2) ((0.3386 + 0.1041 phi) + (1.54 - 2.5673 phi) J_t).
    J_t: total filling (balls + rock + voids); phi: share of critical speed.
    """
    require_range("total_filling", total_filling, 0.0, 0.5, low_open=True)
    require_range("speed_fraction_critical", speed_fraction_critical, 0.0, 1.5, low_open=True)
    j, phi = total_filling, speed_fraction_critical
    phi_c = max(phi, 0.35 * (3.364 - j))
    toe = 2.5307 * (1.2796 - j) * (1.0 - math.exp(-19.42 * (phi_c - phi))) + math.pi / 2
    shoulder = math.pi / 2 - (toe - math.pi / 2) * ((0.3386 + 0.1041 * phi) + (1.54 - 2.5673 * phi) * j)
    return toe, shoulder


def mill_speed_rps(diameter, speed_fraction_critical):
    """N_m = phi N_c, N_c = sqrt(2 g / D) / (2 pi) rev/s (D inside liners, as Morrell uses it)."""
    return speed_fraction_critical * critical_speed(diameter) / (2.0 * math.pi)


def morrell_inner_charge_radius(mill_radius, total_filling, speed_fraction_critical, toe=None, shoulder=None):
    """Radius r_i (m) of the charge's inner surface, Morrell (1996) Part 1, from the time a particle
    spends in the charge (t_c) against the time it spends in free fall (t_f):

    r_mean = (r_m / 2)(1 + sqrt(1 - 2 pi J_t / (2 pi + theta_S - theta_T))),
    t_f = sqrt(2 r_mean (sin theta_S - sin theta_T) / g),
    t_c = (2 pi - theta_T + theta_S) / (2 pi N_mean), N_mean = N_m / 2,
    r_i = r_m sqrt(1 - 2 pi beta J_t / (2 pi + theta_S - theta_T)), beta = t_c / (t_f + t_c).
    """
    require_positive("mill_radius", mill_radius)
    if toe is None or shoulder is None:
        toe, shoulder = morrell_charge_angles(total_filling, speed_fraction_critical)
    span = 2.0 * math.pi + shoulder - toe
    r_mean = 0.5 * mill_radius * (1.0 + math.sqrt(1.0 - 2.0 * math.pi * total_filling / span))
    t_f = math.sqrt(2.0 * r_mean * (math.sin(shoulder) - math.sin(toe)) / G)
    n_mean = 0.5 * mill_speed_rps(2.0 * mill_radius, speed_fraction_critical)
    t_c = span / (2.0 * math.pi * n_mean)
    beta = t_c / (t_f + t_c)
    return mill_radius * math.sqrt(1.0 - 2.0 * math.pi * beta * total_filling / span)


def morrell_charge_density(total_filling, ball_filling, ore_density, ball_density, porosity=0.4,
                           slurry_void_fill=0.0, slurry_solids_fraction=0.0):
    """Bulk density of the charge (kg/m3), Morrell (1996):

    rho_c = [J_t rho_o (1 - E + E U S) + J_b (rho_b - rho_o)(1 - E) + J_t E U (1 - S) rho_w] / J_t,

    E the bed porosity, U the share of the voids filled with slurry, S the volume fraction of
    solids in the slurry. A dry DEM charge has U = 0: rho_c = (1 - E)(J_o rho_o + J_b rho_b) / J_t.
    """
    require_range("total_filling", total_filling, 0.0, 0.5, low_open=True)
    require_range("ball_filling", ball_filling, 0.0, total_filling)
    require_positive("ore_density", ore_density)
    require_positive("ball_density", ball_density)
    require_range("porosity", porosity, 0.0, 1.0, low_open=True, high_open=True)
    require_range("slurry_void_fill", slurry_void_fill, 0.0, 1.0)
    require_range("slurry_solids_fraction", slurry_solids_fraction, 0.0, 1.0)
    j_t, j_b, e, u, s = total_filling, ball_filling, porosity, slurry_void_fill, slurry_solids_fraction
    return (j_t * ore_density * (1 - e + e * u * s) + j_b * (ball_density - ore_density) * (1 - e)
            + j_t * e * u * (1 - s) * WATER_DENSITY) / j_t


@dataclass(frozen=True)
class MorrellPower:
    """Net power of Morrell's C-model (W) and the charge shape it used (rad, m)."""

    cylinder_w: float
    cones_w: float
    toe_rad: float
    shoulder_rad: float
    inner_radius_m: float

    @property
    def net_w(self):
        return self.cylinder_w + self.cones_w


def _charge_term(rho_c, rho_p, toe, shoulder, slurry_toe):
    return rho_c * (math.sin(shoulder) - math.sin(toe)) + rho_p * (math.sin(toe) - math.sin(slurry_toe))


def morrell_cylinder_power(mill_radius, length, inner_radius, total_filling, speed_rps, charge_density, toe, shoulder,
                           slurry_density=0.0, slurry_toe=GRATE_SLURRY_TOE):
    """Net power (W) of the cylindrical section, Morrell (1996) Part 1, z = (1 - J_t)^0.4532:

    P = [pi g L N_m r_m / (3 (r_m - z r_i))] [2 r_m^3 - 3 z r_m^2 r_i + r_i^3 (3 z - 2)]
        [rho_c (sin theta_S - sin theta_T) + rho_p (sin theta_T - sin theta_TO)]
      + L rho_c [pi N_m r_m / (r_m - z r_i)]^3 [(r_m - z r_i)^4 - r_i^4 (z - 1)^4].

    It is the rate at which the charge, an annulus r_i..r_m between toe and shoulder whose
    tangential speed falls linearly from 2 pi N_m r_m at the shell to zero at r = z r_i, gains
    potential (lifted from toe to shoulder) and kinetic energy.
    """
    z = (1.0 - total_filling) ** 0.4532
    rm, ri, n = mill_radius, inner_radius, speed_rps
    d = rm - z * ri
    potential = (math.pi * G * length * n * rm / (3.0 * d) * (2 * rm**3 - 3 * z * rm**2 * ri + ri**3 * (3 * z - 2))
                 * _charge_term(charge_density, slurry_density, toe, shoulder, slurry_toe))
    kinetic = length * charge_density * (math.pi * n * rm / d) ** 3 * (d**4 - ri**4 * (z - 1) ** 4)
    return potential + kinetic


def morrell_cones_power(mill_radius, trunnion_radius, cone_length, inner_radius, speed_rps, charge_density, toe,
                        shoulder, slurry_density=0.0, slurry_toe=GRATE_SLURRY_TOE):
    """Net power (W) of the two cone ends, Morrell (1996) Part 1:

    P = [pi g L_d N_m / (3 (r_m - r_t))] [r_m^4 - 4 r_m r_i^3 + 3 r_i^4] [rho_c (sin theta_S - sin theta_T) + ...]
      + [2 pi^3 N_m^3 L_d rho_c / (5 (r_m - r_t))] [r_m^5 - 5 r_m r_i^4 + 4 r_i^5].

    L_d is the length of one cone, r_t the trunnion radius. It is the cylinder's energy rate
    integrated over each cone, whose radius falls linearly from r_m to r_t, with the charge in
    rigid rotation at N_m (models.md wrote r_m - z r_i where r_m - r_t belongs: VALIDATION.md).
    The charge reaches only the part of a cone wider than r_i; where r_t > r_i the integral starts
    at r_t instead (the closed form above is the case r_t <= r_i).
    """
    if cone_length == 0:
        return 0.0
    rm, ri, rt, n = mill_radius, inner_radius, trunnion_radius, speed_rps
    if not 0 <= rt < rm:
        raise InputError(f"trunnion_radius = {rt!r} is invalid: it must lie in [0, mill radius {rm:g}) m")
    a = max(ri, rt)  # the narrowest cone radius the charge reaches
    per_end = cone_length / (rm - rt)  # axial length per unit of radius
    potential = (2 * math.pi * n * G * per_end * (rm**4 - a**4 - 4 * ri**3 * (rm - a)) / 12.0
                 * _charge_term(charge_density, slurry_density, toe, shoulder, slurry_toe))
    kinetic = 4 * math.pi**3 * n**3 * charge_density * per_end * (rm**5 - a**5 - 5 * ri**4 * (rm - a)) / 20.0
    return 2.0 * (potential + kinetic)


def morrell_net_power(diameter, belly_length, total_filling, speed_fraction_critical, charge_density,
                      cone_length=0.0, trunnion_diameter=0.0, slurry_density=0.0, discharge="grate"):
    """Morrell's C-model net power (W) of a mill of inside-liner ``diameter`` and belly length (m).

    Charge shape from :func:`morrell_charge_angles` and :func:`morrell_inner_charge_radius`; power of
    the cylinder and of two cone ends of length ``cone_length`` (0: flat ends) down to the
    trunnion; the slurry pool term only where ``slurry_density`` > 0 (its toe at 3.395 rad for a
    grate discharge, at the charge toe for an overflow mill).
    """
    require_positive("diameter", diameter)
    require_positive("belly_length", belly_length)
    require_positive("charge_density", charge_density)
    require_nonnegative("cone_length", cone_length)
    require_nonnegative("slurry_density", slurry_density)
    if discharge not in ("grate", "overflow"):
        raise InputError(f"discharge = {discharge!r} is invalid: it must be 'grate' or 'overflow'")
    toe, shoulder = morrell_charge_angles(total_filling, speed_fraction_critical)
    rm = diameter / 2
    ri = morrell_inner_charge_radius(rm, total_filling, speed_fraction_critical, toe, shoulder)
    n = mill_speed_rps(diameter, speed_fraction_critical)
    slurry_toe = GRATE_SLURRY_TOE if discharge == "grate" else toe
    cyl = morrell_cylinder_power(rm, belly_length, ri, total_filling, n, charge_density, toe, shoulder,
                                 slurry_density, slurry_toe)
    cones = morrell_cones_power(rm, trunnion_diameter / 2, cone_length, ri, n, charge_density, toe, shoulder,
                                slurry_density, slurry_toe)
    return MorrellPower(cyl, cones, toe, shoulder, ri)


def morrell_no_load_power(diameter, belly_length, speed_fraction_critical, cone_length=0.0):
    """No-load (empty mill) power (W), Morrell (1996) Part 2: 1.68 D^2.05 [phi (0.667 L_d + L)]^0.82 kW.

    D inside liners, L the belly length and L_d the cone length (m); phi the share of critical speed.
    """
    require_positive("diameter", diameter)
    require_positive("belly_length", belly_length)
    require_range("speed_fraction_critical", speed_fraction_critical, 0.0, 1.5, low_open=True)
    require_nonnegative("cone_length", cone_length)
    return 1000.0 * 1.68 * diameter**2.05 * (speed_fraction_critical * (0.667 * cone_length + belly_length)) ** 0.82


def morrell_gross_power(net_w, no_load_w, k=MORRELL_K):
    """Gross (motor input) power (W), Morrell (1996): P_gross = P_no-load + k P_net, k = 1.26 (heat losses
    and the unmodelled share of the charge's motion, fitted to industrial mills)."""
    require_nonnegative("net_w", net_w)
    require_nonnegative("no_load_w", no_load_w)
    require_positive("k", k)
    return no_load_w + k * net_w
