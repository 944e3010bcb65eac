"""Two versions of millsim timed side by side in one process, on one state of a drum-slice case.

On a shared machine whose speed drifts within minutes, runs in separate processes compare the machine as much
as the code. Here both versions' packages are copied under two names (millsim_a, millsim_b, their imports
rewritten), each builds the same case with its own ``benchmarks/drum_slice.py``, settles and spins up, and then
both advance by the same window in turn (alternating which goes first) for a number of rounds; the states stay
bit for bit the same when the change should not move a number, which the script checks at the end.

    python benchmarks/versions_side_by_side.py OLD_CHECKOUT NEW_CHECKOUT --case SAG --rounds 12 --window 0.01

Each checkout is a repository root (its ``src/millsim`` and ``benchmarks/drum_slice.py`` are used). Prints the
ns per particle-step of each window and the medians; with ``--profile`` the windows run with the step loop's
per-kernel timers and each kernel's medians are printed too. With ``--rebuilds N`` each round times N
neighbour-list rebuilds of the state reached instead of a window (ns per particle and rebuild, the median of the
N), and the two lists are compared at the end. The first run compiles both copies (minutes).

The copy built second runs slower by a few per cent whatever it is (on this 2-core machine, case S, the same
code as both: 3.5 % on the medians, up to 15 % in late windows): run both orders and take
sqrt((b/a with OLD NEW) / (b/a with NEW OLD)) as NEW against OLD, which cancels it (VALIDATION.md, speed).
"""

from __future__ import annotations

import argparse
import re
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def _rename_imports(text, name):
    text = re.sub(r"\bfrom millsim(\.| import)", rf"from {name}\1", text)
    return re.sub(r"\bimport millsim\b", f"import {name} as millsim", text)


def copy_version(checkout, name, into):
    """``checkout``'s package as ``name`` and its drum-slice benchmark as ``drum_slice_<name>`` under ``into``."""
    checkout = Path(checkout)
    target = into / name
    shutil.copytree(checkout / "src" / "millsim", target, ignore=shutil.ignore_patterns("__pycache__"))
    for path in target.rglob("*.py"):
        path.write_text(_rename_imports(path.read_text(), name))
    bench = _rename_imports((checkout / "benchmarks" / "drum_slice.py").read_text(), name)
    (into / f"drum_slice_{name}.py").write_text(bench)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old", help="repository root of the first version")
    ap.add_argument("new", help="repository root of the second version")
    ap.add_argument("--case", default="SAG", choices=["S", "M", "SAG"])
    ap.add_argument("--settle", type=float, default=0.3, help="at rest (s)")
    ap.add_argument("--spin", type=float, default=0.15, help="at speed before the timed windows (s)")
    ap.add_argument("--window", type=float, default=0.01, help="each timed window (s of simulated time)")
    ap.add_argument("--rounds", type=int, default=12)
    ap.add_argument("--work", help="folder for the two copies (kept: their compiled kernels are cached there)")
    ap.add_argument("--profile", action="store_true",
                    help="run the windows with the step loop's per-kernel timers and print each kernel's medians")
    ap.add_argument("--rebuilds", type=int, default=0,
                    help="time this many neighbour-list rebuilds of the state per round instead of a window")
    args = ap.parse_args(argv)
    if args.rebuilds < 0:
        ap.error(f"--rebuilds = {args.rebuilds}: it must be >= 0 (0: time windows instead)")
    if args.rounds < 1:
        ap.error(f"--rounds = {args.rounds}: it must be >= 1")
    work = Path(args.work or tempfile.mkdtemp(prefix="millsim-versions-"))
    work.mkdir(parents=True, exist_ok=True)
    for checkout, name in ((args.old, "millsim_a"), (args.new, "millsim_b")):
        if not (work / name).exists():
            copy_version(checkout, name, work)
    sys.path.insert(0, str(work))
    import importlib

    sims = {}
    for name in ("millsim_a", "millsim_b"):
        bench = importlib.import_module(f"drum_slice_{name}")
        sim, omega, _ = bench.build(args.case)
        sim.events.keep = False
        sim.run(steps=1)
        sim.run(duration=args.settle)
        for w in range(len(sim.walls)):
            sim.set_wall_angular_speed(w, omega)
        sim.run(duration=args.spin)
        sims[name] = sim
        print(f"{name} ({args.old if name == 'millsim_a' else args.new}): {len(sim.state)} particles ready",
              flush=True)
    n = len(sims["millsim_a"].state)
    if args.rebuilds:
        _time_rebuilds(sims, n, args.rounds, args.rebuilds)
        return
    ns = {name: [] for name in sims}
    split = {name: [] for name in sims}
    for r in range(args.rounds):
        for name in (("millsim_a", "millsim_b") if r % 2 == 0 else ("millsim_b", "millsim_a")):
            sim = sims[name]
            s0, t0 = sim.step, time.perf_counter()
            before = sim.kernel_profile()
            sim.profile = args.profile
            sim.run(duration=args.window)
            sim.profile = False
            per = 1e9 / ((sim.step - s0) * n)
            ns[name].append((time.perf_counter() - t0) * per)
            split[name].append({k: (v - before[k]) * per for k, v in sim.kernel_profile().items()})
        print(f"round {r}: a {ns['millsim_a'][-1]:.2f}, b {ns['millsim_b'][-1]:.2f} ns per particle-step", flush=True)
    for name, v in ns.items():
        print(f"{name}: median {np.median(v):.2f}, least {min(v):.2f} ns per particle-step")
        if args.profile:
            kernels = ", ".join(f"{k} {np.median([w[k] for w in split[name]]):.2f}" for k in split[name][0])
            print(f"  per kernel (medians, ns per particle-step): {kernels}")
    a, b = sims["millsim_a"].state, sims["millsim_b"].state
    same = np.array_equal(a.position, b.position) and np.array_equal(a.velocity, b.velocity)
    print(f"positions and velocities bit for bit the same: {same} (largest position difference "
          f"{float(np.abs(a.position - b.position).max()):.3g} m)")


def _time_rebuilds(sims, n, rounds, per_round):
    """Rebuild each version's neighbour list ``per_round`` times in turn for ``rounds`` rounds (alternating which
    goes first) on the state they reached, and print the medians; the lists must come out the same."""
    ns = {name: [] for name in sims}
    for r in range(rounds):
        for name in (("millsim_a", "millsim_b") if r % 2 == 0 else ("millsim_b", "millsim_a")):
            times = []
            for _ in range(per_round):
                t0 = time.perf_counter()
                sims[name]._rebuild(in_run=True)  # the rebuild the step loop asks for, on an unchanged state
                times.append(time.perf_counter() - t0)
            ns[name].append(np.median(times) * 1e9 / n)
        print(f"round {r}: a {ns['millsim_a'][-1]:.1f}, b {ns['millsim_b'][-1]:.1f} ns per particle and rebuild",
              flush=True)
    for name, v in ns.items():
        print(f"{name}: median {np.median(v):.1f}, least {min(v):.1f} ns per particle and rebuild")
    ratios = np.array(ns["millsim_b"]) / np.array(ns["millsim_a"])
    print(f"b / a per round: median {np.median(ratios):.3f} (from {ratios.min():.3f} to {ratios.max():.3f})")
    a, b = sims["millsim_a"]._pairs, sims["millsim_b"]._pairs
    same = np.array_equal(a.start, b.start) and np.array_equal(a.j, b.j)
    print(f"neighbour lists the same: {same}")


if __name__ == "__main__":
    main()
