"""The population balance's rate matrices: body breakage, damage, progeny and abrasion.

With the spectra fixed, the hold-up w (state vector over component x size x fracture-energy class,
kg) obeys (Carvalho & Tavares 2013; notes/models.md 2.3)

    dw/dt = (A_body + A_bed / W + A_surface) w - d * w + f

- A_body: stressing of DEM-size bodies, per unit mass (independent of the hold-up);
- A_bed: stressing of sub-DEM beds, lambda m_c; divided by W, the sub-DEM hold-up, it is the share
  of the hold-up captured per second;
- A_surface: abrasion (the worn material below a tenth of the parent's size, the parents shrinking
  into the next finer class with their fracture-energy class kept); d: discharge rate of each state
  (1/s); f: feed (kg/s).

For one stressing of specific energy e of the material in fracture-energy class j (fracture energies
log-uniform on [lo_j, hi_j]):

- the share that breaks is f_j(e) = clip(ln(e/lo_j) / ln(hi_j/lo_j), 0, 1) (it has E <= e);
- the survivors, of fracture energy E_s = sqrt(max(e, lo_j) hi_j), are damaged to E_s (1 - D(e/E_s)),
  D the damage of Tavares & King (2002) (:func:`millsim.breakage.damage`); the mass goes to the two
  classes whose log-centres bracket the new energy, split so that the mean of ln E is kept (a fixed
  pivot scheme, so that small damage accumulates instead of rounding to nothing);
- the broken mass breaks with t10 = A [1 - exp(-b' e / E50b)] (Tavares 2009), E50b the median fracture
  energy of the broken part, sqrt(lo_j min(e, hi_j)); the progeny are spread over the finer classes by
  the appearance function (King 2001, :func:`millsim.breakage.appearance_function`), interpolated
  linearly in t10 between precomputed nodes (which keeps every column's sum 1), and enter each size
  class undamaged, with the pristine fracture-energy distribution (Tavares 2009).

Every column of A_body, A_bed and A_surface sums to zero: breakage moves mass, never makes or loses it.
The sink (finest) class is not stressed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from millsim._validation import InputError
from millsim.breakage.damage import damage
from millsim.breakage.progeny import appearance_function, default_tn_model
from millsim.breakage.surface import abrasion_appearance, abrasion_shrinkage_rate
from millsim.pbm.grid import PbmGrid
from millsim.pbm.stressing import Environment

T10_NODES = 41  # appearance matrices precomputed at t10 = 0 .. A in 40 steps


@dataclass(frozen=True)
class OreBreakage:
    """What the population balance needs of one component's ore: fracture energies, damage, t10.

    ``distribution``: :class:`millsim.breakage.FractureEnergyDistribution`; ``gamma``: damage constant;
    ``a_max`` (%) and ``b_prime``: the t10 law; ``tn_model``: the t_n family (default: the JK table).
    """

    distribution: object
    gamma: float
    a_max: float
    b_prime: float
    tn_model: object = None

    @classmethod
    def from_ore(cls, ore):
        """From a library :class:`millsim.breakage.Ore` (its ``[tavares]`` table)."""
        if getattr(ore, "tavares", None) is None:
            raise InputError(f"ore {ore.name!r} has no [tavares] table: the population balance needs its fracture "
                             "energy, damage and t10 parameters")
        t = ore.tavares
        return cls(t.distribution(), t.gamma, t.A, t.b_prime)


@dataclass
class Operators:
    """The matrices of :mod:`millsim.pbm.operators` and what reports need of them.

    body, bed, surface: (n, n) rate matrices, n = grid.n_states. pristine: (C, N, J) fresh fractions.
    body_loss, bed_loss, surface_loss: (n,) rate (1/s; for bed: times 1/W) at which each state's mass
    leaves its size class (to finer sizes), for apparent breakage rates by mechanism.
    """

    grid: PbmGrid
    pristine: np.ndarray
    body: np.ndarray
    bed: np.ndarray
    surface: np.ndarray
    body_loss: np.ndarray
    bed_loss: np.ndarray
    surface_loss: np.ndarray


def appearance_nodes(grid, a_max, tn_model=None, n_nodes=T10_NODES):
    """(t10 nodes, b[g, i, l]): the appearance matrix at each t10 node from 0 to ``a_max`` (%)."""
    nodes = np.linspace(0.0, float(a_max), int(n_nodes))
    edges = np.asarray(grid.size_edges_mm)
    return nodes, np.stack([appearance_function(edges, t, tn_model or default_tn_model()) for t in nodes])


def _hat_weights(values, nodes):
    """Linear-interpolation weights of each value on the nodes: (index of the lower node, weight of the upper)."""
    v = np.clip(values, nodes[0], nodes[-1])
    k = np.clip(np.searchsorted(nodes, v, side="right") - 1, 0, nodes.size - 2)
    t = (v - nodes[k]) / (nodes[k + 1] - nodes[k])
    return k, t


def _pivot_weights(log_energy, log_centres):
    """Fixed-pivot split of mass at ln E between the bracketing class centres: (lower class, weight of upper)."""
    x = np.clip(log_energy, log_centres[0], log_centres[-1])
    k = np.clip(np.searchsorted(log_centres, x, side="right") - 1, 0, log_centres.size - 2)
    t = (x - log_centres[k]) / (log_centres[k + 1] - log_centres[k])
    return k, t


def stressing_outcome(grid, ore, e50, energy, rate):
    """What one size class's stressing does, per energy bin l and fracture-energy class j.

    Returns (broken, t10, survivor_class, survivor_upper_weight): broken[l, j] share that breaks,
    t10[l, j] (%) of the broken part, and where the survivors go (fixed pivot, see the module doc).
    ``rate`` only masks empty bins.
    """
    lo, hi = grid.energy_bounds(e50)
    lo, hi = lo[None, :], hi[None, :]
    e = np.asarray(energy, float)[:, None]
    with np.errstate(divide="ignore"):
        broken = np.clip(np.log(np.maximum(e, 1e-300) / lo) / np.log(hi / lo), 0.0, 1.0)
    e_survivor = np.sqrt(np.maximum(e, lo) * hi)
    d = damage(np.broadcast_to(e, e_survivor.shape), e_survivor, ore.gamma)
    e_new = e_survivor * (1.0 - np.minimum(d, 1.0 - 1e-15))
    centres = np.log(grid.representative_energy(e50))
    k, t = _pivot_weights(np.log(e_new), centres)
    e50b = np.sqrt(lo * np.minimum(e, hi))
    with np.errstate(divide="ignore", invalid="ignore"):
        t10 = ore.a_max * (1.0 - np.exp(-ore.b_prime * e / np.where(e50b > 0, e50b, 1.0)))
    t10 = np.where(broken > 0, t10, 0.0)
    return broken, t10, k, t


def build_operators(grid: PbmGrid, ores, environment: Environment, n_t10_nodes=T10_NODES, minimum_energy_ratio=0.0):
    """The rate matrices for ``grid``, one :class:`OreBreakage` per component (``ores`` in the grid's order).

    ``minimum_energy_ratio``: stressings of specific energy below this share of a class's (log-centre)
    fracture energy neither damage nor break it (the minimum energy of the Tavares model's EDEM and Rocky
    implementations, notes/models.md 1.7, whose name and default there are not confirmed; 0: every
    stressing counts).
    """
    if not 0.0 <= minimum_energy_ratio < 1.0:
        raise InputError(f"minimum_energy_ratio = {minimum_energy_ratio!r} is invalid: it must lie in [0, 1)")
    if len(ores) != grid.n_components:
        raise InputError(f"{len(ores)} ores given for {grid.n_components} components ({list(grid.components)}): give "
                         "one ore per component")
    environment.check(grid)
    C, N, J = grid.shape
    n = grid.n_states
    pristine = np.stack([grid.pristine_fractions(o.distribution) for o in ores])
    mats = {"body": np.zeros((n, n)), "bed": np.zeros((n, n))}
    losses = {"body": np.zeros(n), "bed": np.zeros(n)}
    sizes = grid.representative_size_mm
    nodes_of = {}  # components of one ore share its appearance matrices
    for c, ore in enumerate(ores):
        key = (ore.a_max, id(ore.tn_model))
        if key not in nodes_of:
            nodes_of[key] = appearance_nodes(grid, ore.a_max, ore.tn_model, n_t10_nodes)
        nodes, b_nodes = nodes_of[key]
        for i in range(N - 1):  # the sink is not stressed
            e50 = float(ore.distribution.median(sizes[i]))
            cols = grid.state_index(c, i, np.arange(J))
            for s in environment.stressing:
                rate = s.rate[c, i]
                live = rate > 0
                if not np.any(live):
                    continue
                rate = rate[live]
                energy = s.specific_energy_j_per_kg[c, i][live]
                broken, t10, k, t = stressing_outcome(grid, ore, e50, energy, rate)
                m = mats[s.capture]
                r = rate[:, None]
                if minimum_energy_ratio > 0:  # stressings below the minimum energy do nothing
                    r = r * (energy[:, None] >= minimum_energy_ratio * grid.representative_energy(e50)[None, :])
                # everything stressed leaves its state ...
                m[cols, cols] -= r.sum(axis=0)
                # ... survivors come back, damaged
                surv = r * (1.0 - broken)
                transfer = np.zeros((J, J))  # transfer[to, from]
                jj = np.broadcast_to(np.arange(J)[None, :], k.shape)
                np.add.at(transfer, (k, jj), surv * (1.0 - t))
                np.add.at(transfer, (k + 1, jj), surv * t)
                m[np.ix_(cols, cols)] += transfer
                # ... and the broken part's progeny enter the finer classes, pristine
                g, u = _hat_weights(t10, nodes)
                brk = r * broken
                omega = np.zeros((J, nodes.size))  # broken rate by (from class, t10 node)
                np.add.at(omega, (jj, g), brk * (1.0 - u))
                np.add.at(omega, (jj, g + 1), brk * u)
                size_rate = omega @ b_nodes[:, i:, i]  # (J, sizes i..N-1)
                for i2 in range(i, N):
                    rows = grid.state_index(c, i2, np.arange(J))
                    m[np.ix_(rows, cols)] += pristine[c, i2][:, None] * size_rate[:, i2 - i][None, :]
                losses[s.capture][cols] += size_rate[:, 1:].sum(axis=1)
    surface = np.zeros((n, n))
    surface_loss = np.zeros(n)
    if environment.surface is not None:
        edges = np.asarray(grid.size_edges_mm)
        for c in range(C):
            for i in range(N - 1):
                a = float(environment.surface.rate[c, i])
                if a <= 0:
                    continue
                cols = grid.state_index(c, i, np.arange(J))
                frac = abrasion_appearance(edges, i, environment.surface.gaudin_schuhmann_slope)
                surface[cols, cols] -= a
                for i2 in np.nonzero(frac)[0]:
                    rows = grid.state_index(c, i2, np.arange(J))
                    surface[np.ix_(rows, cols)] += a * frac[i2] * pristine[c, i2][:, None]
                surface_loss[cols] += a * (1.0 - frac[i])
                # the worn parents shrink out of the class, keeping their strength relative to E50(d)
                shrink = abrasion_shrinkage_rate(a, edges[i], edges[i + 1]) if edges[i + 1] > 0 else 0.0
                surface[cols, cols] -= shrink
                surface[grid.state_index(c, i + 1, np.arange(J)), cols] += shrink
                surface_loss[cols] += shrink
    return Operators(grid, pristine, mats["body"], mats["bed"], surface, losses["body"], losses["bed"], surface_loss)


def blend_operators(first: Operators, second: Operators, weight):
    """The rate matrices weight * first + (1 - weight) * second, on the same grid.

    Every rate matrix is a sum over stressing events of rate x outcome, so the blend is the population
    balance under both environments' stressing, each at its share of the rates: linear interpolation of
    the collision frequencies between two simulated charges (notes/models.md 2.6: spectra interpolated
    between DEM runs). Column sums stay zero, so mass is kept.
    """
    w = float(weight)
    if not 0.0 <= w <= 1.0:
        raise InputError(f"weight = {weight!r} is invalid: it must lie in [0, 1]")
    if first.grid != second.grid:
        raise InputError("blending operators needs both on the same grid")
    mix = {name: w * getattr(first, name) + (1.0 - w) * getattr(second, name)
           for name in ("body", "bed", "surface", "body_loss", "bed_loss", "surface_loss")}
    return Operators(first.grid, first.pristine, **mix)
