"""Where a sweep's points run: a Dask LocalCluster on this machine, or a running scheduler (a cluster).

On this machine ``workers`` processes each run one point at a time with ``threads_per_worker`` Numba threads,
and workers x threads never exceeds the cores: two Numba-parallel processes that share a core slow each other
by far more than the core's share. A cluster is reached by the address of its scheduler (``dask scheduler``
and ``dask worker --nthreads 1`` in job scripts, or dask-jobqueue's SLURMCluster / PBSCluster: see
docs/sweeps.md); there each worker's Numba threads are its own business (NUMBA_NUM_THREADS).
"""

from __future__ import annotations

import contextlib
import logging
import os

from millsim._validation import InputError


def available_cores():
    """The cores this process may use (its CPU affinity where the system tells it)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def local_layout(n_points, workers=None, threads_per_worker=None, cores=None):
    """(workers, Numba threads per worker) for ``n_points`` on ``cores`` cores: by default as many one-thread
    workers as points and cores allow (independent runs scale better than the threads of one run), the
    cores left over shared out as threads. Refuses a layout that would oversubscribe the cores."""
    cores = cores or available_cores()
    if workers is None:
        workers = max(1, min(n_points, cores if threads_per_worker is None else cores // threads_per_worker))
    if threads_per_worker is None:
        threads_per_worker = max(1, cores // workers)
    if workers * threads_per_worker > cores:
        raise InputError(f"cluster.workers = {workers} x cluster.threads_per_worker = {threads_per_worker} is "
                         f"invalid: it needs {workers * threads_per_worker} cores and this machine has {cores}; "
                         f"Numba-parallel runs that share cores slow each other down by far more than their share")
    return workers, threads_per_worker


@contextlib.contextmanager
def sweep_client(cluster, n_points, client=None, connect_timeout_s=10.0):
    """A ``distributed.Client`` for the sweep, and the Numba threads each point should take (None: the worker's
    own setting). ``client`` given: used as it is. ``cluster.scheduler`` named: connected to, or an InputError
    that says it cannot be reached. Otherwise a LocalCluster is started here and closed afterwards."""
    try:
        import distributed
    except ImportError:
        raise InputError("sweeps run on Dask distributed, which is not installed: pip install distributed") from None
    if client is not None:
        yield client, cluster.threads_per_worker
        return
    if cluster.scheduler:
        try:
            remote = distributed.Client(cluster.scheduler, timeout=connect_timeout_s)
        except (OSError, TimeoutError, ValueError) as err:  # ValueError: not an address at all
            raise InputError(f"cluster.scheduler = {cluster.scheduler!r}: cannot reach a Dask scheduler there "
                             f"({type(err).__name__}: {err}); nothing was run") from None
        try:
            yield remote, cluster.threads_per_worker
        finally:
            remote.close()
        return
    workers, threads = local_layout(n_points, cluster.workers, cluster.threads_per_worker)
    env = {"NUMBA_NUM_THREADS": str(threads), "OMP_NUM_THREADS": str(threads), "OPENBLAS_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1"}
    if "NUMBA_THREADING_LAYER" in os.environ:
        env["NUMBA_THREADING_LAYER"] = os.environ["NUMBA_THREADING_LAYER"]
    local = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                     dashboard_address=None, silence_logs=logging.CRITICAL, env=env)
    try:
        with distributed.Client(local) as here:
            yield here, threads
    finally:
        local.close()
