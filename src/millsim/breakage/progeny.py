"""What a broken particle breaks into: t10, the t_n family, the appearance function and fragment sampling.

Conventions: t10 and t_n are percentages passing d/10 and d/n of the parent size d. Size grids run
from coarse to fine, as mineral processing writes them.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.optimize import least_squares
from scipy.special import betainc

from millsim._validation import InputError, require_nonnegative, require_positive, require_range


def t10_tavares(energy, e50b, a_max, b_prime):
    """t10 = A [1 - exp(-b' E / E50b)], %.

    E: specific impact energy (J/kg); E50b: median fracture energy of the broken particles (J/kg);
    A (%) and b' (-) are material parameters (the SAG breakage-energy study Table 1: 60.4 and 0.051).
    Source: Tavares (2009); the SAG breakage-energy study eq. 5.
    """
    require_nonnegative("energy", energy)
    require_positive("e50b", e50b)
    require_range("A", a_max, 0.0, 100.0, low_open=True)
    require_positive("b_prime", b_prime)
    out = a_max * (1.0 - np.exp(-b_prime * np.asarray(energy, float) / np.asarray(e50b, float)))
    return float(out) if np.ndim(out) == 0 else out


def t10_jk(ecs_kwh_per_t, a_max, b):
    """JK drop-weight form t10 = A [1 - exp(-b Ecs)], %, with Ecs in kWh/t and b in t/kWh.

    Source: Napier-Munn et al. (1996), Mineral Comminution Circuits (JKMRC), ch. 4.
    """
    require_nonnegative("ecs_kwh_per_t", ecs_kwh_per_t)
    require_range("A", a_max, 0.0, 100.0, low_open=True)
    require_positive("b", b)
    out = a_max * (1.0 - np.exp(-b * np.asarray(ecs_kwh_per_t, float)))
    return float(out) if np.ndim(out) == 0 else out


# JK default t_n-t10 family (t_n in % passing d/n at t10 = 0, 10, 30, 50 %), as tabulated in the
# SIMUDEC simulator (fudec/SIMUDEC, Models/T10inter.m) after Narayanan & Whiten (1988).
JK_DEFAULT_TN_TABLE = {
    "t10": (0.0, 10.0, 30.0, 50.0),
    2.0: (0.0, 50.53, 92.49, 96.47),
    4.0: (0.0, 23.33, 61.58, 82.86),
    25.0: (0.0, 4.975, 15.62, 25.88),
    50.0: (0.0, 3.064, 9.412, 14.71),
    75.0: (0.0, 2.325, 6.893, 10.32),
}


@dataclass(frozen=True)
class TabulatedTn:
    """t_n against t10 from a table (the JK method), interpolated by a monotone cubic (PCHIP).

    ``table`` maps "t10" to the t10 grid (%) and each n to the t_n values (%) on that grid.
    """

    table: dict = field(default_factory=lambda: dict(JK_DEFAULT_TN_TABLE))

    def __post_init__(self):
        grid = np.asarray(self.table.get("t10", ()), float)
        if grid.size < 2 or np.any(np.diff(grid) <= 0):
            raise InputError("table['t10'] must hold at least two increasing t10 values (%)")
        for n, values in self.table.items():
            if n == "t10":
                continue
            if len(values) != grid.size:
                raise InputError(f"table[{n!r}] has {len(values)} values; it must have one per t10 ({grid.size})")

    @property
    def sizes_n(self):
        return sorted(float(n) for n in self.table if n != "t10")

    @functools.cached_property
    def _interpolators(self):
        grid = np.asarray(self.table["t10"], float)
        return grid, {float(n): PchipInterpolator(grid, np.asarray(v, float)) for n, v in self.table.items()
                      if n != "t10"}

    def tn(self, t10):
        """{n: t_n (%)} at this t10 (%), clipped to the table's t10 range."""
        grid, curves = self._interpolators
        t = float(np.clip(t10, grid[0], grid[-1]))
        return {n: float(curve(t)) for n, curve in curves.items()}


@functools.cache
def default_tn_model():
    """The JK default t_n family (:class:`TabulatedTn` of :data:`JK_DEFAULT_TN_TABLE`), built once."""
    return TabulatedTn()


@dataclass(frozen=True)
class IncompleteBetaTn:
    """t_n(t10) = 100 I_{t10/100}(alpha_n, beta_n), the incomplete-beta family.

    Source: King (2001), Modeling and Simulation of Mineral Processing Systems, sec. 5.5; used by
    Tavares (2009). ``alpha`` and ``beta`` map n to the fitted parameters.
    """

    alpha: dict
    beta: dict

    def __post_init__(self):
        if set(self.alpha) != set(self.beta) or not self.alpha:
            raise InputError("alpha and beta must name the same, non-empty set of n values")
        for n in self.alpha:
            require_positive(f"alpha[{n}]", self.alpha[n])
            require_positive(f"beta[{n}]", self.beta[n])

    @property
    def sizes_n(self):
        return sorted(float(n) for n in self.alpha)

    def tn(self, t10):
        x = float(np.clip(t10, 0.0, 100.0)) / 100.0
        return {float(n): 100.0 * float(betainc(self.alpha[n], self.beta[n], x)) for n in self.alpha}

    @classmethod
    def fit(cls, t10, tn_by_n):
        """Least-squares fit of (alpha_n, beta_n) to measured t_n (%) against t10 (%), one n at a time."""
        t10 = np.asarray(t10, float)
        alpha, beta = {}, {}
        for n, tn in tn_by_n.items():
            tn = np.asarray(tn, float)
            keep = (t10 > 0) & (t10 < 100)

            def residual(p, tn=tn):
                a, b = np.exp(p)
                return 100.0 * betainc(a, b, t10[keep] / 100.0) - tn[keep]

            sol = least_squares(residual, x0=np.log([1.0, 5.0]))
            alpha[float(n)], beta[float(n)] = (float(v) for v in np.exp(sol.x))
        return cls(alpha, beta)

    @classmethod
    def jk_default(cls):
        """Beta parameters fitted to :data:`JK_DEFAULT_TN_TABLE`."""
        tab = JK_DEFAULT_TN_TABLE
        return cls.fit(tab["t10"], {n: v for n, v in tab.items() if n != "t10"})


def progeny_cumulative(size_ratio, t10, tn_model=None):
    """Cumulative mass fraction (0..1) of progeny passing x, at size ratio x/d, for a given t10 (%).

    Built from the points (1/n, t_n) and (1/10, t10), with 100 % at x = d, interpolated by a
    monotone cubic in (log x/d, log passing); below the finest n a Gaudin-Schuhmann power law
    continues the two finest points (Tavares 2009; King 2001).
    """
    require_range("t10", t10, 0.0, 100.0)
    tn_model = tn_model or default_tn_model()
    ratio = np.asarray(size_ratio, float)
    if np.any(ratio < 0):
        raise InputError("size_ratio must be >= 0")
    out = np.ones_like(ratio)
    if t10 <= 0.0:  # nothing broke off: all mass at the parent size
        out[ratio < 1.0] = 0.0
        return float(out) if out.ndim == 0 else out
    points = {1.0: 100.0, 10.0: float(t10)}
    points.update({n: v for n, v in tn_model.tn(t10).items() if n != 10.0 and n > 1.0})
    n_sorted = np.array(sorted(points, reverse=True))  # finest first
    log_x = np.log(1.0 / n_sorted)
    passing = np.maximum.accumulate(np.array([points[n] for n in n_sorted]))  # guard monotone
    passing = np.clip(passing, 1e-12, 100.0)
    log_p = np.log(passing / 100.0)
    interp = PchipInterpolator(log_x, log_p)
    slope = (log_p[1] - log_p[0]) / (log_x[1] - log_x[0]) if log_p[1] > log_p[0] else 1.0
    below = ratio < 1.0
    r = ratio[below]
    vals = np.zeros_like(r)
    pos = r > 0
    lr = np.log(r[pos])
    inner = lr >= log_x[0]
    v = np.empty_like(lr)
    v[inner] = np.exp(interp(lr[inner]))
    v[~inner] = np.exp(log_p[0] + slope * (lr[~inner] - log_x[0]))
    vals[pos] = v
    out[below] = np.minimum(vals, 1.0)
    return float(out) if out.ndim == 0 else out


def appearance_function(size_edges_mm, t10, tn_model=None):
    """Breakage (appearance) matrix b[i, j]: mass fraction of broken class-j material reporting to class i.

    ``size_edges_mm``: N + 1 decreasing class edges (the last may be 0, a sink); class i spans
    [edges[i+1], edges[i]). Parents of class j have the geometric mean size of their class (the upper
    edge over sqrt(2) when the lower edge is 0). ``t10`` (%) is a scalar or one value per class.
    b is lower triangular (i >= j, b[j, j] = material that stays in its class) and every column
    sums to 1: everything finer than the last edge reports to the last class.
    """
    edges = np.asarray(size_edges_mm, float)
    if edges.ndim != 1 or edges.size < 2:
        raise InputError("size_edges_mm must be a 1-D array of at least two class edges (mm)")
    if np.any(np.diff(edges) >= 0):
        raise InputError("size_edges_mm must be strictly decreasing (coarse to fine)")
    if np.any(edges[:-1] <= 0) or edges[-1] < 0:
        raise InputError("size_edges_mm must be positive (the last edge may be 0)")
    n = edges.size - 1
    t10s = np.broadcast_to(np.asarray(t10, float), (n,))
    upper, lower = edges[:-1], edges[1:]
    parent = np.where(lower > 0, np.sqrt(upper * np.maximum(lower, 1e-300)), upper / math.sqrt(2.0))
    b = np.zeros((n, n))
    # columns that share a t10 share one progeny curve: evaluate it once at all their size ratios
    for t10_value in np.unique(t10s):
        cols = np.nonzero(t10s == t10_value)[0]
        ratios = np.concatenate([lower[j:] / parent[j] for j in cols])
        passing = progeny_cumulative(ratios, float(t10_value), tn_model)
        start = 0
        for j in cols:
            # cumulative passing at the lower edges of classes j..n-1, then 0 (the sink's bottom)
            cum = np.empty(n - j + 1)
            cum[0] = 1.0
            cum[1:] = passing[start:start + n - j]
            cum[-1] = 0.0
            start += n - j
            b[j:, j] = cum[:-1] - cum[1:]
    return b


def sample_fragments(parent_mass_kg, parent_size_m, t10, density_kg_m3, min_fragment_size_m,
                     rng=None, tn_model=None, classes_per_octave=2):
    """Split one parent particle into spherical fragments whose masses add up to the parent's exactly.

    The progeny distribution of :func:`progeny_cumulative` is cut into classes (``classes_per_octave``
    per factor of 2 in size) from the parent size down to ``min_fragment_size_m``, taken coarse to fine. Each
    class is offered its share of the mass still unassigned (the distribution of the classes left, rescaled to
    what the coarser classes left over). A class offered at least one fragment of its mean size shares that mass
    equally among a whole number of fragments (stochastic rounding of mass over the mass of a class-mean
    particle, every fragment within the class). A lighter class makes one fragment of its mean size with the
    probability of its mass over that fragment's. The rescaling is linear in what is left, so over many parents
    every class, the coarse tail included, holds on average the mass the distribution gives it. What is left
    below the minimum size goes to the fines. Returns (fragment_masses_kg, fragment_sizes_m, fines_mass_kg),
    with sum(fragments) + fines == parent mass to round-off.
    """
    require_positive("parent_mass_kg", parent_mass_kg)
    require_positive("parent_size_m", parent_size_m)
    require_positive("density_kg_m3", density_kg_m3)
    require_positive("min_fragment_size_m", min_fragment_size_m)
    rng = np.random.default_rng(rng)
    if min_fragment_size_m >= parent_size_m:
        return np.zeros(0), np.zeros(0), float(parent_mass_kg)
    n_cls = max(1, int(math.ceil(classes_per_octave * math.log2(parent_size_m / min_fragment_size_m))))
    edges = parent_size_m * 2.0 ** (-np.arange(n_cls + 1) / classes_per_octave)
    edges[-1] = min_fragment_size_m
    cum = progeny_cumulative(edges / parent_size_m, float(t10), tn_model)
    cum[0] = 1.0
    share = np.append(cum[:-1] - cum[1:], cum[-1])  # the classes, then the fines
    left_share = np.cumsum(share[::-1])[::-1]  # share of this class and all finer ones
    masses, sizes = [], []
    left = float(parent_mass_kg)  # not yet given to a fragment
    for k in range(n_cls):
        if left <= 0.0 or left_share[k] <= 0.0:
            break
        m_class = left * share[k] / left_share[k]
        d_mean = math.sqrt(edges[k] * edges[k + 1])
        m_one = density_kg_m3 * math.pi * d_mean**3 / 6.0
        if m_class < m_one:  # the coarse tail: one fragment of the class's mean size, now and then
            if rng.random() < m_class / m_one and m_one <= left:
                masses.append(m_one)
                sizes.append(d_mean)
                left -= m_one
            continue
        expected = m_class / m_one
        count = int(math.floor(expected))
        if rng.random() < expected - count:
            count += 1
        # every fragment within its class: none lighter than the lower edge (so none falls below the minimum
        # size), none heavier than the upper edge
        m_lower = density_kg_m3 * math.pi * edges[k + 1] ** 3 / 6.0
        m_upper = density_kg_m3 * math.pi * edges[k] ** 3 / 6.0
        count = min(max(count, 1, int(math.ceil(m_class / m_upper))), int(math.floor(m_class / m_lower)))
        m_each = m_class / count
        masses.extend([m_each] * count)
        sizes.extend([(6.0 * m_each / (math.pi * density_kg_m3)) ** (1.0 / 3.0)] * count)
        left -= m_class
    masses = np.asarray(masses, float)
    fines = float(parent_mass_kg - masses.sum())
    if fines < 0.0:  # round-off only; never hand out more than the parent had
        masses *= parent_mass_kg / masses.sum()
        fines = 0.0
    return masses, np.asarray(sizes, float), fines
