"""Distribution of particle fracture energies: the upper-truncated lognormal of Tavares & King (1998).

All energies are mass-specific, in J/kg. Sizes are in mm, as in the papers' parameter tables.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import erf, erfinv

from millsim._validation import InputError, require_positive


def fracture_energy_median(size_mm, e_inf, d0_mm, phi):
    """Median specific fracture energy E50(d) = E_inf [1 + (d0/d)^phi], J/kg.

    Source: Tavares (2007, Handbook of Powder Technology 12); Tavares & Carvalho (2009);
    the SAG breakage-energy study Table 1 (E_inf = 44.9 J/kg, d0 = 4.3 mm, phi = 1.28).
    """
    require_positive("size_mm", size_mm)
    require_positive("e_inf", e_inf)
    require_positive("d0_mm", d0_mm)
    require_positive("phi", phi)
    d = np.asarray(size_mm, dtype=float)
    out = e_inf * (1.0 + (d0_mm / d) ** phi)
    return float(out) if out.ndim == 0 else out


def _star(e, e_max):
    """E* = E Emax/(Emax - E); the identity when Emax is infinite."""
    if math.isinf(e_max):
        return e
    return e * e_max / (e_max - e)


def breakage_probability(energy, e50, sigma, e_max=math.inf):
    """Probability that a particle breaks in one impact of specific energy E (J/kg).

    P(E) = 1/2 [1 + erf(ln(E*/E50*) / (sqrt(2) sigma))], E* = E Emax/(Emax - E), P = 1 for E >= Emax.
    Source: Tavares & King (1998), Int. J. Miner. Process. 54; the SAG breakage-energy study, eq. 3.
    sigma is the standard deviation of ln E* (not its square).
    """
    _check_distribution(e50, sigma, e_max)
    e = np.asarray(energy, dtype=float)
    if np.any(e < 0) or np.any(np.isnan(e)):
        raise InputError(f"energy = {e[(e < 0) | np.isnan(e)].ravel()[0]!r} is invalid: it must be >= 0 (J/kg)")
    p = np.zeros_like(e)
    above = e >= e_max
    inside = (e > 0) & ~above
    e_in = e[inside]
    p[inside] = 0.5 * (1.0 + erf(np.log(_star(e_in, e_max) / _star(e50, e_max)) / (math.sqrt(2.0) * sigma)))
    p[above] = 1.0
    return float(p) if p.ndim == 0 else p


def fracture_energy_quantile(probability, e50, sigma, e_max=math.inf):
    """Specific fracture energy (J/kg) below which a fraction ``probability`` of particles lies.

    Inverse of :func:`breakage_probability`: E* = E50* exp(sqrt(2) sigma erfinv(2p - 1)),
    E = E* Emax/(Emax + E*).
    """
    _check_distribution(e50, sigma, e_max)
    p = np.asarray(probability, dtype=float)
    if np.any((p < 0) | (p > 1)) or np.any(np.isnan(p)):
        raise InputError("probability must lie in [0, 1]")
    with np.errstate(over="ignore"):
        e_star = _star(e50, e_max) * np.exp(math.sqrt(2.0) * sigma * erfinv(2.0 * p - 1.0))
    if math.isinf(e_max):
        out = e_star
    else:
        with np.errstate(invalid="ignore"):
            out = np.where(np.isinf(e_star), e_max, e_star * e_max / (e_max + e_star))
    return float(out) if np.ndim(out) == 0 else out


def median_broken_fracture_energy(energy, e50, sigma, e_max=math.inf):
    """E50b: median fracture energy of the particles that break under specific energy E (J/kg).

    The broken particles are those with fracture energy <= E, so their median lies at cumulative
    probability P(E)/2: E50b = quantile(P(E)/2). With Emax infinite this is the SAG breakage-energy study eq. 6,
    E50b = E50 exp[sqrt(2) sigma erfinv(P(E) - 1)].
    """
    p = breakage_probability(energy, e50, sigma, e_max)
    return fracture_energy_quantile(0.5 * np.asarray(p), e50, sigma, e_max)


def sample_fracture_energy(n, e50, sigma, e_max=math.inf, rng=None):
    """Draw ``n`` individual particle fracture energies (J/kg) from the truncated lognormal."""
    if int(n) < 0:
        raise InputError(f"n = {n!r} is invalid: it must be >= 0")
    rng = np.random.default_rng(rng)
    u = rng.random(int(n))
    return np.asarray(fracture_energy_quantile(u, e50, sigma, e_max), dtype=float)


def fracture_energy_classes(e50, sigma, e_max=math.inf, n_classes=20):
    """Discretise the distribution into ``n_classes`` classes of equal probability.

    Returns (edges, representative, fraction): class edges in J/kg (n+1, the last one Emax or inf),
    each class's representative energy (its probability midpoint quantile, J/kg), and its number
    fraction (each 1/n_classes; sums to 1). For the population balance model.
    """
    if int(n_classes) < 1:
        raise InputError(f"n_classes = {n_classes!r} is invalid: it must be >= 1")
    n = int(n_classes)
    p_edges = np.linspace(0.0, 1.0, n + 1)
    edges = np.asarray(fracture_energy_quantile(p_edges, e50, sigma, e_max), dtype=float)
    representative = np.asarray(fracture_energy_quantile((np.arange(n) + 0.5) / n, e50, sigma, e_max), dtype=float)
    fraction = np.full(n, 1.0 / n)
    return edges, representative, fraction


def _check_distribution(e50, sigma, e_max):
    require_positive("e50", e50)
    require_positive("sigma", sigma)
    require_positive("e_max", e_max, allow_inf=True)
    if not math.isinf(e_max) and np.any(np.asarray(e50) >= e_max):
        raise InputError(f"e_max = {e_max!r} is invalid: it must exceed the median e50 = {e50!r}")


@dataclass(frozen=True)
class FractureEnergyDistribution:
    """The Tavares fracture-energy model of one ore: E50(d), sigma and the choice of Emax.

    Attributes
    ----------
    e_inf, d0_mm, phi: size law of the median, E50(d) = e_inf [1 + (d0/d)^phi] (J/kg, mm, -).
    sigma: standard deviation of ln E* (-).
    e_max_ratio: Emax(d) = e_max_ratio * E50(d).
    e_max_inf: Emax(d) = e_max_inf [1 + (d0/d)^phi], the size law of the median with its own
        large-size limit (J/kg). Give at most one of the two; neither (the default) means no
        truncation (Emax infinite), the choice to make when the source gives no Emax (the SAG breakage-energy study).
    """

    e_inf: float
    d0_mm: float
    phi: float
    sigma: float
    e_max_ratio: float | None = None
    e_max_inf: float | None = None

    def __post_init__(self):
        require_positive("e_inf", self.e_inf)
        require_positive("d0_mm", self.d0_mm)
        require_positive("phi", self.phi)
        require_positive("sigma", self.sigma)
        if self.e_max_ratio is not None and not self.e_max_ratio > 1.0:
            raise InputError(f"e_max_ratio = {self.e_max_ratio!r} is invalid: it must be > 1 (or None for no truncation)")
        if self.e_max_inf is not None:
            if self.e_max_ratio is not None:
                raise InputError("give e_max_ratio or e_max_inf, not both")
            if not self.e_max_inf > self.e_inf:
                raise InputError(f"e_max_inf = {self.e_max_inf!r} is invalid: it must exceed e_inf = {self.e_inf!r}")

    def median(self, size_mm):
        """E50(d), J/kg."""
        return fracture_energy_median(size_mm, self.e_inf, self.d0_mm, self.phi)

    def e_max(self, size_mm):
        """Emax(d), J/kg (inf when untruncated)."""
        if self.e_max_ratio is not None:
            return float(self.e_max_ratio * self.median(size_mm))
        if self.e_max_inf is not None:
            return float(fracture_energy_median(size_mm, self.e_max_inf, self.d0_mm, self.phi))
        return math.inf

    def _e_max_array(self, sizes):
        if self.e_max_ratio is not None:
            return self.e_max_ratio * self.median(sizes)
        if self.e_max_inf is not None:
            return fracture_energy_median(sizes, self.e_max_inf, self.d0_mm, self.phi)
        return None

    def probability(self, energy, size_mm):
        """P(E; d) of :func:`breakage_probability` for particles of one size."""
        size = float(size_mm)
        return breakage_probability(energy, self.median(size), self.sigma, self.e_max(size))

    def sample(self, size_mm, rng=None):
        """One fracture energy (J/kg) per entry of ``size_mm`` (array of particle sizes, mm)."""
        sizes = np.atleast_1d(np.asarray(size_mm, dtype=float))
        require_positive("size_mm", sizes)
        rng = np.random.default_rng(rng)
        u = rng.random(sizes.size)
        e50 = self.median(sizes)
        e_max = self._e_max_array(sizes)
        if e_max is None:
            return e50 * np.exp(math.sqrt(2.0) * self.sigma * erfinv(2.0 * u - 1.0))
        e_star50 = e50 * e_max / (e_max - e50)
        e_star = e_star50 * np.exp(math.sqrt(2.0) * self.sigma * erfinv(2.0 * u - 1.0))
        return e_star * e_max / (e_max + e_star)

    def median_broken(self, energy, size_mm):
        """E50b(E; d), J/kg, of :func:`median_broken_fracture_energy`."""
        size = float(size_mm)
        return median_broken_fracture_energy(energy, self.median(size), self.sigma, self.e_max(size))
