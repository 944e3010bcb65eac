"""Speed of the engine with breakage inside the DEM on and off, on the same case, in one invocation.

    python benchmarks/breakage_overhead.py [CASE.toml] [--spin 2.0] [--measure 2.0]

Each run builds the case (default examples/breakage_demo.toml), settles it for its run.settle, turns the drum
for ``--spin`` s and then times ``--measure`` s. Breakage on: rocks break, fragments enter, the time step is
that of the smallest fragment; off: the [breakage] section removed. Particle-steps per second are particles
(averaged over the measured stretch) x steps / wall time: the measure of the engine's throughput that a smaller
time step does not change. Prints one JSON line per run and their ratio.
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np

from millsim.case import build_mill, load_case


def measure(case, spin, duration):
    model = build_mill(case)
    sim = model.sim
    sim.run(case.run.settle)
    model.start_rotation()
    sim.run(spin)
    counts = []
    sim.attach(lambda s: counts.append(len(s.state)), every=0.01)
    bk = model.breakage
    broken_before = bk.replacements if bk else 0
    s0, t0 = sim.step, time.perf_counter()
    sim.run(duration)
    wall = time.perf_counter() - t0
    steps = sim.step - s0
    n_mean = float(np.mean(counts)) if counts else float(len(sim.state))
    return {"breakage": bk is not None, "particles_mean": n_mean, "time_step_s": sim.time_step, "steps": steps,
            "wall_s": wall, "particle_steps_per_s": n_mean * steps / wall,
            "rocks_broken_while_timed": (bk.replacements - broken_before) if bk else 0,
            "rebuilds": sim.n_rebuilds}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("case", nargs="?", default=str(Path(__file__).parents[1] / "examples" / "breakage_demo.toml"))
    parser.add_argument("--spin", type=float, default=2.0)
    parser.add_argument("--measure", type=float, default=2.0)
    args = parser.parse_args()
    case = load_case(Path(args.case))
    if case.breakage is None:
        raise SystemExit(f"{args.case} has no [breakage] section")
    on = measure(case, args.spin, args.measure)
    print(json.dumps(on), flush=True)
    off = measure(case.with_overrides({"breakage": None}), args.spin, args.measure)
    print(json.dumps(off), flush=True)
    print(json.dumps({"on_over_off_particle_steps_per_s": on["particle_steps_per_s"] / off["particle_steps_per_s"]}))


if __name__ == "__main__":
    main()
