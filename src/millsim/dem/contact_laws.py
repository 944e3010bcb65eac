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

NORMAL_MODELS = {"linear": NORMAL_LINEAR, "hertz": NORMAL_HERTZ, "hysteretic": NORMAL_HYSTERETIC}
ROLLING_MODELS = {"none": ROLLING_NONE, "cdt": ROLLING_CDT, "epsd": ROLLING_EPSD, "epsd2": ROLLING_EPSD2}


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
    """Hertz-Mindlin normal force (N) and tangent normal stiffness S_n (N/m).

    F_n = 4/3 Y* sqrt(R* delta) delta + 2 sqrt(5/6) gamma_d sqrt(S_n m*) delta_dot,
    S_n = 2 Y* sqrt(R* delta), gamma_d = -beta. Source: LIGGGHTS normal_model_hertz.h.
    """
    sqrt_rd = math.sqrt(r_eff * delta)
    s_n = 2.0 * y_eff * sqrt_rd
    k_n = 4.0 / 3.0 * y_eff * sqrt_rd
    c_n = 2.0 * math.sqrt(5.0 / 6.0) * gamma_d * math.sqrt(s_n * m_eff)
    return k_n * delta + c_n * delta_dot, s_n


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
def epsd_rolling_inertia(m_eff_rot_i, m_eff_rot_j):
    """Reduced rolling inertia I_r = 1.4 (I_i' I_j')/(I_i' + I_j') with I' = m R^2 (1.4 m R^2 for a wall)."""
    if m_eff_rot_j == math.inf:
        return 1.4 * m_eff_rot_i
    return 1.4 * m_eff_rot_i * m_eff_rot_j / (m_eff_rot_i + m_eff_rot_j)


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


def achieved_restitution(gamma_d, normal="hertz", limit_force=True):
    """Restitution that a head-on contact with damping ratio gamma_d really gives, by integrating it.

    For the linear dashpot without clipping this is exp(-gamma_d pi / sqrt(1 - gamma_d^2)). For
    Hertz with damping proportional to sqrt(S_n m*) (so to delta^(1/4)), and for either law when the
    attractive end of the force is clipped (limit_force), e still depends on gamma_d only (not on the
    impact speed or the stiffness; Tsuji et al. 1992), but differs from that formula (Thornton et al.
    2013): it is computed here from the dimensionless equation of motion.
    """
    from scipy.integrate import solve_ivp

    if gamma_d <= 0.0:
        return 1.0
    if normal == "hertz":
        k, c = 4.0 / 3.0, 2.0 * math.sqrt(5.0 / 6.0) * gamma_d * math.sqrt(2.0)

        def force(d, v):
            d = max(d, 0.0)
            return k * d**1.5 + c * d**0.25 * v
        t_end = 20.0
    else:
        k, c = 1.0, 2.0 * gamma_d

        def force(d, v):
            return k * max(d, 0.0) + c * v
        t_end = 20.0 * math.pi

    def rhs(t, y):
        return [y[1], -force(y[0], y[1])]

    def separated(t, y):
        return y[0]
    separated.terminal, separated.direction = True, -1

    def force_zero(t, y):
        return force(y[0], y[1]) if t > 1e-9 else 1.0
    force_zero.terminal, force_zero.direction = True, -1
    events = [separated, force_zero] if limit_force else [separated]
    sol = solve_ivp(rhs, (0.0, t_end), [0.0, 1.0], method="DOP853", rtol=1e-11, atol=1e-13, events=events,
                    max_step=0.01)
    for ev in sol.y_events:
        if len(ev):
            return float(-ev[0][1])
    raise RuntimeError("the reference contact did not end")


_CALIBRATION = {}


def damping_ratio_for_restitution(e, normal="hertz", limit_force=True):
    """The damping ratio gamma_d that gives restitution ``e`` exactly for this law (inverse of
    :func:`achieved_restitution`, from a tabulation cached per law). The hysteretic law needs none."""
    from scipy.interpolate import PchipInterpolator

    if e >= 1.0:
        return 0.0
    if normal == "linear" and not limit_force:
        return damping_ratio_from_restitution(e)
    key = (normal, bool(limit_force))
    if key not in _CALIBRATION:
        g = np.concatenate([np.linspace(0.0, 0.3, 61)[1:], np.linspace(0.3, 1.0, 71)[1:], np.geomspace(1.0, 6.0, 40)[1:]])
        es = np.array([achieved_restitution(x, normal, limit_force) for x in g])
        g = np.concatenate([[0.0], g])
        es = np.concatenate([[1.0], es])
        order = np.argsort(es)
        _CALIBRATION[key] = (PchipInterpolator(es[order], g[order]), es.min())
    interp, e_min = _CALIBRATION[key]
    if e < e_min:
        raise ValueError(f"restitution {e} is below what this law reaches ({e_min:.3g}) with damping ratio <= 6")
    return float(interp(e))
