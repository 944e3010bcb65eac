"""The wall kernel with each near particle's mesh triangles listed at the rebuild, against the grid-cell search,
on one state of a mill case, alternately in one invocation.

    python benchmarks/mesh_triangle_lists.py [CASE.toml] [--until 1.0] [--window 0.05] [--rounds 2]

The case (default examples/sag_34x17ft_slice_seed001.toml) runs to ``--until`` s of simulated time; that state is
kept in memory and, for each round, run ``--window`` s more with the lists on and then off
(``Simulation.mesh_triangle_lists``), each from the same state, with the step loop's per-kernel timers (ns per
particle-step). Prints one JSON line per run and whether the two ended at the same positions, bit for bit.
"""

import argparse
import json
import pickle
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from drum_slice import profile_window  # noqa: E402

from millsim.case import load_case  # noqa: E402
from millsim.run import MillRun  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case", nargs="?", default=str(ROOT / "examples" / "sag_34x17ft_slice_seed001.toml"))
    ap.add_argument("--until", type=float, default=1.0, help="simulated time of the state compared (s)")
    ap.add_argument("--window", type=float, default=0.05, help="simulated time of each timed run (s)")
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args(argv)
    if not (args.until > 0 and args.window > 0 and args.rounds >= 1):
        ap.error("--until and --window must be > 0 s and --rounds >= 1")
    run = MillRun(load_case(args.case).with_overrides({"run.vtk_every": "0 s"}))
    run.advance(until=args.until)
    state = pickle.dumps(run.simulation)
    final = {}
    for k in range(args.rounds):
        for lists in (True, False):
            sim = pickle.loads(state)
            sim.events.keep = False
            sim.mesh_triangle_lists = lists
            sim._rebuild()
            table = profile_window(sim, args.window)
            final[lists] = sim.state.position.copy()
            print(json.dumps({"round": k, "mesh_triangle_lists": lists, "n_particles": len(sim.state),
                              "near_wall": int(sim._wall_contacts.near.size), "kernel_profile": table}), flush=True)
    print(json.dumps({"same_positions": bool(np.array_equal(final[True], final[False]))}))


if __name__ == "__main__":
    main()
