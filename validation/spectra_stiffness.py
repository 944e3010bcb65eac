"""Stiffness sensitivity of power and collision energy spectra (notes/models.md 6.4).

Runs, through the run layer (millsim.run), the embedded lab ball mill slice (millsim run's default case: 300 mm x 50 mm, 1215 balls of
10 mm, 75 % of critical) at 0.1x, 1x and 10x the contact stiffness (Young's modulus 1e7, 1e8, 1e9 Pa;
the time step follows the Rayleigh time), records spectra over whole revolutions after the warm-up,
and reports how the net power, the energy balance, the collision frequency and the percentiles of
the collision energy change.

    python validation/spectra_stiffness.py [--revolutions 3] [--warmup 1.5]

Writes validation/results/spectra_stiffness.json and spectra_stiffness.png; the last line printed
is the JSON.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from millsim.case import default_case
from millsim.plots.spectra import plot_cumulative_spectra, plot_run_comparison
from millsim.run import run_case
from millsim.spectra import spectra_summary

OUT = Path(__file__).resolve().parent / "results"


def run_one(youngs, revolutions, warmup):
    """The embedded lab mill at Young's modulus ``youngs`` (Pa) through the run layer: settle 0.2 s, a fixed
    warm-up, then ``revolutions`` whole revolutions recorded."""
    base = default_case()
    period = 2 * math.pi / abs(base.angular_speed())
    overrides = {"run.settle": "0.2 s", "run.warmup": f"{warmup!r} s",
                 "run.simulated": f"{warmup + revolutions * period + 1e-3!r} s", "run.vtk_every": "0 s",
                 **{f"materials.{m}.youngs_modulus": f"{youngs:g} Pa" for m in base.materials}}
    result = run_case(base.with_overrides(overrides))
    ds, wall = result.spectra, result.summary.wall_s
    sim_time_step = result.summary.time_step_s
    head = spectra_summary(ds)
    bb, bl = head["contact_classes"]["ball-ball"], head["contact_classes"]["ball-liner"]
    row = dict(youngs_modulus_pa=youngs, time_step_s=sim_time_step, wall_s=wall,
               net_power_w=head["net_power_w"], net_power_w_stderr=float(ds.net_power_w.std(ddof=1)
                                                                         / math.sqrt(ds.sizes["batch"])),
               energy_balance=head["energy_balance"],
               ball_ball_per_s=bb["collision_frequency_per_s"], ball_liner_per_s=bl["collision_frequency_per_s"],
               ball_ball_E50_total_j=bb["E50_total_j"], ball_ball_E80_total_j=bb["E80_total_j"],
               ball_liner_E80_total_j=bl["E80_total_j"], ball_ball_E80_normal_j=bb["E80_normal_j"])
    # the energy-weighted median: half the dissipation happens in collisions above it
    rate = ds.dissipation_rate.sel(measure="total").sum("contact_class").values
    cum = rate.cumsum() / rate.sum()
    k = int((cum >= 0.5).argmax())
    row["dissipation_median_energy_j"] = float(math.sqrt(ds.energy_bin_low_j.values[k] * ds.energy_bin_high_j.values[k]))
    return ds, row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--revolutions", type=int, default=3)
    ap.add_argument("--warmup", type=float, default=1.5)
    args = ap.parse_args(argv)
    OUT.mkdir(exist_ok=True)
    runs, rows = {}, []
    for factor in (0.1, 1.0, 10.0):
        ds, row = run_one(1e8 * factor, args.revolutions, args.warmup)
        row["stiffness_factor"] = factor
        runs[f"{factor:g}x stiffness"] = ds
        rows.append(row)
        print(json.dumps(row), flush=True)
    ref = rows[1]
    for r in rows:
        r["power_change"] = r["net_power_w"] / ref["net_power_w"] - 1
        r["ball_ball_frequency_change"] = r["ball_ball_per_s"] / ref["ball_ball_per_s"] - 1
        r["ball_ball_E80_change"] = r["ball_ball_E80_total_j"] / ref["ball_ball_E80_total_j"] - 1
    plot_cumulative_spectra(runs, OUT / "spectra_stiffness.png")
    plot_run_comparison(runs, OUT / "spectra_stiffness_runs.png")
    (OUT / "spectra_stiffness.json").write_text(json.dumps(rows, indent=2))
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
