"""Morrell's C-model: the closed forms against a numerical integration of the continuum they come from,
the charge shape's own limits, and the no-load and gross power as Morrell (1996) writes them."""

import math

import pytest
from scipy.integrate import dblquad, quad

from millsim.models import (
    morrell_charge_angles,
    morrell_charge_density,
    morrell_cones_power,
    morrell_cylinder_power,
    morrell_gross_power,
    morrell_inner_charge_radius,
    morrell_net_power,
    morrell_no_load_power,
)
from millsim.models.morrell import G, mill_speed_rps

# a 34 x 17 ft SAG mill (seed 001) at 72 % of critical, J_t = 0.24, J_b = 0.11
D, L, JT, JB, PHI = 10.36, 5.18, 0.24, 0.11, 0.72


def _shape():
    toe, shoulder = morrell_charge_angles(JT, PHI)
    ri = morrell_inner_charge_radius(D / 2, JT, PHI)
    return toe, shoulder, ri, mill_speed_rps(D, PHI)


def test_cylinder_power_is_the_energy_rate_of_the_continuum_charge():
    """Integrate, shell by shell, the mass flow rho L v(r) dr lifted from toe to shoulder and brought
    to speed v(r) = 2 pi N r_m (r - z r_i)/(r_m - z r_i): the closed form to 1e-9."""
    toe, shoulder, ri, n = _shape()
    rho = morrell_charge_density(JT, JB, 2700.0, 7800.0)
    z = (1 - JT) ** 0.4532
    rm = D / 2

    def v(r):
        return 2 * math.pi * n * rm * (r - z * ri) / (rm - z * ri)

    lift = math.sin(shoulder) - math.sin(toe)
    numeric = quad(lambda r: rho * L * v(r) * (G * r * lift + 0.5 * v(r) ** 2), ri, rm, epsabs=0, epsrel=1e-12)[0]
    assert morrell_cylinder_power(rm, L, ri, JT, n, rho, toe, shoulder) == pytest.approx(numeric, rel=1e-9)


@pytest.mark.parametrize("trunnion_radius", [0.8, 2.0, 4.0])
def test_cone_power_is_the_cylinder_law_over_a_narrowing_cone(trunnion_radius):
    """Each cone: its radius falls linearly from r_m to r_t over L_d; the charge fills r_i..r_c, in rigid
    rotation. Both ends, double integral against the closed form to 1e-8 (r_t = 4 m > r_i: the
    charge meets the trunnion, and the integral starts there)."""
    toe, shoulder, ri, n = _shape()
    rho, rm, ld = 4000.0, D / 2, 1.2
    lift = math.sin(shoulder) - math.sin(toe)
    a = max(ri, trunnion_radius)

    def slice_power(r, rc):  # per unit radius of the shell, per unit r
        v = 2 * math.pi * n * r
        return rho * v * (G * r * lift + 0.5 * v**2) * ld / (rm - trunnion_radius)

    numeric = 2 * dblquad(slice_power, a, rm, lambda rc: ri, lambda rc: rc, epsabs=0, epsrel=1e-11)[0]
    got = morrell_cones_power(rm, trunnion_radius, ld, ri, n, rho, toe, shoulder)
    assert got == pytest.approx(numeric, rel=1e-8)
    if trunnion_radius < ri:  # Morrell's closed form, written out
        closed = (math.pi * G * ld * n / (3 * (rm - trunnion_radius)) * (rm**4 - 4 * rm * ri**3 + 3 * ri**4) * rho * lift
                  + 2 * math.pi**3 * n**3 * ld * rho / (5 * (rm - trunnion_radius)) * (rm**5 - 5 * rm * ri**4 + 4 * ri**5))
        assert got == pytest.approx(closed, rel=1e-12)


def test_inner_radius_holds_the_whole_charge_when_nothing_falls():
    """At a crawl the charge spends no time in flight (beta -> 1): the annulus r_i..r_m between toe and
    shoulder then holds the whole filling, (span/2)(r_m^2 - r_i^2) = J_t pi r_m^2."""
    phi = 1e-7
    toe, shoulder = morrell_charge_angles(JT, phi)
    ri = morrell_inner_charge_radius(1.0, JT, phi)
    span = 2 * math.pi + shoulder - toe
    assert 0.5 * span * (1 - ri**2) == pytest.approx(JT * math.pi, rel=1e-4)
    # and at speed, part of the charge is in flight: the active annulus is thinner
    assert morrell_inner_charge_radius(1.0, JT, 0.75) > ri


def test_charge_density_of_a_dry_bed_and_of_a_slurry_filled_one():
    # dry (U = 0): solids only, (1 - E)(J_o rho_o + J_b rho_b)/J_t
    assert morrell_charge_density(0.24, 0.11, 2700, 7800, 0.4) == pytest.approx(
        0.6 * (0.13 * 2700 + 0.11 * 7800) / 0.24, rel=1e-12)
    # voids filled with slurry of 40 % solids by volume: add 0.4 E of ore and 0.6 E of water
    wet = morrell_charge_density(0.24, 0.11, 2700, 7800, 0.4, slurry_void_fill=1.0, slurry_solids_fraction=0.4)
    assert wet == pytest.approx(0.6 * (0.13 * 2700 + 0.11 * 7800) / 0.24 + 0.4 * (0.4 * 2700 + 0.6 * 1000), rel=1e-12)


def test_net_power_adds_cones_and_shrinks_past_the_peak_speed():
    rho = morrell_charge_density(JT, JB, 2700, 7800)
    flat = morrell_net_power(D, L, JT, PHI, rho)
    coned = morrell_net_power(D, L, JT, PHI, rho, cone_length=1.5, trunnion_diameter=1.6)
    assert flat.cones_w == 0 and coned.cones_w > 0
    assert coned.net_w == pytest.approx(flat.net_w + coned.cones_w, rel=1e-12)
    # Morrell's power rises with speed to a peak in the 75-90 % range and falls after
    p = [morrell_net_power(D, L, JT, phi, rho).net_w for phi in (0.6, 0.7, 0.8, 0.9, 1.0)]
    assert p[0] < p[1] < p[2] and p[4] < max(p)
    # a dry 34 x 17 ft charge of 24 % draws megawatts: 3-8 MW is where mills of this size run
    assert 3e6 < flat.net_w < 8e6


def test_no_load_and_gross_power_as_morrell_writes_them():
    # 1.68 D^2.05 [phi (0.667 L_d + L)]^0.82 kW, by hand for D = 10.36, L = 5.18, L_d = 1.5, phi = 0.72
    by_hand = 1.68 * 10.36**2.05 * (0.72 * (0.667 * 1.5 + 5.18)) ** 0.82
    assert morrell_no_load_power(D, L, PHI, cone_length=1.5) / 1000 == pytest.approx(by_hand, rel=1e-12)
    assert morrell_gross_power(5e6, 6e5) == pytest.approx(6e5 + 1.26 * 5e6, rel=1e-12)


def test_bad_input_names_the_field():
    with pytest.raises(ValueError, match="total_filling"):
        morrell_net_power(D, L, 0.7, PHI, 4000.0)
    with pytest.raises(ValueError, match="trunnion_radius"):
        morrell_cones_power(1.0, 1.2, 0.5, 0.6, 0.2, 4000.0, 4.0, 0.8)
    with pytest.raises(ValueError, match="discharge"):
        morrell_net_power(D, L, JT, PHI, 4000.0, discharge="sideways")
