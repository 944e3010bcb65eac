"""Net power of the lab ball mill against speed and against contact stiffness.

Runs the embedded lab ball mill case (examples/lab_ball_mill.toml: 300 mm x 50 mm slice, 8 lifters,
30 % of 10 mm balls) through the run layer (millsim.run) at several speeds, and at 0.5x and 2x the Young's modulus
at 75 % of critical, and compares the net power with Hogg-Fuerstenau (DEM charge angle), Bond/Rowland,
Morrell's C-model (net, and k P_net: what his gross power gives the charge)
and the speed curve the literature expects (rising, a peak between 75 and 90 % of critical, falling;
seed 002 Fig. 7a also sees the power rise again above critical).

    python validation/mill_power.py [--speeds 50,60,70,75,80,90,100,110] [--settle 0.4] [--warmup 1.5] [--measure 2.0]

Writes validation/results/mill_power.json and mill_power.png; the last line printed is the JSON.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from millsim.case import default_case
from millsim.run import run_case

OUT = Path(__file__).resolve().parent / "results"


def run_one(speed_pct, youngs_scale, settle, warmup, measure):
    """The embedded lab mill at ``speed_pct`` of critical and ``youngs_scale`` times its moduli, through the
    run layer (settle, spin-up and warm-up, then whole revolutions averaged)."""
    base = default_case()
    overrides = {"operation.speed": f"{speed_pct:g} %Nc", "run.settle": f"{settle!r} s",
                 "run.warmup": f"{warmup!r} s", "run.simulated": f"{warmup + measure!r} s", "run.vtk_every": "0 s",
                 **{f"materials.{m}.youngs_modulus": f"{youngs_scale * base.materials[m].youngs_modulus:g} Pa"
                    for m in base.materials}}
    summary = run_case(base.with_overrides(overrides)).summary
    checks = summary.model_cross_checks
    # the models give kW for the whole mill: in W of the simulated slice, as the DEM power
    to_slice_w = 1000.0 * summary.case_parameters["simulated_length"] / summary.case_parameters["length"]
    return dict(speed_pct=speed_pct, youngs_scale=youngs_scale, net_power_w=summary.net_power_w,
                stderr_w=summary.net_power_w_stderr, com_angle_deg=checks["dem_centre_of_mass_angle_deg"],
                time_step_s=summary.time_step_s, wall_s=summary.wall_s,
                hogg_fuerstenau_w=checks["hogg_fuerstenau_kw"] * to_slice_w,
                morrell_net_w=checks["morrell_belly_kw"] * to_slice_w,
                morrell_charge_w=checks["morrell_charge_power_kw"] * to_slice_w,
                bond_rowland_w=checks["bond_rowland_kw"] * to_slice_w if "bond_rowland_kw" in checks else None)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speeds", default="50,60,70,75,80,90,100,110")
    ap.add_argument("--settle", type=float, default=0.4)
    ap.add_argument("--warmup", type=float, default=1.5)
    ap.add_argument("--measure", type=float, default=2.0)
    args = ap.parse_args(argv)
    speeds = [float(x) for x in args.speeds.split(",")]
    curve = [run_one(s, 1.0, args.settle, args.warmup, args.measure) for s in speeds]
    for r in curve:
        print(f"{r['speed_pct']:5.0f} %Nc: {r['net_power_w']:7.2f} +/- {r['stderr_w']:.2f} W, "
              f"charge angle {r['com_angle_deg']:.1f} deg, HF {r['hogg_fuerstenau_w']:.2f} W, "
              f"Bond {r['bond_rowland_w'] or float('nan'):.2f} W, Morrell {r['morrell_net_w']:.2f} W "
              f"(k P_net {r['morrell_charge_w']:.2f} W) ({r['wall_s']:.0f} s)", flush=True)
    stiff = [run_one(75.0, k, args.settle, args.warmup, args.measure) for k in (0.5, 2.0)]
    base = next(r for r in curve if r["speed_pct"] == 75.0) if 75.0 in speeds else run_one(75.0, 1.0, args.settle,
                                                                                          args.warmup, args.measure)
    for r in stiff:
        r["change_vs_1x"] = r["net_power_w"] / base["net_power_w"] - 1.0
        print(f"E x {r['youngs_scale']:g}: {r['net_power_w']:.2f} W ({100 * r['change_vs_1x']:+.1f} %)", flush=True)
    p = np.array([r["net_power_w"] for r in curve])
    # the peak below critical speed (above it a slipping, partly centrifuged charge may draw more
    # again, as seed 002 reports beyond 90 %)
    sub = np.array(speeds) < 100.0
    k = int(np.argmax(np.where(sub, p, -np.inf)))
    peak = speeds[k]
    result = dict(curve=curve, stiffness=stiff, peak_speed_pct=peak,
                  rises_to_peak=bool(np.all(np.diff(p[: k + 1]) > 0)),
                  falls_after_peak=bool(k + 1 < len(p) and p[k + 1] < p[k]))
    OUT.mkdir(exist_ok=True)
    (OUT / "mill_power.json").write_text(json.dumps(result, indent=2))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    ax.errorbar(speeds, p, yerr=[r["stderr_w"] for r in curve], marker="o", label="DEM (millsim)")
    ax.plot(speeds, [r["hogg_fuerstenau_w"] for r in curve], "s--", label="Hogg-Fuerstenau, DEM charge angle")
    ax.plot([s for s, r in zip(speeds, curve) if r["bond_rowland_w"]],
            [r["bond_rowland_w"] for r in curve if r["bond_rowland_w"]], "^:", label="Bond/Rowland")
    ax.plot(speeds, [r["morrell_net_w"] for r in curve], "d-.", label="Morrell C-model, net")
    ax.plot(speeds, [r["morrell_charge_w"] for r in curve], "d:", label="Morrell, k P_net (gross - no-load)")
    ax.set(xlabel="speed (% of critical)", ylabel="net power of the 50 mm slice (W)",
           title="lab ball mill: power against speed")
    ax.legend()
    fig.savefig(OUT / "mill_power.png", dpi=120)
    print(json.dumps(dict(peak_speed_pct=peak, rises_to_peak=result["rises_to_peak"],
                          falls_after_peak=result["falls_after_peak"],
                          stiffness_change=[r["change_vs_1x"] for r in stiff])))


if __name__ == "__main__":
    main()
