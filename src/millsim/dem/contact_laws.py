"""Contact laws for spheres: each a small function with its equation and source.

These functions are Numba ``njit`` (inlined into the kernels) and callable from Python, so the
same law is tested once and used everywhere. Units are SI. Conventions: delta is the overlap (m),
delta_dot its rate (m/s, > 0 approaching), m_eff and r_eff the reduced mass and radius.

Sources: LIGGGHTS-PUBLIC 3.8 (normal_model_hertz.h, normal_model_hooke.h, tangential_model_history.h,
rolling_model_cdt.h, rolling_model_epsd.h, rolling_model_epsd2.h), which implement EDEM's
Hertz-Mindlin no-slip; Walton & Braun (1986) for the hysteretic linear spring; Ai et al. (2011),
Powder Technol. 206, for EPSD rolling resistance.
"""

from __future__ import annotations

import math

import numpy as np

from numba import njit

NORMAL_LINEAR = 0  # linear spring-dashpot
NORMAL_HERTZ = 1  # Hertz-Mindlin no-slip
NORMAL_HYSTERETIC = 2  # Walton-Braun hysteretic linear spring

ROLLING_NONE = 0
ROLLING_CDT = 1  # constant directional torque (EDEM "type A")
ROLLING_EPSD = 2  # elastic-plastic spring-dashpot, Ai et al. (2011)
ROLLING_EPSD2 = 3  # spring from k_t R*^2, no dashpot (LIGGGHTS epsd2)
# kernel codes; names, time steps and damping calibration per law: millsim.dem.registry


@njit(cache=True, inline="always")
def effective_youngs_modulus(y1, nu1, y2, nu2):
    """Y* from 1/Y* = (1 - nu1^2)/Y1 + (1 - nu2^2)/Y2, Pa (a rigid body has Y = inf)."""
    return 1.0 / ((1.0 - nu1 * nu1) / y1 + (1.0 - nu2 * nu2) / y2)


@njit(cache=True, inline="always")
def effective_shear_modulus(y1, nu1, y2, nu2):
    """G* from 1/G* = 2(2 - nu1)(1 + nu1)/Y1 + 2(2 - nu2)(1 + nu2)/Y2, Pa (LIGGGHTS global_properties)."""
    return 1.0 / (2.0 * (2.0 - nu1) * (1.0 + nu1) / y1 + 2.0 * (2.0 - nu2) * (1.0 + nu2) / y2)


@njit(cache=True, inline="always")
def damping_ratio_from_restitution(e):
    """gamma_d = -ln e / sqrt(pi^2 + ln^2 e): the linear dashpot's damping ratio giving restitution e exactly.

    The Hertz-Mindlin beta of EDEM/LIGGGHTS is -gamma_d (beta = ln e / sqrt(ln^2 e + pi^2)).
    """
    if e >= 1.0:
        return 0.0
    le = math.log(e)
    return -le / math.sqrt(math.pi * math.pi + le * le)


@njit(cache=True, inline="always")
def hertz_normal_force(delta, delta_dot, y_eff, r_eff, m_eff, gamma_d):
    """Hertz-Mindlin normal force (N), tangent stiffness S_n and secant stiffness k_n (N/m).

    F_n = k_n delta + 2 sqrt(5/6) gamma_d sqrt(S_n m*) delta_dot, k_n = 4/3 Y* sqrt(R* delta),
    S_n = 2 Y* sqrt(R* delta), gamma_d = -beta. Source: LIGGGHTS normal_model_hertz.h.
    """
    sqrt_rd = math.sqrt(r_eff * delta)
    s_n = 2.0 * y_eff * sqrt_rd
    k_n = 4.0 / 3.0 * y_eff * sqrt_rd
    c_n = 2.0 * math.sqrt(5.0 / 6.0) * gamma_d * math.sqrt(s_n * m_eff)
    return k_n * delta + c_n * delta_dot, s_n, k_n


@njit(cache=True, inline="always")
def hertz_tangential_stiffness(delta, g_eff, r_eff):
    """Mindlin no-slip tangential stiffness S_t = 8 G* sqrt(R* delta), N/m."""
    return 8.0 * g_eff * math.sqrt(r_eff * delta)


@njit(cache=True, inline="always")
def hertz_tangential_damping(s_t, m_eff, gamma_d):
    """Tangential damping coefficient 2 sqrt(5/6) gamma_d sqrt(S_t m*), N s/m."""
    return 2.0 * math.sqrt(5.0 / 6.0) * gamma_d * math.sqrt(s_t * m_eff)


@njit(cache=True, inline="always")
def linear_damping_coefficient(k_n, m_eff, gamma_d):
    """Dashpot c_n = 2 gamma_d sqrt(m* k_n), N s/m: restitution e exactly when attraction is allowed."""
    return 2.0 * gamma_d * math.sqrt(m_eff * k_n)


@njit(cache=True, inline="always")
def linear_normal_force(delta, delta_dot, k_n, m_eff, gamma_d):
    """Linear spring-dashpot normal force F_n = k_n delta + c_n delta_dot, N (Cundall & Strack 1979)."""
    return k_n * delta + linear_damping_coefficient(k_n, m_eff, gamma_d) * delta_dot


@njit(cache=True, inline="always")
def hysteretic_normal_force(delta, delta_max, k_load, e):
    """Walton-Braun hysteretic spring: F = k1 delta on loading, k2 (delta - delta0) on unloading, N.

    k2 = k1 / e^2 and delta0 = delta_max (1 - k1/k2) give restitution e exactly; the force never
    pulls (F >= 0). ``delta_max`` is the largest overlap so far in this contact. Source: Walton &
    Braun (1986), J. Rheol. 30; Rocky DEM technical manual (linear hysteretic spring).
    """
    if delta >= delta_max:
        return k_load * delta
    k_unload = k_load / (e * e)
    delta0 = delta_max * (1.0 - e * e)
    f = k_unload * (delta - delta0)
    return f if f > 0.0 else 0.0


@njit(cache=True, inline="always")
def hooke_stiffness_from_velocity(y_eff, r_eff, m_eff, v_char):
    """LIGGGHTS hooke stiffness k_n = 16/15 sqrt(R*) Y* (15 m* V^2 / (16 sqrt(R*) Y*))^(1/5), N/m.

    The linear stiffness whose maximum overlap at impact speed V equals Hertz's (normal_model_hooke.h).
    """
    sr = math.sqrt(r_eff)
    return 16.0 / 15.0 * sr * y_eff * (15.0 * m_eff * v_char * v_char / (16.0 * sr * y_eff)) ** 0.2


@njit(cache=True, inline="always")
def epsd_rolling_stiffness(k_n, mu_r, r_eff):
    """EPSD rolling stiffness k_r = 2.25 k_n mu_r^2 R*^2, N m/rad (Ai et al. 2011)."""
    return 2.25 * k_n * mu_r * mu_r * r_eff * r_eff


@njit(cache=True, inline="always")
def epsd_rolling_inertia(m_i, r_i, m_j, r_j):
    """Reduced rolling inertia of a pair, I_r = 1.4 I_i' I_j' / (I_i' + I_j') with I' = m R^2, kg m2 (Ai et al. 2011)."""
    ii = m_i * r_i * r_i
    ij = m_j * r_j * r_j
    return 1.4 * ii * ij / (ii + ij)


@njit(cache=True, inline="always")
def epsd_rolling_inertia_wall(m_i, r_i):
    """Rolling inertia of a sphere against a wall (I_j' infinite), I_r = 1.4 m R^2, kg m2 (Ai et al. 2011)."""
    return 1.4 * m_i * r_i * r_i


def linear_contact_duration(k_n, m_eff, e):
    """Duration of a linear spring-dashpot contact, t_c = pi / sqrt(k/m* - (c/2m*)^2), s."""
    gd = damping_ratio_from_restitution(e)
    c = linear_damping_coefficient(k_n, m_eff, gd)
    return math.pi / math.sqrt(k_n / m_eff - (c / (2.0 * m_eff)) ** 2)


def hertz_contact_duration(m_eff, r_eff, y_eff, impact_speed):
    """Elastic Hertz contact duration t_c = 2.868 (m*^2 / (R* Y*^2 v))^(1/5), s (Johnson 1985, sec. 11.4).

    The constant is 2 x 1.4716 (15/16)^(2/5) = 2.8683.
    """
    return 2.8683 * (m_eff * m_eff / (r_eff * y_eff * y_eff * impact_speed)) ** 0.2


def rayleigh_time_step(radius, density, shear_modulus, poisson_ratio):
    """Rayleigh time t_R = pi R sqrt(rho/G) / (0.1631 nu + 0.8766), s (EDEM, LIGGGHTS check/timestep/gran)."""
    return math.pi * radius * math.sqrt(density / shear_modulus) / (0.1631 * poisson_ratio + 0.8766)


@njit(cache=True)
def _reference_contact_force(d, v, hertz, gamma_d):
    """Dimensionless head-on contact force of :func:`achieved_restitution` (unit mass, unit approach speed)."""
    dd = max(d, 0.0)
    if hertz:
        return 4.0 / 3.0 * dd**1.5 + 2.0 * math.sqrt(5.0 / 6.0) * gamma_d * math.sqrt(2.0) * dd**0.25 * v
    return dd + 2.0 * gamma_d * v


@njit(cache=True)
def _reference_rebound_speed(gamma_d, hertz, limit_force, h):
    """Integrate the dimensionless contact from first touch (d = 0, v = 1) by RK4 with step ``h``; the rebound
    speed where the overlap returns to 0 or, with ``limit_force``, where the force would turn attractive
    (interpolated within the step). NaN if the contact has not ended by t = 100."""
    d, v = 0.0, 1.0
    f = _reference_contact_force(d, v, hertz, gamma_d)
    t = 0.0
    while t < 100.0:
        k1d, k1v = v, -f
        k2d, k2v = v + 0.5 * h * k1v, -_reference_contact_force(d + 0.5 * h * k1d, v + 0.5 * h * k1v, hertz, gamma_d)
        k3d, k3v = v + 0.5 * h * k2v, -_reference_contact_force(d + 0.5 * h * k2d, v + 0.5 * h * k2v, hertz, gamma_d)
        k4d, k4v = v + h * k3v, -_reference_contact_force(d + h * k3d, v + h * k3v, hertz, gamma_d)
        d1 = d + h / 6.0 * (k1d + 2.0 * k2d + 2.0 * k3d + k4d)
        v1 = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
        f1 = _reference_contact_force(d1, v1, hertz, gamma_d)
        t += h
        if d1 <= 0.0:
            return -(v + d / (d - d1) * (v1 - v))
        if limit_force and f1 <= 0.0 < f:
            return -(v + f / (f - f1) * (v1 - v))
        d, v, f = d1, v1, f1
    return np.nan


REFERENCE_CONTACT_STEP = 5e-5  # of the dimensionless time: e within 5e-7 of an rtol 1e-11 DOP853 integration


def achieved_restitution(gamma_d, normal="hertz", limit_force=True):
    """Restitution that a head-on contact with damping ratio gamma_d really gives, by integrating it.

    For the linear dashpot without clipping this is exp(-gamma_d pi / sqrt(1 - gamma_d^2)). For
    Hertz with damping proportional to sqrt(S_n m*) (so to delta^(1/4)), and for either law when the
    attractive end of the force is clipped (limit_force), e still depends on gamma_d only (not on the
    impact speed or the stiffness; Tsuji et al. 1992), but differs from that formula (Thornton et al.
    2013): it is computed here from the dimensionless equation of motion (RK4, compiled). A contact so
    overdamped that it never ends gives 0.
    """
    if gamma_d <= 0.0:
        return 1.0
    e = _reference_rebound_speed(float(gamma_d), normal == "hertz", bool(limit_force), REFERENCE_CONTACT_STEP)
    return 0.0 if not math.isfinite(e) else max(float(e), 0.0)


MAX_DAMPING_RATIO = 6.0


def damping_ratio_for_restitution(e, normal="hertz", limit_force=True):
    """The damping ratio gamma_d that gives restitution ``e`` exactly for this law: the root of
    :func:`achieved_restitution` (gamma_d) = e in [0, 6] (Brent's method, to 1e-10). The hysteretic law needs none."""
    from scipy.optimize import brentq

    if e >= 1.0:
        return 0.0
    if normal == "linear" and not limit_force:
        return damping_ratio_from_restitution(e)
    e_min = achieved_restitution(MAX_DAMPING_RATIO, normal, limit_force)
    if e < e_min:
        raise ValueError(f"restitution {e} is below what this law reaches ({e_min:.3g}) with damping ratio <= "
                         f"{MAX_DAMPING_RATIO:g}")
    return float(brentq(lambda g: achieved_restitution(g, normal, limit_force) - e, 0.0, MAX_DAMPING_RATIO,
                        xtol=1e-10))
