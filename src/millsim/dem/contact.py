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
    L_DAMPING,
    L_DELTA,
    L_F_N,
    L_F_T,
    L_FRICTION,
    L_G_EFF,
    L_I_ROLL,
    L_K_FIXED,
    L_M_EFF,
    L_M_R,
    L_NORMAL,
    L_R_EFF,
    L_RESTITUTION,
    L_ROLLING_FRICTION,
    L_V_REL,
    L_W_REL,
    L_Y_EFF,
    LANES,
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
def contact_to_lanes(lanes, lane_touch, k, hist, row, touch, delta, nx, ny, nz, vrx, vry, vrz, wrx, wry, wrz, m_eff,
                     r_eff, i_roll, y_eff, g_eff, gamma_d, rest, mu, mu_r, k_fixed):
    """Put one touching contact into lane ``k`` of a block (layout.L_*): its history row ``hist[row]``, its state
    ``touch`` and its inputs.

    n points from body j (or the wall) to body i; v_r is the velocity of i's surface relative to j's at the
    contact point; w_r = omega_i - omega_j. ``delta`` > 0. A new contact's row is read too, and not used.
    """
    for c in range(N_HIST):
        lanes[c * LANES + k] = hist[row, c]
    lane_touch[k] = touch
    lanes[L_DELTA * LANES + k] = delta
    lanes[L_NORMAL * LANES + k] = nx
    lanes[(L_NORMAL + 1) * LANES + k] = ny
    lanes[(L_NORMAL + 2) * LANES + k] = nz
    lanes[L_V_REL * LANES + k] = vrx
    lanes[(L_V_REL + 1) * LANES + k] = vry
    lanes[(L_V_REL + 2) * LANES + k] = vrz
    lanes[L_W_REL * LANES + k] = wrx
    lanes[(L_W_REL + 1) * LANES + k] = wry
    lanes[(L_W_REL + 2) * LANES + k] = wrz
    lanes[L_M_EFF * LANES + k] = m_eff
    lanes[L_R_EFF * LANES + k] = r_eff
    lanes[L_I_ROLL * LANES + k] = i_roll
    lanes[L_Y_EFF * LANES + k] = y_eff
    lanes[L_G_EFF * LANES + k] = g_eff
    lanes[L_DAMPING * LANES + k] = gamma_d
    lanes[L_RESTITUTION * LANES + k] = rest
    lanes[L_FRICTION * LANES + k] = mu
    lanes[L_ROLLING_FRICTION * LANES + k] = mu_r
    lanes[L_K_FIXED * LANES + k] = k_fixed


@njit(cache=True, inline="always")
def lanes_to_history(lanes, lane_touch, k, hist, row, touch):
    """Write lane ``k``'s updated history back to row ``hist[row]`` and its state to ``touch[row]``; returns the
    forces (F_n, F_t (3), M_r (3))."""
    for c in range(N_HIST):
        hist[row, c] = lanes[c * LANES + k]
    touch[row] = lane_touch[k]
    return (lanes[L_F_N * LANES + k], lanes[L_F_T * LANES + k], lanes[(L_F_T + 1) * LANES + k],
            lanes[(L_F_T + 2) * LANES + k], lanes[L_M_R * LANES + k], lanes[(L_M_R + 1) * LANES + k],
            lanes[(L_M_R + 2) * LANES + k])


@njit(cache=True, inline="always")
def contact_update_lanes(lanes, lane_touch, n, law, model, dt, time):
    """Advance the touching contacts in lanes 0..n-1 of a block by one step: history, state and forces.

    Each lane holds what :func:`contact_to_lanes` put there; the law writes the updated history, the state and the
    forces into the same lane (F_n, F_t, M_r: the force on i is F_n n + F_t, the torques are -R_i n x F_t - M_r on
    i and -R_j n x F_t + M_r on j). ``law``: the LawChoice the kernel is compiled for (its branches here are
    constants); ``model``: the laws' parameters (layout.P_*). The law is written without branches, as selections,
    so that the compiler evaluates several contacts at once in the lanes of a vector register.
    """
    for k in range(n):
        touch = lane_touch[k]
        first = touch == TOUCH_NONE
        delta = lanes[L_DELTA * LANES + k]
        nx = lanes[L_NORMAL * LANES + k]
        ny = lanes[(L_NORMAL + 1) * LANES + k]
        nz = lanes[(L_NORMAL + 2) * LANES + k]
        vrx = lanes[L_V_REL * LANES + k]
        vry = lanes[(L_V_REL + 1) * LANES + k]
        vrz = lanes[(L_V_REL + 2) * LANES + k]
        wrx = lanes[L_W_REL * LANES + k]
        wry = lanes[(L_W_REL + 1) * LANES + k]
        wrz = lanes[(L_W_REL + 2) * LANES + k]
        m_eff = lanes[L_M_EFF * LANES + k]
        r_eff = lanes[L_R_EFF * LANES + k]
        gamma_d = lanes[L_DAMPING * LANES + k]
        mu = lanes[L_FRICTION * LANES + k]
        mu_r = lanes[L_ROLLING_FRICTION * LANES + k]
        v_n = vrx * nx + vry * ny + vrz * nz
        delta_dot = -v_n
        # a contact's first step starts from an empty history; the overlap before it (negative: a gap) is the one
        # before this step's drift, which moved the bodies at the velocity given here: the first step's work then
        # spans the whole drift, as the integrator's does (counting from overlap 0 missed 6 % of a Hertz impact's
        # loss at 0.2 of the Rayleigh time)
        v_impact = delta_dot if first else lanes[H_V_IMPACT * LANES + k]
        t_start = time if first else lanes[H_T_START * LANES + k]
        delta_old = delta - delta_dot * dt if first else lanes[H_DELTA_OLD * LANES + k]
        delta_max = 0.0 if first else lanes[H_DELTA_MAX * LANES + k]
        fn_old = 0.0 if first else lanes[H_FN_OLD * LANES + k]
        touch = TOUCH_LOADING if first else touch

        # --- normal force and stiffnesses
        if law.normal == NORMAL_HERTZ:
            f_n, _, k_n_secant = hertz_normal_force(delta, delta_dot, lanes[L_Y_EFF * LANES + k], r_eff, m_eff,
                                                    gamma_d)
            k_t = hertz_tangential_stiffness(delta, lanes[L_G_EFF * LANES + k], r_eff)
            c_t = hertz_tangential_damping(k_t, m_eff, gamma_d)
        else:
            k_fixed = lanes[L_K_FIXED * LANES + k]
            k_lin = k_fixed if k_fixed > 0.0 else hooke_stiffness_from_velocity(lanes[L_Y_EFF * LANES + k], r_eff,
                                                                                 m_eff, model[P_V_CHAR])
            k_n_secant = k_lin
            k_t = model[P_KT_RATIO] * k_lin
            c_t = linear_damping_coefficient(k_t, m_eff, gamma_d)
            if law.normal == NORMAL_HYSTERETIC:
                f_n = hysteretic_normal_force(delta, delta_max, k_lin, lanes[L_RESTITUTION * LANES + k])
            else:
                f_n = linear_normal_force(delta, delta_dot, k_lin, m_eff, gamma_d)
        if law.limit_force:
            f_n = 0.0 if f_n < 0.0 else f_n
        delta_max = delta if delta > delta_max else delta_max
        abs_fn = abs(f_n)

        # --- tangential spring with history, capped by Coulomb friction (LIGGGHTS tangential history)
        vtx = vrx - v_n * nx
        vty = vry - v_n * ny
        vtz = vrz - v_n * nz
        sx = (0.0 if first else lanes[H_SHEAR * LANES + k]) + vtx * dt
        sy = (0.0 if first else lanes[(H_SHEAR + 1) * LANES + k]) + vty * dt
        sz = (0.0 if first else lanes[(H_SHEAR + 2) * LANES + k]) + vtz * dt
        sn = sx * nx + sy * ny + sz * nz
        sx -= sn * nx
        sy -= sn * ny
        sz -= sn * nz
        # Coulomb limit |F_t| <= mu |F_n|. Default: the cap acts on spring plus dashpot and a sliding spring holds
        # the whole capped force (LAMMPS instead leaves the spring the capped force less the dashpot part, which
        # turns the spring against the sliding when the dashpot alone exceeds the cap early in an impact:
        # gross-sliding impacts then lose 10 % of their tangential impulse). LIGGGHTS 3.8
        # (tangential_model_history.h) caps the spring alone and adds the dashpot only while sticking, which lets
        # F_t exceed mu F_n.
        ft_max = mu * abs_fn
        dash = 0.0 if law.spring_cap else c_t  # the dashpot inside the capped force, or added while sticking
        ftx = -k_t * sx - dash * vtx
        fty = -k_t * sy - dash * vty
        ftz = -k_t * sz - dash * vtz
        ft_mag = math.sqrt(ftx * ftx + fty * fty + ftz * ftz)
        sliding = ft_mag > ft_max
        ratio = ft_max / ft_mag
        if law.spring_cap:
            stick_x, stick_y, stick_z = ftx - c_t * vtx, fty - c_t * vty, ftz - c_t * vtz
        else:
            stick_x, stick_y, stick_z = ftx, fty, ftz
        ftx = ftx * ratio if sliding else stick_x
        fty = fty * ratio if sliding else stick_y
        ftz = ftz * ratio if sliding else stick_z
        # sliding: the spring holds the limiting force
        sx = -ftx / k_t if sliding else sx
        sy = -fty / k_t if sliding else sy
        sz = -ftz / k_t if sliding else sz

        # --- rolling resistance on the tangential part of the relative rotation
        mrx = 0.0
        mry = 0.0
        mrz = 0.0
        rx = 0.0 if first else lanes[H_ROLL * LANES + k]
        ry = 0.0 if first else lanes[(H_ROLL + 1) * LANES + k]
        rz = 0.0 if first else lanes[(H_ROLL + 2) * LANES + k]
        wn = wrx * nx + wry * ny + wrz * nz
        wtx = wrx - wn * nx
        wty = wry - wn * ny
        wtz = wrz - wn * nz
        if law.rolling == ROLLING_CDT:
            wt = math.sqrt(wtx * wtx + wty * wty + wtz * wtz)
            s = mu_r * abs_fn * r_eff / wt if wt > 0.0 else 0.0
            mrx = s * wtx
            mry = s * wty
            mrz = s * wtz
        elif law.rolling == ROLLING_EPSD or law.rolling == ROLLING_EPSD2:
            if law.rolling == ROLLING_EPSD:
                k_r = epsd_rolling_stiffness(k_n_secant, mu_r, r_eff)
            else:
                k_r = k_t * r_eff * r_eff
            rx += k_r * wtx * dt
            ry += k_r * wty * dt
            rz += k_r * wtz * dt
            r_mag = math.sqrt(rx * rx + ry * ry + rz * rz)
            r_max = abs_fn * r_eff * mu_r
            at_limit = r_mag > r_max
            f = r_max / r_mag
            rx = rx * f if at_limit else rx
            ry = ry * f if at_limit else ry
            rz = rz * f if at_limit else rz
            mrx = rx
            mry = ry
            mrz = rz
            if law.rolling == ROLLING_EPSD:
                c_r = model[P_ETA_ROLL] * 2.0 * math.sqrt(lanes[L_I_ROLL * LANES + k] * k_r)
                mrx = rx if at_limit else rx + c_r * wtx
                mry = ry if at_limit else ry + c_r * wty
                mrz = rz if at_limit else rz + c_r * wtz

        # --- energy accounting (trapezoid over this step)
        d_delta = delta - delta_old
        w_n = 0.5 * (fn_old + f_n) * d_delta
        e_normal = (0.0 if first else lanes[H_E_NORMAL * LANES + k]) + w_n
        e_loading = 0.0 if first else lanes[H_E_LOADING * LANES + k]
        loading = touch == TOUCH_LOADING
        e_loading = e_loading + w_n if loading and d_delta >= 0.0 else e_loading
        touch = TOUCH_UNLOADING if loading and d_delta < 0.0 else touch
        ft_old_x = 0.0 if first else lanes[H_FT_OLD * LANES + k]
        ft_old_y = 0.0 if first else lanes[(H_FT_OLD + 1) * LANES + k]
        ft_old_z = 0.0 if first else lanes[(H_FT_OLD + 2) * LANES + k]
        mr_old_x = 0.0 if first else lanes[H_MR_OLD * LANES + k]
        mr_old_y = 0.0 if first else lanes[(H_MR_OLD + 1) * LANES + k]
        mr_old_z = 0.0 if first else lanes[(H_MR_OLD + 2) * LANES + k]
        e_tangential = (0.0 if first else lanes[H_E_TANGENTIAL * LANES + k]) - 0.5 * dt * (
            (ft_old_x + ftx) * vtx + (ft_old_y + fty) * vty + (ft_old_z + ftz) * vtz)
        e_rolling = (0.0 if first else lanes[H_E_ROLLING * LANES + k]) + 0.5 * dt * (
            (mr_old_x + mrx) * wtx + (mr_old_y + mry) * wty + (mr_old_z + mrz) * wtz)

        lane_touch[k] = touch
        lanes[H_SHEAR * LANES + k] = sx
        lanes[(H_SHEAR + 1) * LANES + k] = sy
        lanes[(H_SHEAR + 2) * LANES + k] = sz
        lanes[H_ROLL * LANES + k] = rx
        lanes[(H_ROLL + 1) * LANES + k] = ry
        lanes[(H_ROLL + 2) * LANES + k] = rz
        lanes[H_FT_OLD * LANES + k] = ftx
        lanes[(H_FT_OLD + 1) * LANES + k] = fty
        lanes[(H_FT_OLD + 2) * LANES + k] = ftz
        lanes[H_MR_OLD * LANES + k] = mrx
        lanes[(H_MR_OLD + 1) * LANES + k] = mry
        lanes[(H_MR_OLD + 2) * LANES + k] = mrz
        lanes[H_FN_OLD * LANES + k] = f_n
        lanes[H_DELTA_OLD * LANES + k] = delta
        lanes[H_DELTA_MAX * LANES + k] = delta_max
        lanes[H_E_NORMAL * LANES + k] = e_normal
        lanes[H_E_TANGENTIAL * LANES + k] = e_tangential
        lanes[H_E_ROLLING * LANES + k] = e_rolling
        lanes[H_E_LOADING * LANES + k] = e_loading
        lanes[H_V_IMPACT * LANES + k] = v_impact
        lanes[H_T_START * LANES + k] = t_start
        lanes[L_F_N * LANES + k] = f_n
        lanes[L_F_T * LANES + k] = ftx
        lanes[(L_F_T + 1) * LANES + k] = fty
        lanes[(L_F_T + 2) * LANES + k] = ftz
        lanes[L_M_R * LANES + k] = mrx
        lanes[(L_M_R + 1) * LANES + k] = mry
        lanes[(L_M_R + 2) * LANES + k] = mrz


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
