"""Surface breakage (abrasion): mass lost from a particle's surface under the energy it takes.

Three conventions are offered:

- a mechanistic rate, mass loss proportional to the tangential energy the particle dissipates,
  m_lost = k_a E_shear (k_a in kg/J), as used with DEM shear energy spectra (Tavares & Carvalho 2009;
  Carvalho & Tavares 2013 relate the abrasion rate to the tangential energy);
- the superficial breakage rate R of Yahyaei, Weerasekara & Powell (2015), measured in pilot mills: the
  share of a rock's mass worn off per unit of energy given to its surface, R in 1/(kWh/m2) (2 to 16 for
  two ores in 0.8-1.8 m mills), which wears a coarse rock faster per joule than a fine one
  (:func:`superficial_abrasion_rate`);
- the JK tumbling parameter t_a = t10 / 10, where t10 is the % passing one tenth of the initial size
  after the standard 10 min tumbling of -55+38 mm particles (Napier-Munn et al. 1996, sec. 4.3.4).

In all three, the JK convention places the abraded material below one tenth of the parent size; here it
is spread over that range by a Gaudin-Schuhmann distribution P(x) = (x / (d/10))^m (m = 1 by default).
The worn parent itself shrinks: in a size-class model it leaves its class across the lower edge
(:func:`abrasion_shrinkage_rate`; notes/models.md 2.4, the moving boundary).
"""

from __future__ import annotations

import numpy as np

from millsim._validation import InputError, require_nonnegative, require_positive, require_range

ABRASION_PRODUCT_RATIO = 0.1  # JK: abrasion products report below d/10


def abrasion_mass_loss(shear_energy_j, abrasion_rate_kg_per_j, particle_mass_kg=None):
    """Mass abraded (kg) by a tangential (shear) energy E_shear (J): m = k_a E_shear, capped at the particle mass."""
    require_nonnegative("shear_energy_j", shear_energy_j)
    require_nonnegative("abrasion_rate_kg_per_j", abrasion_rate_kg_per_j)
    loss = np.asarray(shear_energy_j, float) * abrasion_rate_kg_per_j
    if particle_mass_kg is not None:
        require_positive("particle_mass_kg", particle_mass_kg)
        loss = np.minimum(loss, particle_mass_kg)
    return float(loss) if np.ndim(loss) == 0 else loss


def abrasion_shrinkage_rate(abrasion_rate_per_s, upper_mm, lower_mm):
    """Share of a size class's mass per second that wears below the class's lower edge, 1/s.

    A rock losing mass at the relative rate a (1/s) moves down in s = ln m at the speed a; with its
    class's mass spread evenly in s (the first-order upwind cell of the moving boundary), the mass that
    crosses the lower edge per second is a W / Delta_s, Delta_s = ln(m_upper / m_lower) = 3 ln(x_upper /
    x_lower). So the parents leave the class at the rate a / (3 ln(x_upper / x_lower)): a / 1.04 for
    sqrt(2) classes. The mass-weighted mean ln m of the parents then falls at exactly a, as for one
    rock. Source: the shrinking-parent term of notes/models.md 2.4 (the parent stays in its class until
    its size drops below the lower bound), written as the population balance's transport in ln m.
    """
    require_nonnegative("abrasion_rate_per_s", abrasion_rate_per_s)
    if not (0.0 < lower_mm < upper_mm and np.isfinite(upper_mm)):
        raise InputError(f"size class {upper_mm!r} to {lower_mm!r} mm is invalid: need 0 < lower < upper (mm)")
    return float(abrasion_rate_per_s) / (3.0 * np.log(upper_mm / lower_mm))


KWH = 3.6e6  # J


def superficial_abrasion_rate(superficial_rate_m2_per_kwh, specific_power_w_per_kg, size_m, density_kg_m3):
    """Share of a rock's mass worn off per second, 1/s, at the superficial breakage rate R.

    Yahyaei, Weerasekara & Powell (2015) define R as the fractional mass loss per surface-specific energy
    E_ss (energy per surface area, kWh/m2): dm / m = R dE_ss. For a sphere of diameter d taking the power
    P per kilogram, dE_ss / dt = P m / (pi d^2) and m / (pi d^2) = rho d / 6, so

        a = R P rho d / (6 * 3.6e6 J/kWh),

    the mass worn off per joule, k_a = R rho d / (6 * 3.6e6), growing with the rock's size. R in m2/kWh
    (= 1/(kWh/m2)), P in W/kg, d in m, rho in kg/m3.
    """
    require_nonnegative("superficial_rate_m2_per_kwh", superficial_rate_m2_per_kwh)
    require_nonnegative("specific_power_w_per_kg", specific_power_w_per_kg)
    require_positive("size_m", size_m)
    require_positive("density_kg_m3", density_kg_m3)
    return (superficial_rate_m2_per_kwh / KWH * np.asarray(specific_power_w_per_kg, float) * density_kg_m3
            * np.asarray(size_m, float) / 6.0)


def ta_from_tumbling_t10(t10_percent):
    """JK abrasion parameter t_a = t10/10 from the tumbling test's t10 (%). Source: Napier-Munn et al. (1996)."""
    require_range("t10_percent", t10_percent, 0.0, 100.0)
    return float(t10_percent) / 10.0


def abrasion_appearance(size_edges_mm, parent_class, gaudin_schuhmann_slope=1.0):
    """Where abraded material from class ``parent_class`` reports, as mass fractions per class (sum 1).

    Parent size: geometric mean of its class. The product lies below d/10 with cumulative passing
    (x / (d/10))^m; everything finer than the last edge reports to the last class.
    """
    edges = np.asarray(size_edges_mm, float)
    if edges.ndim != 1 or edges.size < 2 or np.any(np.diff(edges) >= 0):
        raise InputError("size_edges_mm must be a strictly decreasing 1-D array of class edges (mm)")
    n = edges.size - 1
    if not 0 <= int(parent_class) < n:
        raise InputError(f"parent_class = {parent_class!r} is invalid: it must lie in [0, {n - 1}]")
    require_positive("gaudin_schuhmann_slope", gaudin_schuhmann_slope)
    j = int(parent_class)
    lower = edges[j + 1]
    parent = np.sqrt(edges[j] * lower) if lower > 0 else edges[j] / np.sqrt(2.0)
    top = ABRASION_PRODUCT_RATIO * parent
    cum = np.clip(edges / top, 0.0, 1.0) ** gaudin_schuhmann_slope
    cum[: j + 1] = np.maximum(cum[: j + 1], 1.0)
    cum[-1] = 0.0
    frac = cum[:-1] - cum[1:]
    frac[:j] = 0.0
    return frac
