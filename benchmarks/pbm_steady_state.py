"""Time of the population balance at the issue's size: 30 sizes x 20 fracture-energy classes x 2 components.

    python benchmarks/pbm_steady_state.py

Synthetic stressing (beds below the DEM cut, bodies above it, abrasion), a feed and a grate with pebble
ports; prints the time to build the rate matrices, to solve the steady state directly and to integrate
600 s of the dynamics, with the mass balance of the integration.
"""

import time

import numpy as np

from millsim.breakage import load_ore
from millsim.pbm import (Environment, Feed, GrateDischarge, OreBreakage, PbmGrid, PopulationBalance, Stressing,
                         SurfaceBreakage, build_operators, sqrt2_size_edges_mm)


def main():
    ore = OreBreakage.from_ore(load_ore("seed002-sag-ore"))
    grid = PbmGrid(tuple(sqrt2_size_edges_mm(150.0, 150.0 / 2**14.5)), components=("soft", "hard"), dem_cut_mm=12.0)
    C, N, J = grid.shape
    L = 60
    energy = np.broadcast_to(np.geomspace(0.1, 1000.0, L), (C, N, L)).copy()
    freq = np.broadcast_to(np.geomspace(1000.0, 1.0, L), (C, N, L)).copy()
    dem = grid.dem_size[None, :, None]
    env = Environment((Stressing("body", freq * 1e-4 * dem, energy, "rocks"),
                       Stressing("bed", freq * 1e-3 * ~dem, energy, "beds")),
                      SurfaceBreakage(np.repeat(np.where(grid.dem_size, 1e-4, 0.0)[None, :], C, axis=0)))
    t0 = time.perf_counter()
    ops = build_operators(grid, [ore, ore], env)
    t1 = time.perf_counter()
    fractions = np.zeros((C, N))
    fractions[:, :6] = 1.0 / 6.0
    pb = PopulationBalance(ops, Feed(10.0, (0.5, 0.5), fractions), GrateDischarge(0.01, 1.0, 12.0, 40.0, 0.1))
    w = pb.steady_state()
    t2 = time.perf_counter()
    traj = pb.integrate(pb.initial_state(size_fractions=fractions, mass_kg=100.0), 600.0)
    t3 = time.perf_counter()
    print(f"grid {C} x {N} x {J} = {grid.n_states} states")
    print(f"rate matrices: {t1 - t0:.2f} s; steady state: {t2 - t1:.2f} s (hold-up {w.sum():.1f} kg); "
          f"600 s of dynamics: {t3 - t2:.2f} s, mass balance {traj.mass_balance_relative_error:.1e}")


if __name__ == "__main__":
    main()
