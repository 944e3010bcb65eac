"""Collision energy spectra: collision records binned by class and energy, batch by batch.

A batch is a stretch of simulated time (a whole revolution, normally); means over batches and their
standard errors give the confidence bands. Definitions (Tavares & Carvalho section 3.1; notes/models.md 6.5):

- collision energy E (J) of a record, by measure: ``normal`` (e_normal), ``shear`` (e_tangential),
  ``rolling`` (e_rolling), ``total`` (all three: the whole dissipated energy) and ``impact``
  (e_loading, Rocky's loading-phase energy; not a dissipation);
- cumulative collision frequency lambda(>= E) = (collisions with energy >= E) / duration, 1/s;
- energy-weighted spectrum: the dissipation rate of the collisions in each energy bin, W;
- per body, specific energy e = E_body / m_body (J/kg), where E_body is the body's share of the
  collision energy (energy split by stiffness or by mass, millsim.breakage.energy_split);
- cumulative specific power of rock size class j, W_s(j, >= e) = (energy taken by rocks of class j
  in collisions with specific energy >= e) / (duration * mass of class j in the mill), W/kg
  (Lvov & Chitalov 2021 Figure 13).
"""

from __future__ import annotations

import numpy as np

from millsim._validation import InputError
from millsim.breakage.energy_split import energy_split_mass, energy_split_stiffness
from millsim.spectra.classes import (
    COLLISION_ENERGY_BINS,
    CONTACT_CLASSES,
    SPECIFIC_ENERGY_BINS,
    EnergyBins,
    SizeClasses,
    contact_class,
)

MEASURES = ("normal", "shear", "rolling", "total", "impact")
DISSIPATION_MEASURE = MEASURES.index("total")
KINDS = ("ball", "rock")
ENERGY_SPLITS = ("stiffness", "mass")
QUANTILES = (0.5, 0.8, 0.9)


def collision_energies(records):
    """(n, 5) energies of each record by MEASURES, J."""
    e = np.empty((records.size, len(MEASURES)))
    e[:, 0] = records["e_normal"]
    e[:, 1] = records["e_tangential"]
    e[:, 2] = records["e_rolling"]
    e[:, 3] = e[:, 0] + e[:, 1] + e[:, 2]
    e[:, 4] = records["e_loading"]
    return e


def body_shares(records, rule, youngs=None, poisson=None):
    """Share of each collision's energy taken by body i and by body j (a wall's share is 0 for "mass").

    rule "stiffness": E_i = E k_j/(k_i + k_j), k = Y/(1 - nu^2) from ``youngs[material]`` and
    ``poisson[material]`` (Pa), the wall's material included; rule "mass": E_i = E m_i/(m_i + m_j),
    the whole energy to a particle against a wall. Returns (share_i, share_j), dimensionless.
    """
    n = records.size
    if rule == "mass":
        s_i, s_j = energy_split_mass(np.ones(n), records["mass_i"], records["mass_j"])
    elif rule == "stiffness":
        if youngs is None or poisson is None:
            raise InputError("the stiffness energy split needs the materials' Young's moduli and Poisson ratios")
        y = np.asarray(youngs, float)
        nu = np.asarray(poisson, float)
        s_i, s_j = energy_split_stiffness(np.ones(n), y[records["material_i"]], nu[records["material_i"]],
                                          y[records["material_j"]], nu[records["material_j"]])
    else:
        raise InputError(f"energy_split = {rule!r} is invalid: choose one of {list(ENERGY_SPLITS)}")
    s_j = np.where(records["kind_j"] < 0, 0.0, s_j)
    return s_i, s_j


def _cumulative_from_top(counts):
    """counts[..., 0 underflow, 1..n bins, n+1 overflow] -> N(>= edge k) for the n + 1 edges."""
    return np.cumsum(counts[..., ::-1], axis=-1)[..., ::-1][..., 1:]


def binned_quantile(counts, edges, q):
    """Energy below which a fraction q of the collisions lie, from binned counts (log-linear in a bin).

    counts has the underflow and overflow bins at its ends; nan when the quantile falls in either,
    or when there are no collisions.
    """
    counts = np.asarray(counts, float)
    edges = np.asarray(edges, float)
    total = counts.sum(axis=-1)
    below = np.cumsum(counts, axis=-1)[..., :-1]  # N(E < edge k), k = 0..n
    out = np.full(counts.shape[:-1], np.nan)
    for idx in np.ndindex(*counts.shape[:-1]):
        if total[idx] <= 0:
            continue
        f = below[idx] / total[idx]
        k = int(np.searchsorted(f, q, side="left"))  # first edge with F >= q
        if k == 0 or k > edges.size - 1:
            continue
        f0, f1 = f[k - 1], f[k]
        t = (q - f0) / (f1 - f0) if f1 > f0 else 0.0
        out[idx] = edges[k - 1] * (edges[k] / edges[k - 1]) ** t
    return out


class SpectraAccumulator:
    """Bins collision records into batches; :meth:`result` turns the batches into a spectra Dataset.

    Collision spectra are by contact class and measure; body spectra by contact class, body kind,
    size class of the body, component and measure. Memory is set by the classes and bins, never by
    the number of collisions.
    """

    def __init__(self, size_classes: SizeClasses, n_components=1, energy_split="stiffness", youngs=None,
                 poisson=None, collision_bins: EnergyBins = COLLISION_ENERGY_BINS,
                 specific_bins: EnergyBins = SPECIFIC_ENERGY_BINS, wall_roles=()):
        if energy_split not in ENERGY_SPLITS:
            raise InputError(f"energy_split = {energy_split!r} is invalid: choose one of {list(ENERGY_SPLITS)}")
        if int(n_components) != n_components or n_components < 1:
            raise InputError(f"n_components = {n_components!r} is invalid: it must be a whole number >= 1")
        self.size_classes = size_classes
        self.n_components = int(n_components)
        self.energy_split = energy_split
        self.youngs = None if youngs is None else np.asarray(youngs, float)
        self.poisson = None if poisson is None else np.asarray(poisson, float)
        self.collision_bins = collision_bins
        self.specific_bins = specific_bins
        self.wall_roles = np.asarray([0 if r == "liner" else 1 for r in wall_roles] or [0], np.int64)
        for r in wall_roles:
            if r not in ("liner", "end"):
                raise InputError(f"wall role = {r!r} is invalid: choose 'liner' or 'end'")
        nc, nm = len(CONTACT_CLASSES), len(MEASURES)
        self._coll_shape = (nc, nm, collision_bins.n + 2)
        self._body_shape = (nc, 2, size_classes.n, self.n_components, nm, specific_bins.n + 2)
        self.batches = []  # one dict of arrays per closed batch
        self._open = None

    # ------------------------------------------------------------------ batches
    def open_batch(self):
        self._open = dict(coll_count=np.zeros(self._coll_shape), coll_energy=np.zeros(self._coll_shape),
                          body_count=np.zeros(self._body_shape), body_energy=np.zeros(self._body_shape),
                          holdup_sum=np.zeros((2, self.size_classes.n, self.n_components)), n_holdup=0,
                          duration=0.0, work_in=0.0, mechanical_energy_change=0.0)

    def close_batch(self, duration, work_in, mechanical_energy_change=0.0):
        """Close the open batch: its simulated duration (s), the work the walls did on the charge in it (J)."""
        if self._open is None:
            raise RuntimeError("no batch is open")
        if not duration > 0:
            raise InputError(f"batch duration = {duration!r} is invalid: it must be > 0 (s)")
        b = self._open
        b["duration"] = float(duration)
        b["work_in"] = float(work_in)
        b["mechanical_energy_change"] = float(mechanical_energy_change)
        self.batches.append(b)
        self._open = None

    def add_holdup(self, diameter, mass, kind, component):
        """One sample of the charge in the mill (per particle arrays), averaged into the batch's hold-up."""
        b = self._open
        k = self.size_classes.index(diameter, "a particle in the mill")
        comp = self._component(component)
        flat = np.ravel_multi_index((np.asarray(kind, np.int64), k, comp), b["holdup_sum"].shape)
        b["holdup_sum"] += np.bincount(flat, weights=mass, minlength=b["holdup_sum"].size).reshape(b["holdup_sum"].shape)
        b["n_holdup"] += 1

    def _component(self, component):
        c = np.asarray(component, np.int64)
        if np.any((c < 0) | (c >= self.n_components)):
            bad = int(c[(c < 0) | (c >= self.n_components)][0])
            raise InputError(f"component {bad} is outside the {self.n_components} components the spectra were set up "
                             "for (n_components)")
        return c

    def add(self, records):
        """Bin a block of collision records into the open batch."""
        b = self._open
        if b is None:
            raise RuntimeError("open a batch before adding records")
        if records.size == 0:
            return
        roles = self.wall_roles[np.clip(records["wall"], 0, self.wall_roles.size - 1)]
        cls = contact_class(records["kind_i"], records["kind_j"], roles)
        e = collision_energies(records)
        nm = len(MEASURES)
        n_bins = self._coll_shape[-1]
        k = self.collision_bins.index(e)
        flat = ((cls[:, None] * nm + np.arange(nm)[None, :]) * n_bins + k).ravel()
        size = int(np.prod(self._coll_shape))
        b["coll_count"] += np.bincount(flat, minlength=size).reshape(self._coll_shape)
        b["coll_energy"] += np.bincount(flat, weights=e.ravel(), minlength=size).reshape(self._coll_shape)
        # bodies: i always, j when it is a particle
        s_i, s_j = body_shares(records, self.energy_split, self.youngs, self.poisson)
        pair = records["kind_j"] >= 0
        body_cls = np.concatenate([cls, cls[pair]])
        body_kind = np.concatenate([records["kind_i"], records["kind_j"][pair]]).astype(np.int64)
        body_d = np.concatenate([records["diameter_i"], records["diameter_j"][pair]])
        body_m = np.concatenate([records["mass_i"], records["mass_j"][pair]])
        body_c = self._component(np.concatenate([records["component_i"], records["component_j"][pair]]))
        share = np.concatenate([s_i, s_j[pair]])
        e_body = np.concatenate([e, e[pair]]) * share[:, None]
        size_k = self.size_classes.index(body_d, "a colliding particle")
        ks = self.specific_bins.index(e_body / body_m[:, None])
        nsb = self._body_shape[-1]
        head = np.ravel_multi_index((body_cls, body_kind, size_k, body_c), self._body_shape[:4])
        flat = ((head[:, None] * nm + np.arange(nm)[None, :]) * nsb + ks).ravel()
        size = int(np.prod(self._body_shape))
        b["body_count"] += np.bincount(flat, minlength=size).reshape(self._body_shape)
        b["body_energy"] += np.bincount(flat, weights=e_body.ravel(), minlength=size).reshape(self._body_shape)

    # ------------------------------------------------------------------ result
    def result(self, attrs=None):
        """The spectra of all closed batches as an xarray Dataset (see :mod:`millsim.spectra.spectra`)."""
        import xarray as xr

        if not self.batches:
            raise InputError("no whole batch (revolution) was sampled: run longer than one batch after the recorder "
                             "starts")
        st = {key: np.stack([b[key] for b in self.batches]) for key in
              ("coll_count", "coll_energy", "body_count", "body_energy", "holdup_sum")}
        dur = np.array([b["duration"] for b in self.batches])
        work = np.array([b["work_in"] for b in self.batches])
        dmech = np.array([b["mechanical_energy_change"] for b in self.batches])
        n_holdup = np.array([max(b["n_holdup"], 1) for b in self.batches], float)
        nb = dur.size
        total_t = dur.sum()
        shape_b = (nb,) + (1,) * 3

        def mean_and_se(per_batch):
            """Duration-weighted mean over batches and the standard error of the batch means."""
            w = dur.reshape((nb,) + (1,) * (per_batch.ndim - 1))
            mean = (per_batch * w).sum(axis=0) / total_t
            if nb < 2:
                return mean, np.full(mean.shape, np.nan)
            return mean, per_batch.std(axis=0, ddof=1) / np.sqrt(nb)

        cum = _cumulative_from_top(st["coll_count"]) / dur.reshape(shape_b)  # (nb, cls, m, edges)
        cum_mean, cum_se = mean_and_se(cum)
        freq = st["coll_count"][:, :, 0, :].sum(axis=-1) / dur[:, None]  # every collision counts once
        freq_mean, freq_se = mean_and_se(freq)
        rate = st["coll_energy"] / dur.reshape(shape_b)
        rate_mean, _ = mean_and_se(rate)
        counts_all = st["coll_count"].sum(axis=0)
        pct = np.stack([binned_quantile(counts_all, self.collision_bins.edges, q) for q in QUANTILES], axis=-1)
        dissipation = st["coll_energy"][:, :, DISSIPATION_MEASURE, :].sum(axis=(1, 2))
        holdup = st["holdup_sum"] / n_holdup[:, None, None, None]  # (nb, kind, size, comp) kg
        holdup_mean = (holdup * dur[:, None, None, None]).sum(axis=0) / total_t
        body_cum = _cumulative_from_top(st["body_count"]).sum(axis=0) / total_t
        body_energy_cum = _cumulative_from_top(st["body_energy"]).sum(axis=(0, 1))  # (kind, size, comp, m, edges) J
        with np.errstate(invalid="ignore", divide="ignore"):
            w_s = body_energy_cum / (total_t * holdup_mean[..., None, None])
        w_s = np.where(holdup_mean[..., None, None] > 0, w_s, np.nan)

        e_edges = np.asarray(self.collision_bins.edges)
        s_edges = np.asarray(self.specific_bins.edges)
        e_lo = np.concatenate([[0.0], e_edges])
        e_hi = np.concatenate([e_edges, [np.inf]])
        sc = self.size_classes
        coords = dict(contact_class=list(CONTACT_CLASSES), measure=list(MEASURES), energy_j=e_edges,
                      energy_bin=np.arange(e_edges.size + 1), specific_energy_j_per_kg=s_edges, kind=list(KINDS),
                      size_class=sc.labels, component=np.arange(self.n_components), quantile=list(QUANTILES),
                      batch=np.arange(nb))
        ds = xr.Dataset(
            dict(
                batch_duration_s=(("batch",), dur, dict(units="s")),
                net_power_w=(("batch",), work / dur, dict(units="W", long_name="work of the walls on the charge per second")),
                dissipation_w=(("batch",), dissipation / dur, dict(units="W", long_name="dissipation rate, all classes")),
                mechanical_energy_change_j=(("batch",), dmech, dict(units="J")),
                collision_frequency=(("contact_class",), freq_mean, dict(units="1/s")),
                collision_frequency_stderr=(("contact_class",), freq_se, dict(units="1/s")),
                cumulative_frequency=(("contact_class", "measure", "energy_j"), cum_mean,
                                      dict(units="1/s", long_name="collisions per second with energy >= E")),
                cumulative_frequency_stderr=(("contact_class", "measure", "energy_j"), cum_se, dict(units="1/s")),
                dissipation_rate=(("contact_class", "measure", "energy_bin"), rate_mean,
                                  dict(units="W", long_name="energy per second of the collisions in each energy bin")),
                energy_bin_low_j=(("energy_bin",), e_lo, dict(units="J")),
                energy_bin_high_j=(("energy_bin",), e_hi, dict(units="J")),
                collision_count=(("contact_class", "measure", "energy_bin"), counts_all),
                energy_percentile_j=(("contact_class", "measure", "quantile"), pct, dict(units="J")),
                specific_cumulative_frequency=(("contact_class", "kind", "size_class", "component", "measure",
                                                "specific_energy_j_per_kg"), body_cum,
                                               dict(units="1/s", long_name="bodies per second with specific energy >= e")),
                specific_power_cumulative=(("kind", "size_class", "component", "measure", "specific_energy_j_per_kg"),
                                           w_s, dict(units="W/kg", long_name="W_s: energy per second and kg of the class "
                                                     "taken in collisions with specific energy >= e")),
                holdup_kg=(("kind", "size_class", "component"), holdup_mean, dict(units="kg")),
                size_class_low_m=(("size_class",), np.asarray(sc.edges_m[:-1]), dict(units="m")),
                size_class_high_m=(("size_class",), np.asarray(sc.edges_m[1:]), dict(units="m")),
            ),
            coords=coords,
        )
        ds.attrs.update(dict(n_batches=nb, sampled_s=float(total_t), energy_split=self.energy_split,
                             net_power_w=float(work.sum() / total_t), dissipation_w=float(dissipation.sum() / total_t),
                             energy_balance=float(dissipation.sum() / work.sum()) if work.sum() != 0 else float("nan")))
        if self.energy_split == "stiffness" and self.youngs is not None:
            ds.attrs["split_youngs_moduli_pa"] = self.youngs  # by material index: what shared the energies
        if attrs:
            ds.attrs.update(attrs)
        return ds
