"""Damage accumulation by repeated sub-critical impacts (continuum damage mechanics).

Tavares & King (2002), Powder Technol. 123; Tavares (2009), Powder Technol. 190; the SAG breakage-energy study eq. 4.
"""

from __future__ import annotations

import numpy as np
from numba import njit, vectorize

from millsim._validation import InputError, require_nonnegative, require_positive


@njit(cache=True, inline="always")
def damage_scalar(impact_energy, fracture_energy, gamma):
    """Damage D after one impact; njit scalar kernel shared by Python and the DEM.

    Solves D = [2 gamma / (2 gamma - 5 D + 5) * r]^(2 gamma / 5), r = E_k / E, on [0, 1].
    D = 1 (breakage) when r >= 1. h(D) = g(D) - D is convex with h(0) > 0 > h(1) for 0 < r < 1,
    so the root in (0, 1) is unique; it is found by Newton steps kept inside a shrinking bracket.
    """
    if impact_energy <= 0.0:
        return 0.0
    r = impact_energy / fracture_energy
    if r >= 1.0:
        return 1.0
    c = 2.0 * gamma / 5.0
    lo = 0.0
    hi = 1.0
    d = (2.0 * gamma * r / (2.0 * gamma + 5.0)) ** c  # small-r solution, a good first guess
    if d >= 1.0:
        d = 0.5
    for _ in range(100):
        denom = 2.0 * gamma - 5.0 * d + 5.0
        g = (2.0 * gamma * r / denom) ** c
        h = g - d
        if h > 0.0:
            lo = d
        else:
            hi = d
        dh = g * c * 5.0 / denom - 1.0
        step_ok = dh != 0.0
        d_new = d - h / dh if step_ok else 0.5 * (lo + hi)
        if not (lo < d_new < hi):
            d_new = 0.5 * (lo + hi)
        if abs(d_new - d) < 1e-15 or hi - lo < 1e-15:
            return d_new
        d = d_new
    return d


@vectorize(["float64(float64, float64, float64)"], cache=True)
def _damage_ufunc(impact_energy, fracture_energy, gamma):
    return damage_scalar(impact_energy, fracture_energy, gamma)


def damage(impact_energy, fracture_energy, gamma):
    """Damage D in [0, 1] caused by an impact of specific energy E_k on a particle of fracture energy E.

    D_n = [2 gamma / (2 gamma - 5 D_n + 5) * E_k,n / E_(n-1)]^(2 gamma / 5); D = 1 at E_k >= E (it breaks).
    Energies in J/kg; gamma (-) is the damage constant (the SAG breakage-energy study Table 1: 3.0).
    Source: Tavares & King (2002); the SAG breakage-energy study eq. 4 (whose extra factor e on E_k is an absorption
    efficiency: pass e * E_k here when it applies).
    """
    require_nonnegative("impact_energy", impact_energy)
    require_positive("fracture_energy", fracture_energy)
    require_positive("gamma", gamma)
    out = _damage_ufunc(np.asarray(impact_energy, float), np.asarray(fracture_energy, float), np.asarray(gamma, float))
    return float(out) if np.ndim(out) == 0 else out


@njit(cache=True, inline="always")
def incremental_damage_scalar(specific_energy, elastic_threshold, breakage_energy):
    """Damage added by one stressing in the incremental model; njit scalar kernel shared by Python and the DEM.

    dD = max(E_k - E_0, 0) / E_b: only the energy above the elastic threshold E_0 damages, and the body breaks
    once the summed damage reaches 1 (linear, Miner-type accumulation). All in J/kg.
    """
    excess = specific_energy - elastic_threshold
    if excess <= 0.0:
        return 0.0
    return excess / breakage_energy


def incremental_damage(specific_energy, elastic_threshold, breakage_energy):
    """Damage dD = max(E_k - E_0, 0) / E_b added by a stressing of specific energy E_k (J/kg).

    E_0 (J/kg): the elastic threshold below which a collision leaves no damage; E_b (J/kg): the energy above the
    threshold that the body absorbs, summed over its collisions, before it breaks (sum dD = 1). Here E_b is the
    body's own fracture energy, drawn from the ore's distribution for its size.
    Source: Cleary & Morrison (2016) and Morrison et al. (2011), the incremental damage of the pilot SAG mill
    study (seed 004); the linear form as summarised in notes/models.md section 3 (the seed's text omits it).
    """
    require_nonnegative("specific_energy", specific_energy)
    require_nonnegative("elastic_threshold", elastic_threshold)
    require_positive("breakage_energy", breakage_energy)
    excess = np.maximum(np.asarray(specific_energy, float) - np.asarray(elastic_threshold, float), 0.0)
    out = excess / np.asarray(breakage_energy, float)
    return float(out) if np.ndim(out) == 0 else out


def weakened_fracture_energy(impact_energy, fracture_energy, gamma):
    """Fracture energy after a sub-critical impact, E_n = E_(n-1) (1 - D_n), J/kg; 0 when it broke."""
    d = damage(impact_energy, fracture_energy, gamma)
    return np.asarray(fracture_energy, float) * (1.0 - np.asarray(d)) if np.ndim(d) else float(fracture_energy) * (1.0 - d)


__all__ = ["damage", "damage_scalar", "incremental_damage", "incremental_damage_scalar", "weakened_fracture_energy",
           "InputError"]
