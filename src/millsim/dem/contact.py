"""One contact, one step: forces, history update and energy accounting shared by particle and wall kernels.

Per-contact history is a row of ``N_HIST`` floats (column indices below). Energies are accumulated
with the trapezoidal rule over each step's relative displacement, so that for any law the normal
work integral over a whole contact is the normal dissipated energy (the elastic energy is zero again
at separation):

- E_normal = int F_n d(delta) (viscous or hysteretic loss, J);
- E_tangential = -int F_t . v_t dt (friction sliding and tangential damping; the tangential spring's
  energy left when the contact ends is lost with it, and is counted here, J);
- E_rolling = int M_r . omega_t dt (rolling resistance, J);
- E_loading = int F_n d(delta) while the overlap first grows (Rocky's "impact energy", J);
- v_impact: normal approach speed at first touch (m/s, EDEM-style impact energy 1/2 m* v^2).
"""

from __future__ import annotations

import math

from numba import njit

from millsim.dem.layout import (
    H_DELTA_MAX,
    H_DELTA_OLD,
    H_E_LOADING,
    H_E_NORMAL,
    H_E_ROLLING,
    H_E_TANGENTIAL,
    H_FN_OLD,
    H_FT_OLD,
    H_MR_OLD,
    H_ROLL,
    H_SHEAR,
    H_T_START,
    H_V_IMPACT,
    N_HIST,
    P_ETA_ROLL,
    P_KT_RATIO,
    P_V_CHAR,
    TOUCH_LOADING,
    TOUCH_NONE,
    TOUCH_UNLOADING,
)
from millsim.dem.contact_laws import (
    NORMAL_HERTZ,
    NORMAL_HYSTERETIC,
    ROLLING_CDT,
    ROLLING_EPSD,
    ROLLING_EPSD2,
    epsd_rolling_stiffness,
    hertz_normal_force,
    hertz_tangential_damping,
    hertz_tangential_stiffness,
    hooke_stiffness_from_velocity,
    hysteretic_normal_force,
    linear_damping_coefficient,
    linear_normal_force,
)

# history columns (H_*), contact states (TOUCH_*) and model parameters (P_*): millsim.dem.layout


@njit(cache=True, inline="always")
def contact_update(hist, row, touch, delta, nx, ny, nz, vrx, vry, vrz, wrx, wry, wrz, m_eff, r_eff, i_roll,
                   y_eff, g_eff, gamma_d, rest, mu, mu_r, k_fixed, law, model, dt, time):
    """Advance one touching contact by one step; returns (F_n, Ft(3), Mr(3), new touch state).

    n points from body j (or the wall) to body i; v_r is the velocity of i's surface relative to j's
    at the contact point; w_r = omega_i - omega_j. The force on i is F_n n + F_t, the torques are
    -R_i n x F_t - M_r on i and -R_j n x F_t + M_r on j. ``delta`` > 0. ``law``: the LawChoice the
    kernel is compiled for (its branches below are constants); ``model``: the laws' parameters (layout.P_*).
    """
    normal_model = law.normal
    rolling_model = law.rolling
    first = touch == TOUCH_NONE
    v_n = vrx * nx + vry * ny + vrz * nz
    delta_dot = -v_n
    if first:
        for c in range(N_HIST):
            hist[row, c] = 0.0
        hist[row, H_V_IMPACT] = delta_dot
        hist[row, H_T_START] = time
        # the overlap (negative: a gap) before this step's drift, which moved the bodies at the
        # velocity given here: the first step's work then spans the whole drift, as the integrator's
        # does (counting from overlap 0 missed 6 % of a Hertz impact's loss at 0.2 of the Rayleigh time)
        hist[row, H_DELTA_OLD] = delta - delta_dot * dt
        touch = TOUCH_LOADING
    delta_old = hist[row, H_DELTA_OLD]
    delta_max = hist[row, H_DELTA_MAX]

    # --- normal force and stiffnesses
    if normal_model == NORMAL_HERTZ:
        f_n, _, k_n_secant = hertz_normal_force(delta, delta_dot, y_eff, r_eff, m_eff, gamma_d)
        k_t = hertz_tangential_stiffness(delta, g_eff, r_eff)
        c_t = hertz_tangential_damping(k_t, m_eff, gamma_d)
    else:
        k_lin = k_fixed if k_fixed > 0.0 else hooke_stiffness_from_velocity(y_eff, r_eff, m_eff, model[P_V_CHAR])
        k_n_secant = k_lin
        k_t = model[P_KT_RATIO] * k_lin
        c_t = linear_damping_coefficient(k_t, m_eff, gamma_d)
        if normal_model == NORMAL_HYSTERETIC:
            f_n = hysteretic_normal_force(delta, delta_max, k_lin, rest)
        else:
            f_n = linear_normal_force(delta, delta_dot, k_lin, m_eff, gamma_d)
    if law.limit_force and f_n < 0.0:
        f_n = 0.0
    if delta > delta_max:
        hist[row, H_DELTA_MAX] = delta
    abs_fn = abs(f_n)

    # --- tangential spring with history, capped by Coulomb friction (LIGGGHTS tangential history)
    vtx = vrx - v_n * nx
    vty = vry - v_n * ny
    vtz = vrz - v_n * nz
    sx = hist[row, H_SHEAR] + vtx * dt
    sy = hist[row, H_SHEAR + 1] + vty * dt
    sz = hist[row, H_SHEAR + 2] + vtz * dt
    sn = sx * nx + sy * ny + sz * nz
    sx -= sn * nx
    sy -= sn * ny
    sz -= sn * nz
    # Coulomb limit |F_t| <= mu |F_n|. Default: the cap acts on spring plus dashpot and a sliding
    # spring holds the whole capped force (LAMMPS instead leaves the spring the capped force less the
    # dashpot part, which turns the spring against the sliding when the dashpot alone exceeds the
    # cap early in an impact: gross-sliding impacts then lose 10 % of their tangential impulse).
    # LIGGGHTS 3.8 (tangential_model_history.h) caps the spring alone and adds the dashpot only
    # while sticking, which lets F_t exceed mu F_n.
    ft_max = mu * abs_fn
    spring_only = law.spring_cap
    dash = 0.0 if spring_only else c_t  # the dashpot inside the capped force, or added below
    ftx = -k_t * sx - dash * vtx
    fty = -k_t * sy - dash * vty
    ftz = -k_t * sz - dash * vtz
    ft_mag = math.sqrt(ftx * ftx + fty * fty + ftz * ftz)
    if ft_mag > ft_max:
        ratio = ft_max / ft_mag
        ftx *= ratio
        fty *= ratio
        ftz *= ratio
        # sliding: the spring holds the limiting force
        sx = -ftx / k_t
        sy = -fty / k_t
        sz = -ftz / k_t
    elif spring_only:
        ftx -= c_t * vtx
        fty -= c_t * vty
        ftz -= c_t * vtz
    hist[row, H_SHEAR] = sx
    hist[row, H_SHEAR + 1] = sy
    hist[row, H_SHEAR + 2] = sz

    # --- rolling resistance on the tangential part of the relative rotation
    mrx = 0.0
    mry = 0.0
    mrz = 0.0
    wn = wrx * nx + wry * ny + wrz * nz
    wtx = wrx - wn * nx
    wty = wry - wn * ny
    wtz = wrz - wn * nz
    if rolling_model == ROLLING_CDT:
        wt = math.sqrt(wtx * wtx + wty * wty + wtz * wtz)
        if wt > 0.0:
            s = mu_r * abs_fn * r_eff / wt
            mrx = s * wtx
            mry = s * wty
            mrz = s * wtz
    elif rolling_model == ROLLING_EPSD or rolling_model == ROLLING_EPSD2:
        if rolling_model == ROLLING_EPSD:
            k_r = epsd_rolling_stiffness(k_n_secant, mu_r, r_eff)
        else:
            k_r = k_t * r_eff * r_eff
        rx = hist[row, H_ROLL] + k_r * wtx * dt
        ry = hist[row, H_ROLL + 1] + k_r * wty * dt
        rz = hist[row, H_ROLL + 2] + k_r * wtz * dt
        r_mag = math.sqrt(rx * rx + ry * ry + rz * rz)
        r_max = abs_fn * r_eff * mu_r
        at_limit = r_mag > r_max
        if at_limit:
            f = r_max / r_mag
            rx *= f
            ry *= f
            rz *= f
        hist[row, H_ROLL] = rx
        hist[row, H_ROLL + 1] = ry
        hist[row, H_ROLL + 2] = rz
        mrx = rx
        mry = ry
        mrz = rz
        if rolling_model == ROLLING_EPSD and not at_limit:
            c_r = model[P_ETA_ROLL] * 2.0 * math.sqrt(i_roll * k_r)
            mrx += c_r * wtx
            mry += c_r * wty
            mrz += c_r * wtz

    # --- energy accounting (trapezoid over this step)
    d_delta = delta - delta_old
    w_n = 0.5 * (hist[row, H_FN_OLD] + f_n) * d_delta
    hist[row, H_E_NORMAL] += w_n
    if touch == TOUCH_LOADING:
        if d_delta >= 0.0:
            hist[row, H_E_LOADING] += w_n
        else:
            touch = TOUCH_UNLOADING
    hist[row, H_E_TANGENTIAL] -= 0.5 * dt * ((hist[row, H_FT_OLD] + ftx) * vtx + (hist[row, H_FT_OLD + 1] + fty) * vty
                                             + (hist[row, H_FT_OLD + 2] + ftz) * vtz)
    hist[row, H_E_ROLLING] += 0.5 * dt * ((hist[row, H_MR_OLD] + mrx) * wtx + (hist[row, H_MR_OLD + 1] + mry) * wty
                                          + (hist[row, H_MR_OLD + 2] + mrz) * wtz)
    hist[row, H_FN_OLD] = f_n
    hist[row, H_DELTA_OLD] = delta
    hist[row, H_FT_OLD] = ftx
    hist[row, H_FT_OLD + 1] = fty
    hist[row, H_FT_OLD + 2] = ftz
    hist[row, H_MR_OLD] = mrx
    hist[row, H_MR_OLD + 1] = mry
    hist[row, H_MR_OLD + 2] = mrz
    return f_n, ftx, fty, ftz, mrx, mry, mrz, touch


@njit(cache=True, inline="always")
def contact_separate(hist, row, delta, vtx_dt, vty_dt, vtz_dt, wtx_dt, wty_dt, wtz_dt):
    """Close the energy integrals of a contact that separated during this step (forces fall to 0).

    The last step runs from the old overlap to this step's ``delta`` (<= 0, a gap), the whole drift
    of the step: E_n += 1/2 F_n,old (delta - delta_old); the tangential and rolling works get their
    half of the trapezoid with the final force zero. With velocity Verlet these trapezoids over the
    drifts are the discrete work exactly, up to terms that cancel over a contact that starts and
    ends at zero force.
    """
    hist[row, H_E_NORMAL] += 0.5 * hist[row, H_FN_OLD] * (delta - hist[row, H_DELTA_OLD])
    hist[row, H_E_TANGENTIAL] -= 0.5 * (hist[row, H_FT_OLD] * vtx_dt + hist[row, H_FT_OLD + 1] * vty_dt
                                        + hist[row, H_FT_OLD + 2] * vtz_dt)
    hist[row, H_E_ROLLING] += 0.5 * (hist[row, H_MR_OLD] * wtx_dt + hist[row, H_MR_OLD + 1] * wty_dt
                                     + hist[row, H_MR_OLD + 2] * wtz_dt)


@njit(cache=True, inline="always")
def contact_record_point(hist, row, x, y, z):
    """Keep the contact point at separation (m) in the columns the ended contact no longer needs (H_SHEAR).

    Ended contacts are collected before any neighbour rebuild, so these antisymmetric columns are
    never flipped while they hold the point.
    """
    hist[row, H_SHEAR] = x
    hist[row, H_SHEAR + 1] = y
    hist[row, H_SHEAR + 2] = z
