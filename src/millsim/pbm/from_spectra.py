"""From the DEM's collision energy spectra to stressing events of the population balance.

Two routes (Tavares & Carvalho 2009; Carvalho & Tavares 2013; seed 000 section 2):

- **DEM-size rocks** (body capture): a rock of size class i is stressed by its own collisions. The
  spectra's per-body counts (``specific_cumulative_frequency``, bodies per second with specific energy
  >= e, the energy split between the bodies by stiffness) give f_(i,l), the collisions per second of
  class-i rocks in specific-energy bin l; with N_i rocks of the class in the DEM, each is stressed
  f_(i,l) / N_i times a second. Its shear (tangential) specific power drives abrasion,
  rate = k_a * W_shear,i (1/s, k_a in kg/J); or abrasion follows the superficial breakage rate R of
  Yahyaei et al. (2015), rate = R W_total,i rho d_i / 6 (:func:`millsim.breakage.superficial_abrasion_rate`),
  W_total,i all the specific power the class's rocks dissipate: R was measured against all the energy a
  pilot mill gave its rocks, not its shear part.
- **Sub-DEM particles** (bed capture): each collision between two bodies captures a bed of the hold-up
  between them. With the gap between the surfaces h(r) = r^2 / (2 R*) at distance r from the contact
  (1/R* = 1/R_1 + 1/R_2; R_2 infinite for the liner), particles of size x are caught where h < n_L x,
  a disc of area 2 pi R* n_L x, n_L layers deep:

      m_c(x) = 2 pi R* n_L^2 x^2 rho (1 - eps)

  (a geometric monolayer model, n_L = 1 by default: the design proposal of notes/models.md 2.3 in the
  spirit of the monolayer capture that seed 003 tests; Tavares & Carvalho's own expression is not in
  the sources here). The captured bed takes the share ``bed_energy_share`` of the collision's normal
  dissipated energy E, so each captured kilogram receives e = share E / m_c(x). A share
  ``unsuccessful_share`` of the collisions catches nothing (seed 003; the spectra module measures it
  when rocks are in the DEM). Collision frequencies are of the simulated slice; they are scaled to the
  whole mill by ``length_scale`` so that they meet the whole mill's hold-up W.

A collision of a DEM-size rock stresses the rock and a bed captured beside it: the bed takes the share
``rock_bed_energy_share`` s_r of the collision's energy and the rock(s) the rest, each rock's specific
energy from the per-body spectra (the breakage library's split between the two bodies) scaled by
(1 - s_r), so that no energy is counted twice. The sources here do not say how the energy divides
between a rock and the fines around it (seed 000 refers to models published elsewhere); s_r = 0.5 by
default is our assumption, a parameter to calibrate. Collisions between balls and with the liner give
their bed ``bed_energy_share`` of the energy, as above.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from millsim._validation import InputError, require_nonnegative, require_positive, require_range
from millsim.breakage.surface import superficial_abrasion_rate
from millsim.pbm.grid import PbmGrid
from millsim.pbm.stressing import Environment, Stressing, SurfaceBreakage

BED_CONTACTS = ("ball-ball", "ball-rock", "rock-rock", "ball-liner", "rock-liner", "ball-end", "rock-end")


@dataclass(frozen=True)
class BedCapture:
    """Parameters of the bed capture of sub-DEM particles (see the module doc).

    porosity: of the captured bed (-); layers: n_L; bed_energy_share: share of a collision's normal
    dissipated energy that the bed takes (-) where no rock takes part; rock_bed_energy_share: the bed's share
    in a collision of DEM-size rocks, whose rocks take the rest; unsuccessful_share: share of collisions
    with nothing caught (None: the spectra's measured value where there is one, else 0).
    """

    porosity: float = 0.4
    layers: float = 1.0
    bed_energy_share: float = 1.0
    unsuccessful_share: float | None = None
    rock_bed_energy_share: float = 0.5

    def __post_init__(self):
        require_range("porosity", self.porosity, 0.0, 1.0, high_open=True)
        require_positive("layers", self.layers)
        require_range("bed_energy_share", self.bed_energy_share, 0.0, 1.0, low_open=True)
        require_range("rock_bed_energy_share", self.rock_bed_energy_share, 0.0, 1.0, high_open=True)
        if self.unsuccessful_share is not None:
            require_range("unsuccessful_share", self.unsuccessful_share, 0.0, 1.0, high_open=True)

    def captured_mass_kg(self, size_m, effective_radius_m, density_kg_m3):
        """m_c = 2 pi R* n_L^2 x^2 rho (1 - eps), kg, for particles of size x (m)."""
        x = np.asarray(size_m, float)
        return 2.0 * math.pi * effective_radius_m * self.layers**2 * x**2 * density_kg_m3 * (1.0 - self.porosity)


def _bin_energies(ds, contact, measure):
    """Collisions per second and mean energy (J) of each energy bin of one contact class (slice values)."""
    sampled = float(ds.attrs["sampled_s"])
    counts = ds["collision_count"].sel(contact_class=contact, measure=measure).values.astype(float)
    rate_w = ds["dissipation_rate"].sel(contact_class=contact, measure=measure).values
    freq = counts / sampled
    with np.errstate(invalid="ignore", divide="ignore"):
        energy = np.where(freq > 0, rate_w / np.where(freq > 0, freq, 1.0), 0.0)
    # the underflow bin also holds collisions whose dissipation came out a hair below zero (contacts carried
    # through a resize, round-off): they stress with no energy
    energy = np.maximum(energy, 0.0)
    live = freq > 0  # collisions below the first energy edge stay: they stress without effect
    return freq[live], energy[live]


def mean_body_diameters(ds):
    """Mass-weighted mean diameter (m) of the balls and of the rocks in the DEM charge (nan where none)."""
    low = ds["size_class_low_m"].values
    high = ds["size_class_high_m"].values
    mid = np.sqrt(low * high)
    out = {}
    for kind in ("ball", "rock"):
        m = ds["holdup_kg"].sel(kind=kind).values.sum(axis=-1)
        out[kind] = float((m * mid).sum() / m.sum()) if m.sum() > 0 else math.nan
    return out


def effective_radius(contact, diameters):
    """R* of the two bodies of a contact class, from the mean ball and rock diameters (m); walls are flat."""
    a, b = contact.split("-")
    r = [diameters[a] / 2.0]
    if b in ("ball", "rock"):
        r.append(diameters[b] / 2.0)
    inv = sum(1.0 / x for x in r)
    return 1.0 / inv


def check_spectra_cover(ds, grid: PbmGrid, what="the spectra"):
    """Refuse spectra whose size classes leave some DEM-size class of the grid uncovered."""
    low = ds["size_class_low_m"].values * 1e3
    high = ds["size_class_high_m"].values * 1e3
    for i in np.nonzero(grid.dem_size)[0]:
        x = grid.representative_size_mm[i]
        if not np.any((low <= x) & (x <= high)):
            raise InputError(f"{what} do not cover the DEM-size class {grid.upper_mm[i]:g}-{grid.lower_mm[i]:g} mm: "
                             f"their size classes span {low.min():g} to {high.max():g} mm")


def environment_from_spectra(ds, grid: PbmGrid, densities_kg_m3, capture: BedCapture = BedCapture(),
                             length_scale=1.0, abrasion_rate_kg_per_j=0.0, measure="normal",
                             contacts=BED_CONTACTS, ball_diameter_m=None, superficial_rate_m2_per_kwh=0.0):
    """Stressing of every class of ``grid`` by the mill whose DEM gave the spectra Dataset ``ds``.

    densities_kg_m3: one solid density per component. Returns an :class:`Environment` with one bed
    stressing per contact class that has collisions, the body stressing of DEM-size rocks, and their
    abrasion. ``ball_diameter_m``: the balls' (mass-mean) diameter for the capture radius; None: the
    mass-weighted mean of the spectra's ball size classes (their class centres).
    ``superficial_rate_m2_per_kwh``: Yahyaei et al.'s R for the rocks' abrasion (in 1/(kWh/m2)), beside or
    instead of ``abrasion_rate_kg_per_j``.
    """
    if "collision_count" not in ds or "sampled_s" not in ds.attrs:
        raise InputError("these are not collision spectra of a millsim run (no collision_count / sampled_s)")
    dens = np.asarray(densities_kg_m3, float)
    if dens.size != grid.n_components:
        raise InputError(f"{dens.size} densities given for {grid.n_components} components: give one per component")
    require_positive("density", dens)
    require_positive("length_scale", length_scale)
    require_nonnegative("abrasion_rate_kg_per_j", abrasion_rate_kg_per_j)
    require_nonnegative("superficial_rate_m2_per_kwh", superficial_rate_m2_per_kwh)
    C, N, _ = grid.shape
    sub = ~grid.dem_size
    sub[-1] = False  # the sink is not stressed
    x_m = grid.representative_size_mm * 1e-3
    diameters = mean_body_diameters(ds)
    if ball_diameter_m is not None:
        require_positive("ball_diameter_m", ball_diameter_m)
        diameters["ball"] = float(ball_diameter_m)
    unsuccessful = capture.unsuccessful_share
    if unsuccessful is None:
        measured = float(ds.attrs.get("unsuccessful_share", math.nan))
        unsuccessful = measured if math.isfinite(measured) else 0.0
    stressing = []
    for contact in contacts:
        if contact not in list(ds["contact_class"].values):
            continue
        freq, energy = _bin_energies(ds, contact, measure)
        if freq.size == 0:
            continue
        r_star = effective_radius(contact, diameters)
        if not math.isfinite(r_star):
            continue
        success = 1.0 - (unsuccessful if contact == "ball-ball" else 0.0)
        share = capture.rock_bed_energy_share if "rock" in contact else capture.bed_energy_share
        if share <= 0:
            continue
        m_c = capture.captured_mass_kg(x_m[None, :], r_star, dens[:, None])  # (C, N)
        rate = (freq * success * length_scale)[None, None, :] * m_c[:, :, None] * sub[None, :, None]
        with np.errstate(divide="ignore"):
            e = np.where(sub[None, :, None], share * energy[None, None, :] / m_c[:, :, None], 0.0)
        stressing.append(Stressing("bed", rate, e, f"{contact} bed"))
    surface = None
    if np.any(grid.dem_size):
        check_spectra_cover(ds, grid)
        body, surface = _rock_bodies(ds, grid, dens, abrasion_rate_kg_per_j, measure,
                                     1.0 - capture.rock_bed_energy_share, superficial_rate_m2_per_kwh)
        stressing.extend(body)
    source = dict(spectra_case=ds.attrs.get("case", ""), spectra_seed=ds.attrs.get("seed", ""),
                  sampled_s=float(ds.attrs["sampled_s"]), length_scale=float(length_scale),
                  unsuccessful_share=float(unsuccessful), measure=measure)
    return Environment(tuple(stressing), surface, source)


def _rock_bodies(ds, grid, dens, k_a, measure, energy_share=1.0, superficial_rate=0.0):
    """Body stressing and abrasion of the DEM-size classes, from the per-body spectra of the rocks, each
    rock taking ``energy_share`` of its specific energy (the bed beside it the rest). Abrasion: k_a (kg/J)
    times the shear power, plus the superficial breakage rate R (m2/kWh) times the total power."""
    C, N, _ = grid.shape
    low = ds["size_class_low_m"].values
    high = ds["size_class_high_m"].values
    mid_mm = np.sqrt(low * high) * 1e3
    edges = ds["specific_energy_j_per_kg"].values
    e_bin = np.concatenate([np.sqrt(edges[:-1] * edges[1:]), [edges[-1] * math.sqrt(edges[-1] / edges[-2])]])
    e_bin = energy_share * e_bin
    holdup = ds["holdup_kg"].sel(kind="rock").values  # (size, component)
    n_comp_spectra = holdup.shape[1]
    cum = ds["specific_cumulative_frequency"].sel(kind="rock", measure=measure)  # (class, size, comp, edges)
    shear = ds["specific_power_cumulative"].sel(kind="rock", measure="shear").values[..., 0]  # (size, comp) W/kg
    total = ds["specific_power_cumulative"].sel(kind="rock", measure="total").values[..., 0]
    target = grid.size_index(np.clip(mid_mm, 0, grid.size_edges_mm[0]))
    rock_mass = np.zeros((mid_mm.size, C))
    mass = np.zeros((C, N))  # rock hold-up of each grid class in the DEM, kg
    worn = np.zeros((C, N))  # mass worn off it per second, kg/s
    for k in range(mid_mm.size):
        i = int(target[k])
        for c in range(min(C, n_comp_spectra)):
            if grid.dem_size[i] and holdup[k, c] > 0:
                rock_mass[k, c] = dens[c] * math.pi / 6.0 * (mid_mm[k] * 1e-3) ** 3
                mass[c, i] += holdup[k, c]
                if np.isfinite(shear[k, c]):
                    worn[c, i] += k_a * shear[k, c] * holdup[k, c]
                if superficial_rate > 0 and np.isfinite(total[k, c]):
                    worn[c, i] += superficial_abrasion_rate(superficial_rate, total[k, c], mid_mm[k] * 1e-3,
                                                            dens[c]) * holdup[k, c]
    out = []
    for contact in ("ball-rock", "rock-rock", "rock-liner", "rock-end"):
        if contact not in list(ds["contact_class"].values):
            continue
        per_edge = cum.sel(contact_class=contact).values  # (size, comp, edges) bodies/s with e >= edge
        per_bin = per_edge - np.concatenate([per_edge[..., 1:], np.zeros(per_edge.shape[:-1] + (1,))], axis=-1)
        stressed = np.zeros((C, N, e_bin.size))  # kg/s of rock stressed in each bin
        for k in range(mid_mm.size):
            for c in range(min(C, n_comp_spectra)):
                if rock_mass[k, c] > 0:
                    stressed[c, int(target[k])] += np.clip(per_bin[k, c], 0.0, None) * rock_mass[k, c]
        with np.errstate(invalid="ignore", divide="ignore"):
            rate = np.where(mass[..., None] > 0, stressed / np.where(mass > 0, mass, 1.0)[..., None], 0.0)
        rate = _fill_empty_classes(rate, mass, grid.dem_size)
        if np.any(rate > 0):
            out.append(Stressing("body", rate, np.broadcast_to(e_bin, rate.shape).copy(), f"{contact} impact"))
    with np.errstate(invalid="ignore", divide="ignore"):
        surface = np.where(mass > 0, worn / np.where(mass > 0, mass, 1.0), 0.0)
    surface = _fill_empty_classes(surface[..., None], mass, grid.dem_size)[..., 0]
    return out, (SurfaceBreakage(surface) if np.any(surface > 0) else None)


def _fill_empty_classes(per_mass, mass, dem_size):
    """Per-unit-mass rates for DEM-size classes the DEM charge left empty: those of the nearest class (by
    index) that had rock, of the same component, else of the first component that had any.

    The population balance can move mass into a class the DEM did not simulate; without this it would
    neither break nor leave there. The nearest class's stressing per kilogram is the assumption.
    """
    out = per_mass.copy()
    C, N = mass.shape
    donor_c = next((c for c in range(C) if np.any(mass[c] > 0)), None)
    if donor_c is None:
        return out
    for c in range(C):
        src = c if np.any(mass[c] > 0) else donor_c
        have = np.nonzero(mass[src] > 0)[0]
        for i in np.nonzero(dem_size & (mass[c] <= 0))[0]:
            out[c, i] = per_mass[src, have[np.argmin(np.abs(have - i))]]
    return out
