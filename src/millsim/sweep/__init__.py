"""Parameter studies: a base case varied over axes (grid, list or Latin hypercube), every point a normal run on
Dask (a LocalCluster here, or a cluster's scheduler), resumable, with one results table (Parquet) and figures.

    from millsim.sweep import load_sweep, run_sweep

    spec, root = load_sweep("examples/sweeps/demo.toml")
    result = run_sweep(spec, "results/sweep", root=root)
    print(result.table[["operation.speed", "charge.ball_filling", "net_power_kw"]])

``millsim sweep SWEEP.toml -o DIR`` is this with a progress display.
"""

from millsim.sweep.cluster import local_layout, sweep_client
from millsim.sweep.design import SweepPoint, base_case, point_seeds, sweep_points
from millsim.sweep.point import point_outputs, point_status, run_point
from millsim.sweep.run_sweep import SweepObserver, SweepResult, read_table, run_sweep, sweep_table, write_table
from millsim.sweep.spec import Axis, Cluster, SweepSpec, load_sweep

__all__ = ["Axis", "Cluster", "SweepObserver", "SweepPoint", "SweepResult", "SweepSpec", "base_case", "load_sweep",
           "local_layout", "point_outputs", "point_seeds", "point_status", "read_table", "run_point", "run_sweep",
           "sweep_client", "sweep_points", "sweep_table", "write_table"]
