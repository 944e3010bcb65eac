"""Fitting breakage parameters to laboratory tests, with parameter uncertainties.

- :func:`fit_fracture_energy` -- E_inf, d0, phi, sigma of the Tavares model by maximum likelihood, from
  individual particle fracture energies (impact load cell or incremental drop tests) or from
  broken / unbroken outcomes at known energies (single drop-weight impacts);
- :func:`fit_t10_tavares` -- A and b' from t10 against E/E50b;
- :func:`fit_t10_jk` -- the JK A, b (and A x b) from t10 against Ecs;
- :func:`fit_ta` -- the JK t_a from tumbling-test t10 values.

Standard errors come from the inverse Hessian of the negative log-likelihood (maximum likelihood) or
from the Jacobian at the least-squares optimum (sum of squares), the usual asymptotic estimates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares, minimize
from scipy.special import ndtr

from millsim._validation import InputError, require_positive
from millsim.breakage.fracture_energy import FractureEnergyDistribution, fracture_energy_median


@dataclass(frozen=True)
class FitResult:
    """Fitted parameters with their standard errors (same keys), and the fit's objective value."""

    params: dict
    stderr: dict
    objective: float
    n_observations: int

    def __getitem__(self, key):
        return self.params[key]


def _numerical_hessian(fun, x, rel_step=1e-4):
    x = np.asarray(x, float)
    n = x.size
    h = rel_step * np.maximum(np.abs(x), 1.0)
    hess = np.empty((n, n))
    for i in range(n):
        for j in range(i, n):
            ei = np.zeros(n)
            ej = np.zeros(n)
            ei[i] = h[i]
            ej[j] = h[j]
            val = (fun(x + ei + ej) - fun(x + ei - ej) - fun(x - ei + ej) + fun(x - ei - ej)) / (4 * h[i] * h[j])
            hess[i, j] = hess[j, i] = val
    return hess


def _check_sizes(sizes_mm):
    sizes = np.asarray(sizes_mm, float)
    require_positive("size_mm", sizes)
    if np.unique(sizes).size < 2:
        raise InputError(
            f"the data hold {np.unique(sizes).size} particle size(s); fitting E_inf, d0 and phi needs at least two sizes"
        )
    return sizes


def fit_fracture_energy(size_mm, energy, broken=None, x0=None):
    """Maximum-likelihood fit of the Tavares fracture-energy model (Emax infinite) to lab data.

    size_mm: particle size of each test (mm). energy: specific energy of each test (J/kg).
    broken: None when ``energy`` holds each particle's measured fracture energy (ILC, incremental
    drops); otherwise a boolean per test, True when the particle broke at that energy (drop weight).
    The model is ln E ~ Normal(ln E50(d), sigma), E50(d) = E_inf [1 + (d0/d)^phi].
    Returns a :class:`FitResult` with keys e_inf, d0_mm, phi, sigma (and ``.distribution``).
    """
    sizes = _check_sizes(size_mm)
    energies = np.asarray(energy, float)
    if energies.shape != sizes.shape:
        raise InputError(f"energy has shape {energies.shape}; it must match size_mm {sizes.shape}")
    require_positive("energy", energies)
    outcome = None
    if broken is not None:
        outcome = np.asarray(broken, bool)
        if outcome.shape != sizes.shape:
            raise InputError(f"broken has shape {outcome.shape}; it must match size_mm {sizes.shape}")
        if not outcome.any():
            raise InputError("no particle broke in the drop-weight data: the fracture energy cannot be fitted")
        if outcome.all():
            raise InputError("every particle broke in the drop-weight data: the lower tail cannot be fitted; add lower energies")

    log_e = np.log(energies)

    def unpack(p):
        return np.exp(p)  # e_inf, d0, phi, sigma all positive

    def nll(p):
        e_inf, d0, phi, sigma = unpack(p)
        mu = np.log(e_inf * (1.0 + (d0 / sizes) ** phi))
        z = (log_e - mu) / sigma
        if outcome is None:
            return float(np.sum(0.5 * z**2 + np.log(sigma) + 0.5 * math.log(2 * math.pi) + log_e))
        prob = np.clip(ndtr(z), 1e-300, 1 - 1e-16)
        return float(-np.sum(np.where(outcome, np.log(prob), np.log1p(-prob))))

    if x0 is None:
        med_large = float(np.exp(np.median(log_e[sizes >= np.median(sizes)])))
        x0 = [0.7 * med_large, 0.5 * float(np.min(sizes)), 1.0, 0.5]
    best = None
    for start_d0 in (x0[1], 0.1 * x0[1], 10.0 * x0[1]):
        start = np.log([x0[0], start_d0, x0[2], x0[3]])
        sol = minimize(nll, start, method="Nelder-Mead", options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": 20000, "maxfev": 40000})
        sol = minimize(nll, sol.x, method="BFGS")
        if best is None or sol.fun < best.fun:
            best = sol
    names = ("e_inf", "d0_mm", "phi", "sigma")
    values = unpack(best.x)
    stderr = _log_param_stderr(nll, best.x, values)
    result = FitResult(dict(zip(names, map(float, values))), dict(zip(names, stderr)), float(best.fun), sizes.size)
    object.__setattr__(result, "distribution", FractureEnergyDistribution(*map(float, values)))
    return result


def _log_param_stderr(nll, p_log, values):
    """Standard errors of exp(p) from the Hessian in log-parameters (delta method)."""
    hess = _numerical_hessian(nll, p_log)
    try:
        cov_log = np.linalg.inv(hess)
        var = np.diag(cov_log)
        se = np.where(var > 0, np.sqrt(np.abs(var)) * values, np.nan)
    except np.linalg.LinAlgError:
        se = np.full(len(values), np.nan)
    return [float(s) for s in se]


def _least_squares_fit(residual, x0, names, n_obs):
    sol = least_squares(residual, x0)
    dof = max(n_obs - len(x0), 1)
    s2 = 2.0 * sol.cost / dof
    try:
        cov = np.linalg.inv(sol.jac.T @ sol.jac) * s2
        se = np.sqrt(np.abs(np.diag(cov)))
    except np.linalg.LinAlgError:
        cov = np.full((len(x0), len(x0)), np.nan)
        se = np.full(len(x0), np.nan)
    return sol, cov, se


def fit_t10_tavares(energy_ratio, t10_percent):
    """Least-squares A, b' of t10 = A [1 - exp(-b' E/E50b)] from t10 (%) against E/E50b (-)."""
    x = np.asarray(energy_ratio, float)
    y = np.asarray(t10_percent, float)
    if x.shape != y.shape or x.size < 2:
        raise InputError("energy_ratio and t10_percent must be arrays of the same length, at least 2")
    require_positive("energy_ratio", x)

    def residual(p):
        return p[0] * (1.0 - np.exp(-p[1] * x)) - y

    sol, _, se = _least_squares_fit(residual, [max(y.max() * 1.2, 1.0), 0.05], ("A", "b_prime"), x.size)
    a, b = sol.x
    if not 0 < a <= 100:
        raise InputError(f"the fitted A = {a:.3g} % lies outside (0, 100]: the t10 data do not constrain it")
    return FitResult({"A": float(a), "b_prime": float(b)}, {"A": float(se[0]), "b_prime": float(se[1])}, float(sol.cost), x.size)


def fit_t10_jk(ecs_kwh_per_t, t10_percent):
    """Least-squares JK A, b of t10 = A [1 - exp(-b Ecs)], plus A x b with its delta-method error."""
    x = np.asarray(ecs_kwh_per_t, float)
    y = np.asarray(t10_percent, float)
    if x.shape != y.shape or x.size < 2:
        raise InputError("ecs_kwh_per_t and t10_percent must be arrays of the same length, at least 2")
    require_positive("ecs_kwh_per_t", x)

    def residual(p):
        return p[0] * (1.0 - np.exp(-p[1] * x)) - y

    sol, cov, se = _least_squares_fit(residual, [max(y.max() * 1.2, 1.0), 1.0], ("A", "b"), x.size)
    a, b = sol.x
    grad = np.array([b, a])
    se_ab = float(np.sqrt(abs(grad @ cov @ grad)))
    return FitResult({"A": float(a), "b": float(b), "Axb": float(a * b)},
                     {"A": float(se[0]), "b": float(se[1]), "Axb": se_ab}, float(sol.cost), x.size)


def fit_ta(tumbling_t10_percent):
    """JK t_a = mean(t10)/10 of repeated tumbling tests, with its standard error."""
    t = np.asarray(tumbling_t10_percent, float)
    if t.size < 1 or np.any((t < 0) | (t > 100)):
        raise InputError("tumbling_t10_percent must hold values in [0, 100]")
    se = float(t.std(ddof=1) / math.sqrt(t.size) / 10.0) if t.size > 1 else math.nan
    return FitResult({"ta": float(t.mean() / 10.0)}, {"ta": se}, 0.0, t.size)


def e50_by_size(size_mm, energy, broken=None):
    """Per-size maximum-likelihood median and sigma, for plots (E50 against size, Tavares & Carvalho Figure 7)."""
    sizes = np.asarray(size_mm, float)
    energies = np.asarray(energy, float)
    out = {}
    for d in np.unique(sizes):
        sel = sizes == d
        le = np.log(energies[sel])
        if broken is None:
            out[float(d)] = (float(np.exp(le.mean())), float(le.std(ddof=1)) if sel.sum() > 1 else math.nan)
        else:
            b = np.asarray(broken, bool)[sel]

            def nll(p, le=le, b=b):
                prob = np.clip(ndtr((le - p[0]) / math.exp(p[1])), 1e-300, 1 - 1e-16)
                return -np.sum(np.where(b, np.log(prob), np.log1p(-prob)))

            sol = minimize(nll, [le.mean(), math.log(0.5)], method="Nelder-Mead")
            out[float(d)] = (float(np.exp(sol.x[0])), float(np.exp(sol.x[1])))
    return out


__all__ = ["FitResult", "fit_fracture_energy", "fit_t10_tavares", "fit_t10_jk", "fit_ta", "e50_by_size",
           "fracture_energy_median"]
