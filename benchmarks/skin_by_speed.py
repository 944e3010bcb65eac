"""How much later the neighbour list would need rebuilding with a skin per particle set by its speed (offline).

The list holds every pair closer than r_i + r_j + skin and is rebuilt once some particle has moved skin / 2: in a
mill the few fastest bodies (the cataracting stream) set that for all. With a skin per particle s_i set at the
build, a pair is listed within r_i + r_j + (s_i + s_j) / 2 and the list holds until some particle has moved s_i / 2
(two particles that each moved less than half their skin cannot close a gap of (s_i + s_j) / 2). This script
builds a drum-slice case (``benchmarks/drum_slice.py``), settles and spins it up, and from a few moments of the run
steps on without rebuilding the list, recording for the rule

    s_i = clip(2 T dt |v_i|, skin, cap skin)    (T: the interval aimed at, steps; v_i at the build)

after how many steps some particle would have moved half its skin, against the uniform skin's (and against the
exact two-particle bound, the two largest displacements reaching the skin), and how many more pairs the list
would hold (counted with scipy's cKDTree). The engine itself is not changed: it only says whether the scheme pays.

    python benchmarks/skin_by_speed.py --case S --spin 1.7 --starts 3
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

sys.path.insert(0, str(Path(__file__).resolve().parent))
import drum_slice  # noqa: E402


def listed_pairs(pos, reach, zlo, lz):
    """Pairs closer than reach_i + reach_j, z periodic over [zlo, zlo + lz)."""
    p = pos.copy()
    p[:, 2] = np.mod(p[:, 2] - zlo, lz)
    p[:, :2] -= p[:, :2].min(axis=0)
    tree = cKDTree(p, boxsize=[1e9, 1e9, lz])
    cand = tree.query_pairs(2.0 * reach.max(), output_type="ndarray")
    d = p[cand[:, 0]] - p[cand[:, 1]]
    d[:, 2] -= lz * np.round(d[:, 2] / lz)
    return int(np.sum(np.sqrt((d * d).sum(axis=1)) < reach[cand[:, 0]] + reach[cand[:, 1]]))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", choices=sorted(drum_slice.CASES), default="S")
    ap.add_argument("--settle", type=float, default=0.3, help="settling at rest (s)")
    ap.add_argument("--spin", type=float, default=1.7, help="spin-up before the first moment sampled (s)")
    ap.add_argument("--starts", type=int, default=3, help="moments sampled, 40 steps apart")
    ap.add_argument("--steps", type=int, default=120, help="steps followed from each moment")
    ap.add_argument("--intervals", type=int, nargs="+", default=[20, 30, 40], help="T of the rule (steps)")
    ap.add_argument("--cap", type=float, default=2.0, help="largest skin, in units of the uniform skin")
    args = ap.parse_args(argv)
    for name in ("settle", "spin"):
        if not getattr(args, name) >= 0.0:
            ap.error(f"--{name} {getattr(args, name)!r} is invalid: it must be >= 0 s")
    if args.starts < 1 or args.steps < 1 or min(args.intervals) < 1 or not args.cap >= 1.0:
        ap.error("--starts, --steps and --intervals must be >= 1, and --cap >= 1")

    sim, omega, _ = drum_slice.build(args.case)
    sim.events.keep = False
    sim.run(args.settle)
    sim.set_wall_angular_speed(0, omega)
    sim.run(args.spin)
    skin, dt = sim.skin, sim.time_step
    zlo, zhi = sim.periodic_z
    print(f"case {args.case}: {len(sim.state)} particles, skin {1e3 * skin:.2f} mm, time step {dt:.3g} s, "
          f"from t = {sim.time:.3f} s")
    for start in range(args.starts):
        sim.run(steps=40)
        st = sim.state
        x0 = st.position.copy()
        speed = np.linalg.norm(st.velocity, axis=1)
        n_uniform = listed_pairs(x0, st.radius + 0.5 * skin, zlo, zhi - zlo)
        skins = {t: np.clip(2.0 * t * dt * speed, skin, args.cap * skin) for t in args.intervals}
        first = dict.fromkeys(["uniform", "two largest", *skins])
        for step in range(1, args.steps + 1):
            sim.run(steps=1)
            step_d = sim.state.position - x0
            step_d[:, 2] -= (zhi - zlo) * np.round(step_d[:, 2] / (zhi - zlo))  # a rebuild wraps z into the box
            moved = np.linalg.norm(step_d, axis=1)
            if first["uniform"] is None and moved.max() > 0.5 * skin:
                first["uniform"] = step
            if first["two largest"] is None and np.partition(moved, -2)[-2:].sum() > skin:
                first["two largest"] = step
            for t, s in skins.items():
                if first[t] is None and np.any(moved > 0.5 * s):
                    first[t] = step
        print(f"t = {sim.time:.3f} s: speed median {np.median(speed):.2f}, 90th percentile "
              f"{np.quantile(speed, 0.9):.2f}, largest {speed.max():.2f} m/s; {n_uniform} pairs listed; rebuild after "
              f"{first['uniform']} steps (uniform skin), {first['two largest']} (two largest displacements)")
        for t, s in skins.items():
            ratio = listed_pairs(x0, st.radius + 0.5 * s, zlo, zhi - zlo) / n_uniform
            print(f"   T {t}, cap {args.cap:g}: rebuild after {first[t]} steps, {ratio:.3f}x the pairs, "
                  f"{100 * np.mean(s > skin):.1f} % of the particles with a wider skin")


if __name__ == "__main__":
    main()
