"""Skins side by side: one drum-slice case run with each of a few neighbour-list skins, timed in alternating windows.

    python benchmarks/skin_choice.py --case S --skins 1.0,0.75 --rounds 10

Each skin (in units of the smallest radius) gets a simulation of its own, built, settled and spun up as in
``drum_slice.py`` and then timed in windows that take turns, the order reversed every round, in one process; the
step loop's kernel timers split each window. Prints, per skin, the median ns per particle-step, the kernels'
medians, the steps a list lasted and the pairs listed per particle. The simulations part by round-off at the first
rebuild (the chunks are balanced by the pairs listed), so they compare in the mean, not state for state.

The simulation built first can run faster in one process than those built after it, so a comparison needs both
build orders (``--skins 1.0,0.75`` and ``--skins 0.75,1.0``).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import drum_slice  # noqa: E402

SCHEDULES = {"S": (0.3, 0.5, 0.02), "M": (0.1, 0.3, 0.01), "SAG": (0.3, 0.15, 0.01)}  # settle, spin, window (s)


def skins_argument(text):
    try:
        skins = [float(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--skins {text!r}: give skins in smallest radii, comma-separated (1.0,0.75)")
    if not skins or not all(np.isfinite(s) and s > 0.0 for s in skins) or len(set(skins)) != len(skins):
        raise argparse.ArgumentTypeError(f"--skins {text!r}: each skin must be > 0 and given once")
    return skins


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="S", choices=sorted(SCHEDULES))
    ap.add_argument("--skins", type=skins_argument, default=[1.0, 0.75],
                    help="skins in units of the smallest radius, built in this order")
    ap.add_argument("--rounds", type=int, default=10)
    ap.add_argument("--window", type=float, help="each timed window (s of simulated time; default by case)")
    args = ap.parse_args(argv)
    if args.rounds < 1:
        ap.error(f"--rounds = {args.rounds}: it must be >= 1")
    settle, spin, window = SCHEDULES[args.case]
    if args.window is not None:
        if not (args.window > 0.0 and np.isfinite(args.window)):
            ap.error(f"--window = {args.window}: it must be a finite time > 0 s")
        window = args.window
    sims = {}
    for f in args.skins:
        sim, omega, _ = drum_slice.build(args.case)
        sim.events.keep = False
        sim.requested_skin = f * float(sim.state.radius.min())
        sim.run(steps=1)
        sim.run(duration=settle)
        for w in range(len(sim.walls)):
            sim.set_wall_angular_speed(w, omega)
        sim.run(duration=spin)
        sims[f] = sim
        print(f"skin {f} r_min = {sim.skin * 1e3:.3f} mm: ready", flush=True)
    n = len(sims[args.skins[0]].state)
    totals = {f: [] for f in sims}
    split = {f: [] for f in sims}
    life = {f: [] for f in sims}
    for r in range(args.rounds):
        for f in (args.skins if r % 2 == 0 else args.skins[::-1]):
            sim = sims[f]
            s0, t0, b0 = sim.step, time.perf_counter(), sim.n_rebuilds
            before = sim.kernel_profile()
            sim.profile = True
            sim.run(duration=window)
            sim.profile = False
            per = 1e9 / ((sim.step - s0) * n)
            totals[f].append((time.perf_counter() - t0) * per)
            split[f].append({k: (v - before[k]) * per for k, v in sim.kernel_profile().items()})
            life[f].append((sim.step - s0) / max(sim.n_rebuilds - b0, 1))
    base = np.median(totals[args.skins[0]])
    for f, sim in sims.items():
        kernels = ", ".join(f"{k} {np.median([w[k] for w in split[f]]):.2f}" for k in split[f][0])
        print(f"case {args.case}, skin {f} r_min: median {np.median(totals[f]):.2f} ns per particle-step "
              f"({np.median(totals[f]) / base:.3f} of the first), a list every {np.median(life[f]):.1f} steps, "
              f"{sim._pairs.j.size / n:.2f} pairs listed per particle; per kernel (medians): {kernels}")


if __name__ == "__main__":
    main()
