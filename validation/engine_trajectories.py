"""The engine's trajectories bit for bit: a guard for refactors and speed work that must not change a number.

Runs fixed scenarios and saves every particle array, the walls' loads and the sorted collision events; a
second run of other code is compared entry by entry with ``--compare``. The scenarios: case S of the
drum-slice benchmark (lifter mesh, LIGGGHTS-like options), a SAG mix of 100 mm balls and 8-100 mm rocks
(mesh, Coulomb cap, absolute wall rolling), and every normal law x rolling law with a spinning cylinder and
a tilted plane across a periodic seam. Runs that go unstable (the soft hysteretic EPSD charges do) are
saved where they stopped: that too must repeat exactly.

    python validation/engine_trajectories.py before.npz       # on the old code
    python validation/engine_trajectories.py after.npz        # on the new code
    python validation/engine_trajectories.py --compare before.npz after.npz

Same machine and thread count for both: the parallel force sums are chunked by thread.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

ARRAYS = ("position", "velocity", "angular_velocity", "force", "torque", "radius", "particle_id")
WALL_LOADS = ("wall_force", "wall_torque", "wall_impulse", "wall_angular_impulse", "wall_work")


def _dump(out, tag, sim):
    for name in ARRAYS:
        out[f"{tag}_{name}"] = getattr(sim.state, name).copy()
    for name in WALL_LOADS:
        out[f"{tag}_{name}"] = getattr(sim, name).copy()
    ev = sim.events.to_array()
    out[f"{tag}_events"] = ev[np.lexsort((ev[:, 1], ev[:, 0], ev[:, 3]))] if len(ev) else ev
    out[f"{tag}_count"] = np.array([sim.step, sim.n_rebuilds, len(sim.events)])
    print(tag, sim.step, "steps", sim.n_rebuilds, "rebuilds", len(sim.events), "events", flush=True)


def run_scenarios(path):
    import drum_slice as ds

    from millsim.dem import ContactModel, Cylinder, Materials, Plane, Simulation, SimulationUnstable

    out = {}
    sim, omega, _ = ds.build("S")
    sim.run(0.03)
    sim.set_wall_angular_speed(0, omega)
    sim.run(0.03)
    _dump(out, "S", sim)

    ds.OPTIONS.update(wall_rolling="absolute", tangential_cap="coulomb")
    sim, omega, _ = ds.build("SAG")
    sim.run(0.01)
    sim.set_wall_angular_speed(0, omega)
    sim.run(0.01)
    _dump(out, "SAG", sim)

    rng = np.random.default_rng(4)
    for normal in ("linear", "hysteretic", "hertz"):
        for rolling in ("none", "cdt", "epsd", "epsd2"):
            mats = Materials().add("a", 2700, 1e8, 0.3).add("b", 7800, 2e8, 0.25).add("w", 7800, 2e11, 0.3)
            mats.set_pair("a", "a", 0.5, 0.4, 0.05).set_pair("a", "b", 0.6, 0.3, 0.02).set_pair("b", "b", 0.7, 0.2, 0.1)
            mats.set_pair("a", "w", 0.4, 0.5, 0.05).set_pair("b", "w", 0.5, 0.5, 0.03)
            sim = Simulation(mats, ContactModel(normal, rolling=rolling), gravity=(0, -9.81, 0), periodic_z=(0, 0.1))
            sim.add_wall(Cylinder(0.15, "w", angular_speed=4.0))
            sim.add_wall(Plane((0, -0.1, 0), (0, 1, 0.2), "w"))
            g = np.stack(np.meshgrid(np.linspace(-0.1, 0.1, 8), np.linspace(-0.05, 0.1, 6),
                                     np.linspace(0.0, 0.075, 4)), -1).reshape(-1, 3)
            g = g[np.hypot(g[:, 0], g[:, 1]) < 0.13]
            r = rng.uniform(0.004, 0.009, len(g))
            half = len(g) // 2
            sim.add_particles(g[:half], r[:half], "a", velocities=rng.normal(0, 0.5, (half, 3)))
            sim.add_particles(g[half:], r[half:], "b", particle_type=1)
            try:
                sim.run(0.08)
            except SimulationUnstable:
                print(f"{normal}-{rolling}: unstable, saved where it stopped")
            _dump(out, f"{normal}_{rolling}", sim)
    np.savez_compressed(path, **out)


def compare(a_path, b_path):
    a, b = np.load(a_path), np.load(b_path)
    bad = 0
    for k in a.files:
        if k not in b.files:
            print("missing", k)
            bad += 1
            continue
        x, y = a[k], b[k]
        if x.shape != y.shape or not np.array_equal(x, y, equal_nan=True):
            print("differs:", k, x.shape, y.shape, np.max(np.abs(x - y)) if x.shape == y.shape else "shape")
            bad += 1
    print(f"{len(a.files) - bad} of {len(a.files)} arrays identical")
    return bad == 0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("paths", nargs="+")
    ap.add_argument("--compare", action="store_true", help="compare two saved runs")
    args = ap.parse_args(argv)
    if args.compare:
        return 0 if compare(*args.paths) else 1
    run_scenarios(args.paths[0])
    return 0


if __name__ == "__main__":
    sys.exit(main())
