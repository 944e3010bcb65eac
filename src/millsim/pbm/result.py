"""A solved population balance as plain data: summary, the pbm.nc dataset, the results folder."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from millsim.pbm.model import PbmTrajectory

STEADY_TOLERANCE = 0.01  # steady when hold-up and product rate are within 1 % of the direct steady solution


def passing_size_mm(upper_mm, lower_mm, mass, fraction=0.8):
    """Size (mm) below which ``fraction`` of the mass lies, log-linear between class edges (nan when empty)."""
    m = np.asarray(mass, float)
    if m.sum() <= 0:
        return math.nan
    cum_below_upper = np.cumsum(m[::-1])[::-1] / m.sum()  # passing each class's upper edge
    edges = np.concatenate([upper_mm, [lower_mm[-1]]])
    passing = np.concatenate([cum_below_upper, [0.0]])
    # coarse to fine: passing decreases; find the edge pair that brackets the fraction
    for k in range(len(edges) - 1):
        if passing[k] >= fraction >= passing[k + 1]:
            lo_edge = edges[k + 1] if edges[k + 1] > 0 else edges[k] / 2.0
            if passing[k] == passing[k + 1]:
                return float(edges[k])
            t = (fraction - passing[k + 1]) / (passing[k] - passing[k + 1])
            return float(math.exp(math.log(lo_edge) + t * (math.log(edges[k]) - math.log(lo_edge))))
    return math.nan


def breakage_rate_features(sizes_mm, body, bed, surface):
    """The features of a SAG mill's apparent breakage rates against size, as (name, value, holds) triples.

    Seed 000 (Tavares & Carvalho, Figure 8 right) describes them, as the JK breakage-rate function's knots do
    (Napier-Munn et al. 1996): rates low for fines (the median below 1 mm under the maximum), the largest rate
    below 60 mm at a size between 5 and 30 mm, a dip between 30 and 60 mm below the largest rate between 5 and 30 mm, rates rising again to the top size (the largest at
    or above 100 mm over the dip), and surface breakage above body breakage for every class at or above 100 mm.
    ``body``, ``bed``, ``surface``: rates by mechanism (any one unit), classes with no finite positive total skipped.
    """
    x = np.asarray(sizes_mm, float)
    body, bed, surface = (np.nan_to_num(np.asarray(v, float)) for v in (body, bed, surface))
    r = body + bed + surface
    ok = np.isfinite(r) & (r > 0)

    def peak(lo, hi):
        sel = ok & (x >= lo) & (x <= hi)
        return (float(x[sel][np.argmax(r[sel])]), float(r[sel].max())) if sel.any() else (math.nan, math.nan)

    fines = float(np.median(r[ok & (x < 1.0)])) if np.any(ok & (x < 1.0)) else math.nan
    x_mid = peak(0.0, 60.0)[0]
    r_mid = peak(5.0, 30.0)[1]
    dip = ok & (x >= 30.0) & (x <= 60.0)
    r_dip = float(r[dip].min()) if dip.any() else math.nan
    top = ok & (x >= 100.0)
    r_top = float(r[top].max()) if top.any() else math.nan
    coarse = ok & (x >= 100.0)
    surface_share = float((surface[coarse] / r[coarse]).min()) if coarse.any() else math.nan
    return [("fines (< 1 mm) below the 5-30 mm maximum", fines, bool(fines < r_mid)),
            ("maximum below 60 mm between 5 and 30 mm, at (mm)", x_mid, bool(5.0 <= x_mid <= 30.0)),
            ("dip between 30 and 60 mm below that maximum", r_dip, bool(r_dip < r_mid)),
            ("rates rise again to the top size", r_top, bool(r_top > r_dip)),
            ("surface breakage dominates above 100 mm (its smallest share)", surface_share,
             bool(coarse.any() and np.all(surface[coarse] > body[coarse])))]


def _plain(value):
    """JSON-ready: numpy scalars to Python numbers, NaN to None (lists element by element)."""
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


@dataclass
class PbmResult:
    """The outcome of :func:`millsim.pbm.run_pbm`: the trajectory, the summary and what reports need."""

    case: object
    trajectory: PbmTrajectory
    summary: dict
    apparent_rates: dict  # mechanism -> (C, N) 1/s, at the end
    steady: np.ndarray | None = None
    source: dict = field(default_factory=dict)

    @classmethod
    def from_trajectory(cls, case, pb, traj, net_power_w=None, steady=None, source=None):
        import millsim

        g = pb.grid
        up, lo = g.upper_mm, g.lower_mm
        final = traj.holdup_kg[-1]
        mode = case.pbm.mode
        size_final = final.sum(axis=(0, 2))
        out = dict(case=case.name, millsim_version=millsim.__version__, mode=mode,
                   spectra_seed=_plain((source or {}).get("seed")), components=list(g.components),
                   duration_s=float(traj.times_s[-1]), size_classes=g.n_sizes, energy_classes=g.n_energy,
                   mass_balance_relative_error=traj.mass_balance_relative_error,
                   holdup_kg=float(final.sum()), dem_runs=1,
                   net_power_kw=None if net_power_w is None else float(net_power_w) / 1e3)
        if mode == "continuous":
            dt = traj.times_s[-1] - traj.times_s[-2]
            product = (traj.product_kg[-1] - traj.product_kg[-2]).sum(axis=0) / dt  # kg/s by size
            rate = float(product.sum())
            out["throughput_t_per_h"] = rate * 3.6
            out["product_p80_mm"] = passing_size_mm(up, lo, product)
            out["feed_p80_mm"] = passing_size_mm(up, lo, pb.feed.size_fractions.sum(axis=0))
            pebble = (traj.pebble_kg[-1] - traj.pebble_kg[-2]).sum() / dt
            out["pebble_t_per_h"] = float(pebble) * 3.6
            out["max_discharge_rate_per_s"] = float(pb.discharge.max_rate_per_s)
            # the hold-up as a bed at the case's porosity, as a share of the mill volume (balls apart): a
            # steady state the mill cannot hold shows here (and stops the cycle when the DEM charge is rebuilt)
            from millsim.pbm.mill import mean_solid_density, mill_volume_m3  # mill.py builds on this module

            out["holdup_bed_filling"] = float(final.sum()) / (mean_solid_density(case) * (1.0 - case.charge.porosity)
                                                              * mill_volume_m3(case))
            j_s = pb.discharge.slurry_holdup  # J_s when d_max came from the slurry flow
            out["slurry_holdup"] = j_s
            # beyond the charge's voids the slurry forms a pool, outside Morrell & Stephenson's model
            voids = case.charge.porosity * (case.charge.ball_filling + case.charge.ore_filling)
            out["slurry_pool"] = None if j_s is None else bool(j_s > voids)
            reached = False
            if steady is not None:
                steady_mass = float(steady.sum())
                reached = bool(abs(final.sum() - steady_mass) <= STEADY_TOLERANCE * steady_mass
                               and abs(rate - pb.feed.rate_kg_per_s) <= STEADY_TOLERANCE * pb.feed.rate_kg_per_s)
                out["steady_holdup_kg"] = steady_mass
            out["steady_state_reached"] = reached
            out["specific_energy_kwh_per_t"] = (None if net_power_w is None or rate <= 0
                                                else float(net_power_w) / 1e3 / (rate * 3.6))
        else:
            out["throughput_t_per_h"] = None
            out["product_p80_mm"] = passing_size_mm(up, lo, size_final)
            out["feed_p80_mm"] = passing_size_mm(up, lo, traj.holdup_kg[0].sum(axis=(0, 2)))
            out["steady_state_reached"] = None
            mass_t = float(traj.holdup_kg[0].sum()) / 1e3
            out["specific_energy_kwh_per_t"] = (None if net_power_w is None or mass_t <= 0 else
                                                float(net_power_w) * out["duration_s"] / 3.6e6 / mass_t)
        out["p80_mm_by_time"] = [passing_size_mm(up, lo, h.sum(axis=(0, 2))) for h in traj.holdup_kg]
        rates = pb.apparent_breakage_rates(final.ravel())
        if np.any(g.dem_size):  # an AG/SAG mill: its rates (1/min, mass-weighted over components) against Figure 8
            held = final.sum(axis=2)[:, :-1]  # (C, N - 1), the sink left out
            weight = held / np.where(held.sum(axis=0) > 0, held.sum(axis=0), 1.0)
            by_size = {k: (np.nan_to_num(v[:, :-1]) * weight).sum(axis=0) * 60.0 for k, v in rates.items()}
            out["breakage_rate_features"] = [
                dict(feature=name, value=value, holds=holds) for name, value, holds in breakage_rate_features(
                    g.representative_size_mm[:-1], by_size["body"], by_size["bed"], by_size["surface"])]
        return cls(case, traj, {k: _plain(v) for k, v in out.items()}, rates, steady, dict(source or {}))

    # ------------------------------------------------------------------ files
    def to_dataset(self):
        import xarray as xr

        t = self.trajectory
        g = t.grid
        coords = dict(time_s=t.times_s, component=list(g.components), size_upper_mm=g.upper_mm,
                      energy_class=np.arange(g.n_energy), mechanism=["body", "bed", "surface"])
        rates = np.stack([self.apparent_rates[k] for k in ("body", "bed", "surface")])
        ds = xr.Dataset(dict(
            holdup_kg=(("time_s", "component", "size_upper_mm", "energy_class"), t.holdup_kg,
                       dict(units="kg", long_name="hold-up by component, size and fracture-energy class")),
            holdup_size_kg=(("time_s", "component", "size_upper_mm"), t.holdup_kg.sum(axis=3), dict(units="kg")),
            product_kg=(("time_s", "component", "size_upper_mm"), t.product_kg,
                        dict(units="kg", long_name="mass discharged since t = 0")),
            product_energy_kg=(("time_s", "component", "energy_class"), t.product_energy_kg,
                               dict(units="kg", long_name="mass discharged since t = 0 by fracture-energy class")),
            pebble_kg=(("time_s", "component", "size_upper_mm"), t.pebble_kg,
                       dict(units="kg", long_name="mass discharged through the pebble ports since t = 0")),
            fed_kg=(("time_s",), t.fed_kg, dict(units="kg")),
            size_lower_mm=(("size_upper_mm",), g.lower_mm, dict(units="mm")),
            apparent_breakage_rate=(("mechanism", "component", "size_upper_mm"), rates,
                                    dict(units="1/s", long_name="rate at which each size class's mass leaves to finer "
                                         "sizes, at the end")),
        ), coords=coords)
        ds.attrs.update({k: (int(v) if isinstance(v, bool) else v) for k, v in self.summary.items()
                         if isinstance(v, (str, int, float)) and v is not None})  # netCDF has no booleans
        return ds

    def to_folder(self, folder, figures=True):
        """Write pbm_summary.json, pbm.nc and (``figures``) the population-balance figures, each atomically."""
        from millsim.io.atomic import write_json_atomic
        from millsim.spectra import write_spectra_netcdf

        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        write_spectra_netcdf(self.to_dataset(), folder / "pbm.nc")
        if figures:
            from millsim.plots.pbm import plot_pbm

            plot_pbm(self, folder)
        write_json_atomic(folder / "pbm_summary.json", self.summary)
        return folder
