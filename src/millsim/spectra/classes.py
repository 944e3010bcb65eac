"""Contact classes, size classes and energy bins: how collisions are sorted before they are counted."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from millsim._validation import InputError
from millsim.bodies import BALL

CONTACT_CLASSES = ("ball-ball", "ball-rock", "rock-rock", "ball-liner", "rock-liner", "ball-end", "rock-end")
BALL_BALL, BALL_ROCK, ROCK_ROCK, BALL_LINER, ROCK_LINER, BALL_END, ROCK_END = range(7)
WALL_ROLES = ("liner", "end")


def contact_class(kind_i, kind_j, wall_role_j):
    """Contact class codes (index into CONTACT_CLASSES) of collisions.

    kind_i: BALL or ROCK of body i; kind_j: that of body j, or -1 when j is a wall, in which case
    wall_role_j says whether the wall is liner (0: shell, lifters, plates) or an end wall (1).
    """
    ki = np.asarray(kind_i, np.int64)
    kj = np.asarray(kind_j, np.int64)
    role = np.asarray(wall_role_j, np.int64)
    pair = np.where(ki + kj == 0, BALL_BALL, np.where(ki + kj == 1, BALL_ROCK, ROCK_ROCK))
    wall = np.where(role == 1, np.where(ki == BALL, BALL_END, ROCK_END), np.where(ki == BALL, BALL_LINER, ROCK_LINER))
    return np.where(kj < 0, wall, pair)


@dataclass(frozen=True)
class SizeClasses:
    """Particle size classes by diameter: class k holds d in [edges[k], edges[k+1]) (the top edge included).

    Edges in m, increasing and positive. Labels are in mm, as engineers write them.
    """

    edges_m: tuple

    def __post_init__(self):
        e = np.asarray(self.edges_m, float)
        if e.ndim != 1 or e.size < 2:
            raise InputError(f"size class edges = {list(e.ravel())!r} are invalid: give at least two edges (m)")
        if not np.all(np.isfinite(e)) or np.any(e <= 0):
            raise InputError(f"size class edges = {e.tolist()!r} are invalid: every edge must be > 0 and finite (m)")
        if np.any(np.diff(e) <= 0):
            raise InputError(f"size class edges = {e.tolist()!r} are invalid: they must be strictly increasing")
        object.__setattr__(self, "edges_m", tuple(float(x) for x in e))

    @classmethod
    def sqrt2(cls, d_min, d_max):
        """A sqrt(2) series from d_min up to the first edge at or above d_max (m)."""
        if not (0 < d_min < d_max and math.isfinite(d_max)):
            raise InputError(f"sqrt2 size series from {d_min!r} to {d_max!r} m is invalid: need 0 < d_min < d_max")
        n = int(math.ceil(math.log(d_max / d_min, math.sqrt(2.0)) - 1e-9))
        return cls(tuple(d_min * math.sqrt(2.0) ** np.arange(max(n, 1) + 1)))

    @classmethod
    def from_mm(cls, edges_mm):
        return cls(tuple(np.asarray(edges_mm, float) * 1e-3))

    @property
    def n(self):
        return len(self.edges_m) - 1

    @property
    def labels(self):
        e = np.asarray(self.edges_m) * 1e3
        return [f"{a:.3g}-{b:.3g} mm" for a, b in zip(e[:-1], e[1:])]

    @property
    def mean_diameter_m(self):
        """Geometric mean of each class's edges (m)."""
        e = np.asarray(self.edges_m)
        return np.sqrt(e[:-1] * e[1:])

    def index(self, diameter_m, what="particle"):
        """Class index of each diameter; InputError names the first diameter outside every class."""
        d = np.asarray(diameter_m, float)
        e = np.asarray(self.edges_m)
        k = np.searchsorted(e, d, side="right") - 1
        k = np.where(d == e[-1], self.n - 1, k)
        bad = (k < 0) | (k >= self.n) | ~np.isfinite(d)
        if np.any(bad):
            first = float(d[bad].ravel()[0])
            raise InputError(f"size classes leave {what} of diameter {1e3 * first:.4g} mm unclassified: the classes "
                             f"span {1e3 * e[0]:.4g} to {1e3 * e[-1]:.4g} mm; widen them")
        return k.astype(np.int64)


@dataclass(frozen=True)
class EnergyBins:
    """Energy bins by their edges (J for collisions, J/kg per body), positive and increasing.

    Energies below the first edge (zero included) fall in an underflow bin, energies at or above the
    last in an overflow bin; both count in the collision frequency, so the cumulative frequency at
    every edge is exact: the count of collisions with energy >= that edge.
    """

    edges: tuple

    def __post_init__(self):
        e = np.asarray(self.edges, float)
        if e.ndim != 1 or e.size < 2 or np.any(~np.isfinite(e)) or np.any(e <= 0) or np.any(np.diff(e) <= 0):
            raise InputError(f"energy bin edges = {e.ravel().tolist()!r} are invalid: they must be positive, finite "
                             "and strictly increasing")
        object.__setattr__(self, "edges", tuple(e.tolist()))

    @classmethod
    def log(cls, low, high, per_decade=10):
        """``per_decade`` logarithmic bins from ``low`` to ``high``."""
        if not (0 < low < high and math.isfinite(high)):
            raise InputError(f"energy bins from {low!r} to {high!r} are invalid: they must be positive and increasing "
                             "(0 < low < high)")
        if int(per_decade) != per_decade or per_decade < 1:
            raise InputError(f"per_decade = {per_decade!r} is invalid: it must be a whole number >= 1")
        n = max(1, int(round(math.log10(high / low) * per_decade)))
        return cls(tuple(low * 10.0 ** (np.arange(n + 1) / per_decade)))

    @property
    def n(self):
        return len(self.edges) - 1

    def index(self, energy):
        """Bin index: underflow 0, bins 1..n, overflow n + 1."""
        return np.searchsorted(np.asarray(self.edges), np.asarray(energy, float), side="right")


COLLISION_ENERGY_BINS = EnergyBins.log(1e-9, 1e3, 10)  # J per collision
SPECIFIC_ENERGY_BINS = EnergyBins.log(1e-6, 1e5, 10)  # J/kg per body
