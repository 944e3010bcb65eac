"""The fines account: what breakage and abrasion inside the DEM make below the smallest DEM size."""

from __future__ import annotations

import math

import numpy as np

from millsim.breakage.progeny import progeny_cumulative
from millsim.breakage.surface import ABRASION_PRODUCT_RATIO


def fines_size_edges(top_m, bottom_m=38e-6):
    """Class edges (m) of the fines, coarse to fine: top_m, top_m / sqrt(2), ... down to the first edge at or below
    ``bottom_m``, then 0 (a sink class)."""
    n = max(1, int(math.ceil(2.0 * math.log2(top_m / bottom_m)))) if top_m > bottom_m else 1
    edges = top_m * 2.0 ** (-np.arange(n + 1) / 2.0)
    return np.append(edges, 0.0)


class FinesAccount:
    """Mass (kg) of fines per component and size class (``edges``, m, coarse to fine, the last class down to 0)."""

    def __init__(self, n_components, top_m, bottom_m=38e-6):
        self.edges = fines_size_edges(top_m, bottom_m)
        self.mass = np.zeros((n_components, self.edges.size - 1))

    @property
    def total(self):
        return float(self.mass.sum())

    def _add(self, component, mass, cumulative):
        """Spread ``mass`` over the classes in proportion to the drops of ``cumulative`` (at the edges; the top
        edge taken as 1): all of it, whatever the curve holds below the top."""
        c = np.asarray(cumulative, float).copy()
        c[0], c[-1] = 1.0, 0.0
        weights = np.maximum(c[:-1] - c[1:], 0.0)
        if weights.sum() <= 0.0:
            weights[0] = 1.0
        share = weights / weights.sum()
        added = mass * share
        added[-1] += mass - added.sum()  # what round-off leaves goes to the sink: the account holds all of it
        self.mass[component] += added

    def add_progeny(self, component, mass, parent_size_m, t10):
        """Fines of a breakage: ``mass`` spread as the parent's progeny (t10, %) below the top edge."""
        self._add(component, mass, progeny_cumulative(self.edges / parent_size_m, float(t10)))

    def add_abrasion(self, component, mass, parent_size_m, slope=1.0):
        """Abraded mass, spread below d/10 by the Gaudin-Schuhmann law (x / (d/10))^m (the JK convention of
        :func:`~millsim.breakage.abrasion_appearance`); what that puts above the top edge goes to the top class."""
        top = ABRASION_PRODUCT_RATIO * parent_size_m
        self._add(component, mass, np.clip(self.edges / top, 0.0, 1.0) ** slope)

    def passing(self, size_m):
        """Mass (kg, all components) finer than ``size_m``, classes split by their share of log size (linear for
        the sink)."""
        e = self.edges
        total = self.mass.sum(axis=0)
        out = 0.0
        for k in range(total.size):
            hi, lo = e[k], e[k + 1]
            if size_m >= hi:
                out += total[k]
            elif size_m > lo:
                frac = math.log(size_m / lo) / math.log(hi / lo) if lo > 0 else size_m / hi
                out += total[k] * frac
        return float(out)
