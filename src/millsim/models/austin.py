"""Austin's power equations: SAG mills (Austin 1990) and ball mills (Austin, Klimpel & Luckie 1984).

Units: D and L in m, densities in kg/m3, powers in W (the published constants give kW with t/m3).
"""

from __future__ import annotations

from millsim._validation import require_positive, require_range


def _speed_term(phi):
    """phi (1 - 0.1 / 2^(9 - 10 phi)): the speed dependence shared by Bond's and Austin's equations."""
    return phi * (1.0 - 0.1 / 2.0 ** (9.0 - 10.0 * phi))


def austin_sag_power(diameter, length, total_filling, ball_filling, speed_fraction_critical, ore_density,
                     ball_density, solids_mass_fraction=1.0, porosity=0.4, k=10.6, a=1.03):
    """Net power of a SAG mill's cylinder (W), Austin (1990), Minerals & Metallurgical Processing 7, 57-63:

    P = K D^2.5 L (1 - A J) [(1 - eps_B)(rho_s / w_c) J + 0.6 J_B (rho_b - rho_s / w_c)] phi (1 - 0.1 / 2^(9 - 10 phi))

    kW with D, L in m and densities in t/m3; K = 10.6, A = 1.03, eps_B = 0.4; J the total and J_B the
    ball filling, w_c the mass fraction of solids in the slurry (1 for a dry charge). Form as on
    the SAGMILLING.COM wiki page "Austin SAG model" (A. Doll).
    """
    require_positive("diameter", diameter)
    require_positive("length", length)
    require_range("total_filling", total_filling, 0.0, 0.5, low_open=True)
    require_range("ball_filling", ball_filling, 0.0, total_filling)
    require_range("speed_fraction_critical", speed_fraction_critical, 0.0, 1.0, low_open=True)
    require_positive("ore_density", ore_density)
    require_positive("ball_density", ball_density)
    require_range("solids_mass_fraction", solids_mass_fraction, 0.0, 1.0, low_open=True)
    rho_s, rho_b = ore_density / 1000.0 / solids_mass_fraction, ball_density / 1000.0
    charge = (1 - porosity) * rho_s * total_filling + 0.6 * ball_filling * (rho_b - rho_s)
    return 1000.0 * k * diameter**2.5 * length * (1 - a * total_filling) * charge * _speed_term(speed_fraction_critical)


def austin_ball_mill_power(diameter, length, ball_filling, speed_fraction_critical, ball_density=7800.0):
    """Net power of a ball mill (W), Austin, Klimpel & Luckie (1984), Process Engineering of Size Reduction:

    m_p = 7.33 J phi_c (1 - 0.937 J)(1 - 0.1 / 2^(9 - 10 phi_c)) rho_b L D^2.3   (kW, rho_b in t/m3)

    J the ball-bed filling (bed porosity 0.4), rho_b the density of the balls.
    """
    require_positive("diameter", diameter)
    require_positive("length", length)
    require_range("ball_filling", ball_filling, 0.0, 0.5, low_open=True)
    require_range("speed_fraction_critical", speed_fraction_critical, 0.0, 1.0, low_open=True)
    require_positive("ball_density", ball_density)
    j = ball_filling
    return 1000.0 * 7.33 * j * (1 - 0.937 * j) * _speed_term(speed_fraction_critical) * ball_density / 1000.0 \
        * length * diameter**2.3
