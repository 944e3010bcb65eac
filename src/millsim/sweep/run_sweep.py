"""A sweep run on Dask: every point a normal run in its own folder, resumable, one failure no stop, one table.

    DIR/sweep.toml          the sweep file as given
    DIR/points.json         each point's label, inputs and overrides (a later run of DIR must match it)
    DIR/points/p000/ ...    a results folder of ``millsim run`` per point (error.json where one failed)
    DIR/sweep.parquet       one row per point: inputs, status, key outputs (see :func:`sweep_table`)
    DIR/*.png               the figures (millsim.plots.sweep)
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

from millsim._validation import InputError
from millsim.sweep.design import base_case, input_columns, input_number, point_cases, sweep_points
from millsim.sweep.point import DONE, FAILED, PENDING, point_error, point_outputs, point_status, run_point


class SweepObserver:
    """Told how a sweep goes; the default says nothing (``millsim sweep`` shows a progress display)."""

    def started(self, n_points, n_to_run, workers):
        pass

    def progress(self, done, running, failed, left, seconds_left):
        pass

    def point_finished(self, label, status, wall_s, error=None):
        pass


@dataclass
class SweepResult:
    """A finished sweep: its table (a pandas DataFrame), its folder, and how many points ran now."""

    table: object
    folder: Path
    ran: int
    skipped: int
    failed: int

    @property
    def complete(self):
        return bool((self.table["status"] == DONE).all())


def _points_record(points):
    return [{"label": p.label, "inputs": p.inputs, "overrides": p.overrides} for p in points]


def _check_same_sweep(folder, points):
    """Refuse to mix two sweeps in one folder: the points already recorded there must be these points."""
    recorded = folder / "points.json"
    if not recorded.is_file():
        return
    before = json.loads(recorded.read_text())
    now = json.loads(json.dumps(_points_record(points)))
    for old, new in zip(before, now):
        if old != new:
            raise InputError(f"{str(folder)!r} holds another sweep: its point {old['label']} has overrides "
                             f"{old['overrides']}, this sweep's {new['overrides']}; choose another output folder")
    if len(before) != len(now):
        raise InputError(f"{str(folder)!r} holds another sweep of {len(before)} points (this one has {len(now)}); "
                         f"choose another output folder")


def run_sweep(spec, output, *, root=".", spec_text=None, client=None, observer=None, figures=True,
              connect_timeout_s=10.0):
    """Run every point of ``spec`` (a :class:`~millsim.sweep.spec.SweepSpec`) not yet done in ``output``;
    returns a :class:`SweepResult` and writes the table and figures.

    Points run on ``client`` (a ``distributed.Client``) if given, else as ``spec.cluster`` says: a scheduler's
    address (given ``connect_timeout_s`` to answer), or a LocalCluster here. Finished points are skipped; a
    point stopped halfway goes on from its checkpoint; a failed point is recorded with its error (and tried
    again by the next run of the sweep). Every point is checked against the base case before any runs.
    """
    from millsim.io.atomic import write_json_atomic, write_text_atomic

    observer = observer or SweepObserver()
    base = base_case(spec, root)
    points = sweep_points(spec)
    cases = point_cases(base, points)
    if client is None and not spec.cluster.scheduler:
        from millsim.sweep.cluster import local_layout

        local_layout(len(points), spec.cluster.workers, spec.cluster.threads_per_worker)  # refused before any run
    folder = Path(output)
    folder.mkdir(parents=True, exist_ok=True)
    _check_same_sweep(folder, points)
    if spec_text is not None:
        write_text_atomic(folder / "sweep.toml", spec_text)
    write_json_atomic(folder / "points.json", _points_record(points))
    point_dir = folder / "points"
    todo = [p for p in points if point_status(point_dir / p.label) != DONE]
    skipped = len(points) - len(todo)
    failed = 0
    if todo:
        failed = _run_on_dask(spec, len(points), todo, cases, point_dir, client, observer, connect_timeout_s)
    table = sweep_table(folder, points)
    write_table(table, folder / "sweep.parquet")
    if figures:
        from millsim.plots.sweep import plot_sweep

        plot_sweep(table, folder, title=spec.sweep.name)
    return SweepResult(table, folder, len(todo), skipped, failed)


def _run_on_dask(spec, n_points, todo, cases, point_dir, client, observer, connect_timeout_s):
    import distributed

    from millsim.sweep.cluster import sweep_client

    with sweep_client(spec.cluster, len(todo), client=client, connect_timeout_s=connect_timeout_s) as \
            (dask_client, threads):
        workers = len(dask_client.scheduler_info().get("workers", {})) or 1
        observer.started(n_points, len(todo), workers)
        futures = {}
        for p in todo:
            fut = dask_client.submit(run_point, cases[p.label], str(point_dir / p.label), threads,
                                     key=f"millsim-point-{p.label}-{time.time_ns()}", pure=False)
            futures[fut] = p
        done = failed = 0
        t_start = time.perf_counter()
        observer.progress(0, min(workers, len(todo)), 0, len(todo), None)
        for fut in distributed.as_completed(futures):
            p = futures[fut]
            try:
                outcome = fut.result()
            except Exception as err:  # the worker died (killed, out of memory): the point failed, the rest go on
                from millsim.io.atomic import write_json_atomic

                (point_dir / p.label).mkdir(parents=True, exist_ok=True)
                write_json_atomic(point_dir / p.label / "error.json",
                                  {"error": type(err).__name__, "message": str(err), "traceback": ""})
                outcome = {"status": FAILED, "error": f"{type(err).__name__}: {err}", "wall_s": None}
            done += 1
            if outcome["status"] == FAILED:
                failed += 1
            left = len(todo) - done
            elapsed = time.perf_counter() - t_start
            # points finish about `workers` at a time: the time left is the rate so far times the points left
            seconds_left = elapsed / done * left if left else 0.0
            observer.point_finished(p.label, outcome["status"], outcome["wall_s"], outcome.get("error"))
            observer.progress(done - failed, min(workers, left), failed, left, seconds_left)
    return failed


def sweep_table(folder, points):
    """One row per point: ``point``, ``status``, the varied fields (as numbers; their units in
    ``table.attrs["units"]``), the key outputs (:func:`~millsim.sweep.point.point_outputs`), ``folder`` and
    ``error``. Points not done have empty outputs."""
    import pandas as pd

    folder = Path(folder)
    inputs = input_columns(points)
    units = {}
    rows = []
    for p in points:
        where = folder / "points" / p.label
        status = point_status(where)
        row = {"point": p.label, "status": status}
        for name in inputs:
            value, unit = input_number(p.inputs.get(name))
            row[name] = value
            if unit:
                units[name] = unit
        if status == DONE:
            row.update(point_outputs(where))
        row["folder"] = str(Path("points") / p.label)
        row["error"] = point_error(where) if status == FAILED else None
        rows.append(row)
    table = pd.DataFrame(rows)
    units.update({c: u for c, u in _OUTPUT_UNITS.items() if c in table.columns})
    for c in table.columns:
        for prefix, u in (("collision_frequency_per_s.", "1/s"), ("E80_total_j.", "J")):
            if c.startswith(prefix):
                units[c] = u
    table.attrs["units"] = units
    table.attrs["inputs"] = inputs
    return table


_OUTPUT_UNITS = {"net_power_kw": "kW", "net_power_kw_stderr": "kW", "net_power_w_per_m": "W/m",
                 "drive_input_power_kw": "kW", "toe_angle_deg": "deg", "shoulder_angle_deg": "deg",
                 "speed_fraction_critical": "1", "simulated_s": "s", "warmup_s": "s", "wall_s": "s",
                 "breakage.qualified_mass_kg": "kg", "breakage.fines_kg": "kg"}


def write_table(table, path):
    """The table as Parquet (pyarrow), atomically; ``attrs`` (units, inputs) go into its metadata."""
    from millsim.io.atomic import atomic_path

    with atomic_path(path) as tmp:
        table.to_parquet(tmp, engine="pyarrow", index=False)


def read_table(folder):
    """The table of a sweep folder (``sweep.parquet``) as a pandas DataFrame."""
    import pandas as pd

    path = Path(folder) / "sweep.parquet"
    if not path.is_file():
        raise InputError(f"{str(folder)!r} has no sweep.parquet: is it the output folder of millsim sweep?")
    return pd.read_parquet(path)


__all__ = ["DONE", "FAILED", "PENDING", "SweepObserver", "SweepResult", "read_table", "run_sweep", "sweep_table",
           "write_table"]
