"""Where the population balance gives seed 000's Figure 8 at the pilot's filling: a map over two unknowns.

    python validation/pilot_figure8_map.py DIR [--ratios 0 0.01 0.03 0.1] [--abrasion 0 2e-6 2e-4]
                                           [--superficial 0 2 4 8 16] [--dem-run 0] [--case CASE.toml]
                                           [-o MAP.json]

DIR: the results folder of a cycle of ``validation/pilot_sag_cycle.py``. Seed 000 computes Figure 8 for the
pilot mill at its stated 15 % ore filling but gives neither the feed rate nor the ore's minimum stressing
energy nor its abrasion. On the spectra of one DEM run of the cycle (``--dem-run``, by default the first: the
case's own charge), for each minimum energy ratio (``pbm.minimum_energy_ratio``), abrasion rate per joule of
shear (``pbm.abrasion_rate``, kg/J) and superficial breakage rate (``pbm.superficial_breakage_rate``, Yahyaei
et al. 2015, in 1/(kWh/m2)), this finds the feed rate whose steady state holds exactly that DEM run's DEM-size
charge, and reports that throughput with the apparent breakage rates and Figure 8's five features.

The feed rate is found in one step (:func:`millsim.pbm.feed_rate_for_dem_charge`): the DEM-size classes'
steady mass is proportional to the feed rate. The feed's water is scaled with its solids (the same % solids).
``--case`` takes the population balance's settings (feed, grate, [pbm]) from a case file instead of the cycle's
own (the same mill and charge: the spectra must be of that case). The DEM is not rerun: this is the population balance's response at the mechanical environment of that one
charge, the environment of the paper's figure.
"""

import argparse
import json
from pathlib import Path

import numpy as np

from millsim._validation import InputError
from millsim.case import load_case
from millsim.io.atomic import write_text_atomic
from millsim.pbm import breakage_rate_features, feed_rate_for_dem_charge
from millsim.pbm.cycle import GrindingCycle
from millsim.pbm.mill import mean_solid_density, mill_volume_m3
from millsim.pbm.result import passing_size_mm


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path)
    ap.add_argument("--ratios", type=float, nargs="+", default=[0.0, 0.01, 0.02, 0.03, 0.05, 0.1])
    ap.add_argument("--abrasion", type=float, nargs="+", default=[0.0], help="kg/J of shear energy")
    ap.add_argument("--superficial", type=float, nargs="+", default=[2.0, 4.0, 8.0, 16.0],
                    help="superficial breakage rates, 1/(kWh/m2)")
    ap.add_argument("--dem-run", type=int, default=0)
    ap.add_argument("--case", type=Path, default=None, help="a case file for the population balance's settings")
    ap.add_argument("-o", "--output", type=Path, default=None, help="JSON of the map (default: DIR/figure8_map.json)")
    args = ap.parse_args()
    cycle = GrindingCycle.resume(args.folder)
    if not 0 <= args.dem_run < len(cycle.stages):
        ap.error(f"--dem-run {args.dem_run} is invalid: the cycle has DEM runs 0 to {len(cycle.stages) - 1}")
    case0 = load_case(args.case or args.folder / "dem" / "case.toml")
    spectra = cycle.spectra_of_stage[args.dem_run]
    stage = cycle.stages[args.dem_run]
    target = float(np.sum(stage.dem_rock_kg))
    power_kw = float(spectra.attrs["net_power_w"]) * case0.mill.length / case0.simulated_length() / 1e3
    print(f"{case0.name}: DEM run {args.dem_run}, {stage.rock_count} rocks, DEM-size charge {target:.4g} kg, "
          f"{power_kw:.3g} kW net")
    print(f"{'ratio':>6} {'k_a kg/J':>9} {'R m2/kWh':>8} {'feed t/h':>9} {'hold-up':>8} {'filling':>8} {'kWh/t':>6} "
          f"{'P80 mm':>7}"
          f"  rates body+bed / surface (1/min) at 126, 44.6, 22.3 mm; features (fines, max, dip, rise, surface)")
    rows = []
    points = [(ratio, k_a, r_s) for ratio in args.ratios for k_a in args.abrasion for r_s in args.superficial]
    for ratio, k_a, r_s in points:
        over = {"pbm.minimum_energy_ratio": ratio, "pbm.abrasion_rate": f"{k_a:g} kg/J",
                "pbm.superficial_breakage_rate": f"{r_s:g} m2/kWh"}
        row = dict(minimum_energy_ratio=ratio, abrasion_rate_kg_per_j=k_a, superficial_rate_per_kwh_per_m2=r_s)
        try:
            case, pb, w = feed_rate_for_dem_charge(case0.with_overrides(over), spectra, target)
        except InputError as err:
            row["error"] = str(err)
            rows.append(row)
            print(f"{ratio:6g} {k_a:9.2g} {r_s:8g}  {err}")
            continue
        g = pb.grid
        by_size = w.reshape(g.shape).sum(axis=(0, 2))
        x = g.representative_size_mm[:-1]
        rates = {k: np.nan_to_num(v[0, :-1]) * 60.0 for k, v in pb.apparent_breakage_rates(w).items()}
        features = breakage_rate_features(x, rates["body"], rates["bed"], rates["surface"])
        feed_t_per_h = case.feed.rate * 3.6
        filling = float(w.sum()) / (mean_solid_density(case) * (1 - case.charge.porosity) * mill_volume_m3(case))
        product = by_size * pb.discharge.rates(g.representative_size_mm)
        p80 = passing_size_mm(g.upper_mm, g.lower_mm, product)
        row.update(feed_t_per_h=feed_t_per_h, holdup_kg=float(w.sum()), dem_size_kg=float((by_size * g.dem_size).sum()),
                   bed_filling=filling, specific_energy_kwh_per_t=power_kw / feed_t_per_h, product_p80_mm=p80,
                   sizes_mm=x.tolist(), rates_per_min={k: v.tolist() for k, v in rates.items()},
                   features=[dict(name=n, value=v, holds=h) for n, v, h in features])
        rows.append(row)
        picks = [int(np.argmin(np.abs(x - s))) for s in (126.0, 44.6, 22.3)]
        cells = " ".join(f"{rates['body'][k] + rates['bed'][k]:.3g}/{rates['surface'][k]:.2g}" for k in picks)
        marks = "".join("+" if h else "-" for _, _, h in features)
        print(f"{ratio:6g} {k_a:9.2g} {r_s:8g} {feed_t_per_h:9.3g} {w.sum():8.4g} {filling:8.3f} "
              f"{power_kw / feed_t_per_h:6.3g} {p80:7.3g}  {cells}  {marks}")
    out = args.output or args.folder / "figure8_map.json"
    write_text_atomic(out, json.dumps(dict(case=case0.name, dem_run=args.dem_run, dem_size_charge_kg=target,
                                           net_power_kw=power_kw, points=rows), indent=2))
    print(f"map written to {out}")


if __name__ == "__main__":
    main()
