"""The pilot SAG mill of seed 000 through the DEM <-> MPBM cycle: apparent breakage rates against size.

    python validation/pilot_sag_cycle.py [-o DIR] [--quick] [--max-dem-runs N] [--approach dynamic|steady]
                                         [--resume] [--set FIELD=VALUE ...]

Seed 000 (Tavares & Carvalho, Figure 8 right) describes the shape: low rates for fines, a maximum near
10-20 mm, a dip near 40 mm, rates rising again up to 150 mm, surface breakage dominating for the coarsest
rocks. This script runs `examples/pilot_sag_seed000.toml` through the cycle and prints the rates by
mechanism with each of those features checked; the results folder gets the usual population-balance
files and the cycle's DEM runs. ``--quick`` shortens each DEM run (3 s, a revolution and a bit, recorded
after a 3 s warm-up; 1-2 minutes a DEM run on 2 cores), but its spectra are noisy enough to hide how the
steady state moves with the charge; the default keeps the case's 10 s (about 6 minutes a DEM run; the example
reaches its steady state in 3, 14 minutes). ``--approach steady`` solves the steady state after each DEM run
(GrindingCycle's module doc). ``--set``
changes a field of the case as an override (``--set pbm.minimum_energy_ratio=0.03``); the script prints what it
changed.
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np

from millsim._validation import InputError
from millsim.case import load_case
from millsim.io.atomic import write_text_atomic
from millsim.pbm import breakage_rate_features
from millsim.pbm.cycle import GrindingCycle
from millsim.run import PlainTextObserver

HERE = Path(__file__).resolve().parent


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", type=Path, default=Path("pilot-sag-cycle"))
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--max-dem-runs", type=int, default=4)
    ap.add_argument("--approach", choices=("dynamic", "steady"), default="dynamic")
    ap.add_argument("--resume", action="store_true", help="go on with the cycle checkpointed in the output folder")
    ap.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                    help="a case field to change, as an override (repeatable)")
    args = ap.parse_args()
    changed = {}
    for item in args.set:
        field, eq, value = item.partition("=")
        if not eq or not field.strip() or not value.strip():
            ap.error(f"--set {item!r} is invalid: give FIELD=VALUE, such as pbm.minimum_energy_ratio=0.03")
        changed[field.strip()] = value.strip()
    if changed and args.resume:
        ap.error("--set cannot change a cycle that --resume goes on with: it runs on the case it was started with")
    case = load_case(HERE.parent / "examples" / "pilot_sag_seed000.toml")
    overrides = {"run.vtk_every": "0 s"}
    if args.quick:
        overrides.update({"run.simulated": "6 s", "run.warmup": "3 s"})
    try:
        case = case.with_overrides({**overrides, **changed})
    except InputError as err:
        ap.error(str(err))
    for field, value in changed.items():
        print(f"case field {field} = {value}")
    t0 = time.perf_counter()
    if args.resume:
        cycle = GrindingCycle.resume(args.output)
        cycle.max_dem_runs = args.max_dem_runs
    else:
        cycle = GrindingCycle(case, args.output, stretch_s=60.0, tolerance=0.05, max_dem_runs=args.max_dem_runs,
                              record_s=3.0 if args.quick else None, approach=args.approach)
    try:
        result = cycle.run(PlainTextObserver(every_s=120.0))
    except InputError as err:  # such as a hold-up the DEM charge cannot follow: what was done stays resumable
        raise SystemExit(f"the cycle stopped: {err}\n(its DEM runs and checkpoint are in {args.output})")
    wall = time.perf_counter() - t0
    grid = result.trajectory.grid
    x = grid.representative_size_mm[:-1]
    rates = {k: np.nan_to_num(v[0, :-1]) * 60.0 for k, v in result.apparent_rates.items()}
    total = rates["body"] + rates["bed"] + rates["surface"]
    print(f"{'size (mm)':>10} {'body':>10} {'bed':>10} {'surface':>10} {'total':>10}   (1/min)")
    for k in range(x.size):
        print(f"{x[k]:10.3g} {rates['body'][k]:10.3g} {rates['bed'][k]:10.3g} {rates['surface'][k]:10.3g} "
              f"{total[k]:10.3g}")
    checks = breakage_rate_features(x, rates["body"], rates["bed"], rates["surface"])
    for name, value, holds in checks:
        print(f"{'holds' if holds else 'FAILS'}: {name}: {value:.3g}")
    s = result.summary
    print(f"DEM runs {s['dem_runs']}, steady state {s['steady_state_reached']}, throughput "
          f"{s['throughput_t_per_h']:.3g} t/h, P80 {s['product_p80_mm']:.3g} mm, "
          f"{s['specific_energy_kwh_per_t']:.3g} kWh/t, mass balance {s['mass_balance_relative_error']:.1e}; "
          f"wall {wall / 60:.1f} min")
    write_text_atomic(args.output / "figure8_check.json", json.dumps(dict(
        sizes_mm=x.tolist(), rates_per_min={k: v.tolist() for k, v in rates.items()},
        checks=[dict(name=n, value=v, holds=bool(h)) for n, v, h in checks],
        wall_s=wall, quick=args.quick, approach=args.approach, changed=changed, summary=s), indent=2, default=str))


if __name__ == "__main__":
    main()
