"""The classes of the population balance: size x fracture energy x component.

Sizes run coarse to fine (mm), as mineral processing writes them; the last class is a sink that holds
everything finer than its upper edge. Each size class of each component carries ``n_energy`` classes
of specific fracture energy, set relative to that size's median E50(d) so that one grid of ratios serves
every size: class j spans [E50 r_j, E50 r_(j+1)), the lowest class reaching down to zero and the highest
up to infinity (Carvalho & Tavares 2013; notes/models.md 2.3). Inside a class, fracture energies are
taken as log-uniform between its edges (the lowest class spans one ratio step below its upper edge).

State arrays are indexed [component, size, energy] and flattened in that order (C order).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from millsim._validation import InputError
from millsim.breakage.fracture_energy import FractureEnergyDistribution, breakage_probability


def sqrt2_size_edges_mm(top_mm, bottom_mm):
    """Class edges from ``top_mm`` down by sqrt(2) to the first edge at or below ``bottom_mm``, then 0 (the sink)."""
    if not (0 < bottom_mm < top_mm and math.isfinite(top_mm)):
        raise InputError(f"size range {top_mm!r} to {bottom_mm!r} mm is invalid: need 0 < bottom < top (mm)")
    n = int(math.ceil(math.log(top_mm / bottom_mm, math.sqrt(2.0)) - 1e-9))
    return np.concatenate([top_mm / math.sqrt(2.0) ** np.arange(n + 1), [0.0]])


@dataclass(frozen=True)
class PbmGrid:
    """Size edges (mm, decreasing, last 0), fracture-energy ratio edges and the components' names.

    ``energy_ratio_edges``: the n_energy - 1 inner edges of the fracture-energy classes as multiples of
    E50(d), increasing; by default 19 log-spaced edges from 0.02 to 10 (20 classes).
    ``dem_cut_mm``: sizes at or above it are DEM-size (simulated as bodies in the DEM); finer ones are
    sub-DEM, tracked only here. Default 0: everything is sub-DEM (a ball mill).
    """

    size_edges_mm: tuple
    components: tuple = ("ore",)
    energy_ratio_edges: tuple = tuple(np.geomspace(0.02, 10.0, 19))
    dem_cut_mm: float = 0.0

    def __post_init__(self):
        e = np.asarray(self.size_edges_mm, float)
        if e.ndim != 1 or e.size < 3:
            raise InputError(f"size_edges_mm = {e.ravel().tolist()!r} is invalid: give at least three edges (mm), "
                             "coarse to fine, the last 0")
        if np.any(np.diff(e) >= 0):
            raise InputError(f"size_edges_mm = {e.tolist()!r} is invalid: the size classes must be strictly "
                             "decreasing (coarse to fine)")
        if e[-1] != 0.0 or np.any(e[:-1] <= 0) or not np.all(np.isfinite(e)):
            raise InputError(f"size_edges_mm = {e.tolist()!r} is invalid: edges must be positive and finite, the "
                             "last one 0 (the sink class)")
        r = np.asarray(self.energy_ratio_edges, float)
        if r.ndim != 1 or r.size < 1 or np.any(r <= 0) or np.any(np.diff(r) <= 0) or not np.all(np.isfinite(r)):
            raise InputError(f"energy_ratio_edges = {r.ravel().tolist()!r} is invalid: give positive, finite, "
                             "strictly increasing multiples of E50")
        if len(self.components) < 1 or len(set(self.components)) != len(self.components):
            raise InputError(f"components = {list(self.components)!r} is invalid: give one or more distinct names")
        if not (0.0 <= self.dem_cut_mm < e[0]):
            raise InputError(f"dem_cut_mm = {self.dem_cut_mm!r} is invalid: it must lie in [0, {e[0]:g}) mm, "
                             "below the top size")
        object.__setattr__(self, "size_edges_mm", tuple(float(x) for x in e))
        object.__setattr__(self, "energy_ratio_edges", tuple(float(x) for x in r))
        object.__setattr__(self, "components", tuple(str(c) for c in self.components))

    # ------------------------------------------------------------------ shape
    @property
    def n_components(self):
        return len(self.components)

    @property
    def n_sizes(self):
        return len(self.size_edges_mm) - 1

    @property
    def n_energy(self):
        return len(self.energy_ratio_edges) + 1

    @property
    def shape(self):
        return (self.n_components, self.n_sizes, self.n_energy)

    @property
    def n_states(self):
        return int(np.prod(self.shape))

    # ------------------------------------------------------------------ sizes
    @property
    def upper_mm(self):
        return np.asarray(self.size_edges_mm[:-1])

    @property
    def lower_mm(self):
        return np.asarray(self.size_edges_mm[1:])

    @property
    def representative_size_mm(self):
        """Geometric mean of each class's edges; the sink: its upper edge over sqrt(2)."""
        up, lo = self.upper_mm, self.lower_mm
        return np.where(lo > 0, np.sqrt(up * np.maximum(lo, 1e-300)), up / math.sqrt(2.0))

    @property
    def dem_size(self):
        """True for the DEM-size classes (lower edge at or above the DEM cut, when the cut is > 0)."""
        if self.dem_cut_mm <= 0:
            return np.zeros(self.n_sizes, bool)
        return self.lower_mm >= self.dem_cut_mm * (1 - 1e-12)

    def size_index(self, size_mm):
        """Class of each size (mm); sizes above the top edge are refused."""
        s = np.asarray(size_mm, float)
        if np.any(s > self.size_edges_mm[0] * (1 + 1e-12)) or np.any(s < 0):
            raise InputError(f"size {float(np.max(s)):g} mm lies outside the size classes (0 to "
                             f"{self.size_edges_mm[0]:g} mm)")
        lower = self.lower_mm
        return np.searchsorted(-lower, -s, side="right").clip(0, self.n_sizes - 1)

    # ------------------------------------------------------------------ fracture energies
    def energy_edges(self, e50):
        """(..., n_energy + 1) edges of the fracture-energy classes, J/kg, for medians ``e50`` (J/kg): 0, E50 r, inf."""
        e50 = np.asarray(e50, float)[..., None]
        r = np.asarray(self.energy_ratio_edges)
        inner = e50 * r
        zeros = np.zeros(e50.shape)
        return np.concatenate([zeros, inner, np.full(e50.shape, np.inf)], axis=-1)

    def energy_bounds(self, e50):
        """(lo, hi) of the log-uniform span of each class, J/kg: the edges, with the open ends one ratio step away."""
        r = np.asarray(self.energy_ratio_edges)
        step_lo = r[1] / r[0] if r.size > 1 else 10.0
        step_hi = r[-1] / r[-2] if r.size > 1 else 10.0
        r_full = np.concatenate([[r[0] / step_lo], r, [r[-1] * step_hi]])
        e50 = np.asarray(e50, float)[..., None]
        bounds = e50 * r_full
        return bounds[..., :-1], bounds[..., 1:]

    def representative_energy(self, e50):
        """Log-centre of each class, J/kg."""
        lo, hi = self.energy_bounds(e50)
        return np.sqrt(lo * hi)

    def pristine_fractions(self, distribution: FractureEnergyDistribution):
        """(n_sizes, n_energy) mass fractions of fresh (undamaged) particles in each fracture-energy class.

        pi_ij = P(E_(j+1); d_i) - P(E_j; d_i), P the upper-truncated lognormal of Tavares & King (1998);
        each row sums to 1.
        """
        d = self.representative_size_mm
        out = np.empty((self.n_sizes, self.n_energy))
        for i, size in enumerate(d):
            e50 = float(distribution.median(size))
            edges = self.energy_edges(e50)
            p = np.empty(edges.size)
            p[0] = 0.0
            p[-1] = 1.0
            p[1:-1] = breakage_probability(edges[1:-1], e50, distribution.sigma, distribution.e_max(size))
            out[i] = np.diff(p)
        return out

    def state_index(self, component, size, energy):
        return np.ravel_multi_index((component, size, energy), self.shape)
