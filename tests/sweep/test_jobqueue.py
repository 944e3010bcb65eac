"""A sweep on a dask-jobqueue cluster, the route docs/sweeps.md gives for SLURM and PBS: its jobs are run here as
local processes by dask-jobqueue's own LocalCluster (the same job script and worker start-up as a batch queue's,
with no queue), and each point gives the numbers of the point run alone."""

import dask
import pytest

from millsim.run import run_case
from millsim.sweep import base_case, load_sweep, run_sweep, sweep_points

from .conftest import summary_numbers

jobqueue = pytest.importorskip("dask_jobqueue.local")
distributed = pytest.importorskip("distributed")

SWEEP = """
[sweep]
name = "jobqueue sweep"
seed = 9
[[axes]]
field = "operation.speed"
values = ["70 %Nc", "80 %Nc"]
[overrides]
"mill.slice_length" = "30 mm"
"run.settle" = "0.1 s"
"run.warmup" = "0.05 s"
"run.simulated" = "0.15 s"
"run.vtk_every" = "0 s"
"run.figures" = false
[cluster]
threads_per_worker = 1
"""


def test_a_sweep_on_dask_jobqueue_workers_gives_each_point_as_run_alone(tmp_path, monkeypatch, one_thread):
    spec, root = load_sweep(SWEEP)
    points = sweep_points(spec)
    # one job a worker, one core and one Numba thread each, as docs/sweeps.md's SLURMCluster example per process.
    # The local jobs run the job script's command without a shell, so the thread count comes from the environment
    # they inherit instead of the example's job_script_prologue.
    monkeypatch.setenv("NUMBA_NUM_THREADS", "1")
    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    # dask's scheduler setting as it was before, once the client is gone: a closed jobqueue client leaves it on
    # "dask.distributed", and xarray's netCDF writer then asks for a client that no longer exists
    with dask.config.set(scheduler=dask.config.get("scheduler", "threads")):
        cluster = jobqueue.LocalCluster(cores=1, processes=1, memory="2GB", silence_logs="error",
                                        dashboard_address=None)
        try:
            assert "--nthreads 1" in cluster.job_script()
            cluster.scale(jobs=2)
            with distributed.Client(cluster) as client:
                client.wait_for_workers(2, timeout=120)
                result = run_sweep(spec, tmp_path / "sweep", root=root, client=client, figures=False)
        finally:
            cluster.close()
    assert (result.ran, result.skipped, result.failed) == (2, 0, 0)
    assert list(result.table["status"]) == ["done", "done"]

    for k, point in enumerate(points):
        alone = tmp_path / f"alone{k}"
        run_case(base_case(spec, root).with_overrides(point.overrides), output=alone)
        assert summary_numbers(tmp_path / "sweep" / "points" / point.label) == summary_numbers(alone), point.label
