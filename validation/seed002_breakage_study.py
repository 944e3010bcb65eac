"""Seed 002's parameter study with breakage inside the DEM: qualified mass (below 25 mm) and power of the
5250 x 500 mm SAG mill against speed, fill and ball ratio (its Table 4 series, Figures 6 and 7).

    python validation/seed002_breakage_study.py OUT [--series speed,fill,balls] [--simulated 4] [--settle 0.5]
                                                [--values 65,75,80,85,90] [--min-fragment-size 50mm]

The case is examples/sag_5250x500_seed002.toml (25 trapezoidal lifters, Tables 2-3 collision and material
parameters, moduli softened to 1 GPa for the DEM) with a [breakage] section: the seed 002 ore (Table 1:
E_inf 44.9 J/kg, d0 4.3 mm, phi 1.28, sigma 0.46, gamma 3, A 60.4, b' 0.051, E_min 1e-4 J), the energy split by
the paper's real moduli (Table 3's shear moduli at Poisson 0.3: steel 182 GPa, rock 26 MPa, liner 177 GPa), and
fragments kept in the DEM down to ``--min-fragment-size`` (default 50 mm, the smallest rock: the time step
stays that of the charge; 25 mm, the qualified size, halves it): what breaks below it goes to the fines account,
whose share below 25 mm is qualified product. Series (Table 4): speed 65-90 % of critical at 30 % fill and 10 % balls; fill 5-30 % at
75 % and 10 % balls; ball ratio 14-65 % at 75 % and 30 % fill. The paper simulates 60 s per point; here
``--simulated`` s (default 4, the first 1 s the warm-up) after ``--settle`` s at rest, which shows the trend,
not the 60 s masses.
Each point runs through the run layer (millsim.run.run_case) into OUT/SERIES_VALUE; the table of all points
goes to OUT/seed002_breakage_study.json and the figure to OUT/seed002_breakage_study.png.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from millsim.case import load_case
from millsim.run import run_case

CASE = Path(__file__).resolve().parents[1] / "examples" / "sag_5250x500_seed002.toml"
SERIES = {  # Table 4 of seed 002
    "speed": [65, 70, 75, 80, 85, 90],  # % of critical, at 30 % fill, 10 % balls
    "fill": [5, 10, 15, 20, 25, 30],  # % of the mill volume, at 75 %, 10 % balls
    "balls": [14, 20, 30, 40, 50, 65],  # % of the fill that is steel, at 75 %, 30 % fill
}
BASE = {"speed": 75.0, "fill": 30.0, "balls": 10.0}  # the point every series passes through (Table 4)
BREAKAGE = {"breakage": {
    "ores": {"ore": "seed002-sag-ore"}, "qualified_size": "25 mm",
    "moduli": {"steel": "182 GPa", "ore": "26 MPa", "liner": "176.8 GPa"}, "minimum_energy": "1e-4 J"}}


def point_overrides(series, value, simulated, settle):
    speed, fill, balls = 75.0, 30.0, 10.0
    if series == "speed":
        speed = value
    elif series == "fill":
        fill = value
    else:
        balls = value
    j_b = fill / 100 * balls / 100
    return {"operation.speed": f"{speed:g} %Nc", "charge.ball_filling": j_b, "charge.ore_filling": fill / 100 - j_b,
            "run.simulated": f"{simulated!r} s", "run.settle": f"{settle!r} s", "run.warmup": "1 s",
            "run.vtk_every": "0 s"}


def main(argv=None):
    parser = argparse.ArgumentParser()
    parser.add_argument("out", type=Path)
    parser.add_argument("--series", default="speed")
    parser.add_argument("--values", default=None, help="values of a single series, comma separated")
    parser.add_argument("--simulated", type=float, default=4.0)
    parser.add_argument("--settle", type=float, default=0.5)
    parser.add_argument("--min-fragment-size", default="50 mm")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    table_path = args.out / "seed002_breakage_study.json"
    rows = json.loads(table_path.read_text()) if table_path.exists() else []
    done = {(r["series"], r["value"]) for r in rows}
    done |= {(other, BASE[other]) for r in rows for other in BASE if r["value"] == BASE[r["series"]]}
    base = load_case(CASE).with_overrides(BREAKAGE).with_overrides(
        {"breakage.min_fragment_size": args.min_fragment_size})
    for series in args.series.split(","):
        values = [float(v) for v in args.values.split(",")] if args.values else SERIES[series]
        for value in values:
            if (series, value) in done:
                continue
            case = base.with_overrides(point_overrides(series, value, args.simulated, args.settle))
            result = run_case(case, output=args.out / f"{series}_{value:g}")
            b, s = result.breakage_summary, result.summary
            rows.append(dict(series=series, value=value, net_power_kw=s.net_power_kw,
                             qualified_mass_kg=b["qualified_mass_kg"], breakage_events=b["breakage_events"],
                             damage_events=b["damage_events"], fines_kg=b["fines_kg"], mass_in_kg=b["mass_in_kg"],
                             mass_balance_relative_error=b["mass_balance_relative_error"],
                             simulated_s=args.simulated, wall_s=s.wall_s, n_particles=s.n_particles))
            table_path.write_text(json.dumps(rows, indent=1))
            print(json.dumps(rows[-1]), flush=True)
    plot(rows, args.out / "seed002_breakage_study.png")
    print(json.dumps(rows))


def plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series = [s for s in SERIES if any(r["series"] == s for r in rows)]
    if not series:
        return
    fig, axes = plt.subplots(2, len(series), figsize=(max(5.5, 4 * len(series)), 6), squeeze=False,
                             constrained_layout=True)
    label = {"speed": "speed (% of critical)", "fill": "fill (% of mill volume)", "balls": "steel ball ratio (%)"}
    for k, name in enumerate(series):
        # the base point of any series is a point of this one too
        base = [{**r, "value": BASE[name]} for r in rows if r["series"] != name and r["value"] == BASE[r["series"]]]
        pts = sorted([r for r in rows if r["series"] == name] + base[:1], key=lambda r: r["value"])
        x = [r["value"] for r in pts]
        axes[0, k].plot(x, [r["qualified_mass_kg"] for r in pts], "o-")
        axes[0, k].set(ylabel=f"qualified mass < 25 mm after {pts[0]['simulated_s']:g} s (kg)", xlabel=label[name])
        axes[1, k].plot(x, [r["net_power_kw"] for r in pts], "s-", color="C1")
        axes[1, k].set(ylabel="net power (kW)", xlabel=label[name])
    fig.suptitle("5250 x 500 mm SAG mill, breakage inside the DEM\n(as seed 002 Figures 6-7)", fontsize=10)
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
