"""The ``millsim`` command."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

import millsim
from millsim.run.observers import RunObserver, progress_text

app = typer.Typer(add_completion=False, help="millsim: DEM, energy spectra and breakage for tumbling mills.")
console = Console()
_LOG_LINE_EVERY_S = 60.0  # wall seconds between plain progress lines when the output is not a terminal


class _ConsoleObserver(RunObserver):
    """A live progress bar on a terminal; elsewhere (nohup, batch queues) a plain progress line a minute."""

    def __init__(self):
        self.progress_bar = self.task = None
        self._last_line = time.perf_counter()

    def started(self, run):
        self._last_line = time.perf_counter()
        if self.progress_bar is not None:
            self.task = self.progress_bar.add_task("simulating", total=run.end_time, info="",
                                                   completed=run.simulation.time)

    def progress(self, run, steps_per_second):
        info = progress_text(run, steps_per_second)
        if self.task is not None:
            self.progress_bar.update(self.task, completed=run.simulation.time, info=info)
        if not console.is_terminal and time.perf_counter() - self._last_line >= _LOG_LINE_EVERY_S:
            sim = run.simulation
            left = (run.end_time - sim.time) / max(steps_per_second * sim.time_step, 1e-12)
            console.print(f"{info}, of {run.end_time:g} s; about {left / 60:.0f} min left", soft_wrap=True)
            self._last_line = time.perf_counter()

    def message(self, level, text):
        colour = {"note": "yellow", "warning": "red"}.get(level)
        console.print(f"[{colour}]{level}[/]: {text}" if colour else text, soft_wrap=True)


@app.command()
def run(
    case_file: Path = typer.Argument(None, help="case file (TOML); none: the embedded lab ball mill"),
    output: Path = typer.Option(Path("millsim-results"), "--output", "-o", help="results folder"),
    simulated: float = typer.Option(None, help="simulated time after settling, s (default: the case's run.simulated)"),
    warmup: float = typer.Option(None, help="time before power and spectra are collected, s (default: run.warmup)"),
    seed: int = typer.Option(None, help="random seed of the starting charge (default: run.seed)"),
    record_events: bool = typer.Option(False, "--record-events",
                                       help="also stream every collision to events.h5 (for `millsim spectra`)"),
    vtk_every: float = typer.Option(None, help="ParaView frames every this many simulated seconds (0: none)"),
    show_default: bool = typer.Option(False, "--show-default", help="print the embedded default case and stop"),
    resume: Path = typer.Option(None, "--resume", help="continue the run of this results folder from its checkpoint"),
    stop_at: float = typer.Option(None, "--stop-at", help="stop (checkpoint kept) once the simulated time reaches "
                                                         "this many s; resume later with --resume"),
):
    """Run a case file (or the embedded lab ball mill) and write a results folder.

    The charge settles at rest, the mill starts, and after the warm-up the net power is averaged
    and collision energy spectra are collected over whole revolutions. The folder gets the resolved
    case (case.toml, every default filled in), summary.json, spectra.nc, figures and ParaView frames.
    """
    from millsim._validation import InputError
    from millsim.case import default_case_text, load_case
    from millsim.run import MillRun

    if stop_at is not None and not (stop_at > 0 and math.isfinite(stop_at)):
        raise typer.BadParameter(f"--stop-at = {stop_at}: it must be a simulated time > 0 (s)")
    if show_default:
        typer.echo(default_case_text(), nl=False)  # plain: rich would wrap long lines and break the TOML
        return
    observer = _ConsoleObserver()
    if resume is not None:
        try:
            mill_run = MillRun.resume(resume, observer)
        except InputError as err:
            raise typer.BadParameter(str(err), param_hint="--resume") from None
        console.print(f"[bold]millsim {millsim.__version__}[/]: resuming {mill_run.case.name} at "
                      f"t = {mill_run.simulation.time:.3f} s from {resume / 'checkpoint.pkl'}")
        _advance(mill_run, observer, stop_at)
        return
    try:
        case = load_case(case_file) if case_file is not None else load_case(default_case_text())
    except InputError as err:
        raise typer.BadParameter(str(err), param_hint="CASE_FILE") from None
    options = dict(simulated=simulated, warmup=warmup, vtk_every=vtk_every)
    overrides = {f"run.{k}": f"{v!r} s" for k, v in options.items() if v is not None}
    if seed is not None:
        overrides["run.seed"] = seed
    if record_events:
        overrides["run.record_events"] = True
    if overrides:
        try:
            case = case.with_overrides(overrides)
        except InputError as err:
            given = [k.removeprefix("run.").replace("_", "-") for k in overrides]
            raise typer.BadParameter(f"{err} (from --{'/--'.join(given)})") from None
    try:
        mill_run = MillRun(case, output, observer=observer,
                           case_file=str(case_file) if case_file is not None else "(embedded default)")
    except InputError as err:
        raise typer.BadParameter(str(err), param_hint="CASE_FILE") from None
    sim, model = mill_run.simulation, mill_run.model
    omega = abs(case.angular_speed())
    console.print(f"[bold]millsim {millsim.__version__}[/]: {case.name}: D = {case.mill.diameter * 1000:.0f} mm, "
                  f"simulated L = {model.length * 1000:.0f} mm, {len(sim.state):,} particles, "
                  f"{case.speed_fraction_critical():.0%} of critical ({omega * 60 / (2 * math.pi):.1f} rpm)")
    _advance(mill_run, observer, stop_at)


def _advance(mill_run, observer, stop_at):
    """Advance the run (to ``stop_at`` or the end) under a progress display; exit 2 if unstable, 3 if stopped."""
    from millsim.dem.simulation import SimulationUnstable

    output = mill_run.output
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.fields[info]}"),
                  TimeRemainingColumn(), console=console, transient=False) as progress:
        observer.progress_bar = progress
        try:
            finished = mill_run.advance(until=stop_at)
        except SimulationUnstable as err:
            progress.stop()
            console.print(f"[bold red]stopped[/]: {err}\nThe power trace up to here is in "
                          f"{output / 'timeseries.nc'}.")
            raise typer.Exit(code=2) from None
    if not finished:
        console.print(f"stopped at t = {mill_run.simulation.time:.3f} s as asked (--stop-at); "
                      + (f"continue with: millsim run --resume {output}" if mill_run.case.run.checkpoint_every
                         else "no checkpoint (run.checkpoint_every is off)"))
        raise typer.Exit(code=3)
    result = mill_run.result()
    _print_summary(result, output)
    return result


def _print_summary(result, output):
    summary, checks, rs = result.summary, result.summary.model_cross_checks, result.case.run
    toe, shoulder = result.toe_shoulder_rad
    table = Table(title="millsim run: summary", show_header=False)
    for label, value in [
        ("particles", f"{summary.n_particles:,} (J_b = {summary.ball_filling:.3f}, ore {summary.ore_filling:.3f})"),
        ("time step", f"{summary.time_step_s:.3g} s"),
        ("simulated / wall time", f"{rs.simulated:.2f} s / {summary.wall_s:.1f} s"),
        ("net power (simulated length)", f"{summary.net_power_w:.1f} +/- {summary.net_power_w_stderr:.1f} W"),
        ("net power per metre", f"{summary.net_power_w_per_m:.0f} W/m"),
        ("net power (whole mill)", f"{summary.net_power_kw:.3g} +/- {summary.net_power_kw_stderr:.2g} kW"),
        ("toe / shoulder", f"{math.degrees(toe):.0f} / {math.degrees(shoulder):.0f} deg (ccw from horizontal); "
                           f"Morrell {checks['morrell_toe_deg']:.0f} / {checks['morrell_shoulder_deg']:.0f}"),
        ("Morrell C-model", f"net {checks['morrell_net_kw']:.3g} kW, to the charge (k P_net) "
                            f"{checks['morrell_charge_power_kw']:.3g} kW, gross {checks['morrell_gross_kw']:.3g} kW; "
                            f"DEM / k P_net = {checks['dem_over_morrell_charge_power']:.3f}"),
        *([("Austin SAG", f"{checks['austin_sag_kw']:.3g} kW")] if "austin_sag_kw" in checks else []),
        *([("Austin ball mill", f"{checks['austin_ball_mill_kw']:.3g} kW")] if "austin_ball_mill_kw" in checks
          else []),
        *([("Bond/Rowland", f"{checks['bond_rowland_kw']:.3g} kW")] if "bond_rowland_kw" in checks else []),
        ("Hogg-Fuerstenau (DEM angle)", f"{checks['hogg_fuerstenau_kw']:.3g} kW"),
        *([("drive input (losses)", f"{summary.drive_input_power_kw:.3g} kW")]
          if summary.drive_input_power_kw is not None else []),
        ("steady state", "not reached" if summary.steady_state_at_s is None
         else f"from t = {summary.steady_state_at_s:.2f} s"),
        ("collisions", f"{summary.collisions:,}"),
        ("spectra", f"{summary.spectra_revolutions} revolutions, dissipation / net power = "
                    f"{summary.energy_balance:.3f}"),
        ("ball-ball E80 (total)", f"{summary.E80_total_j.get('ball-ball') or float('nan'):.3g} J"),
        *_breakage_rows(result.breakage_summary),
        ("results", str(output)),
    ]:
        table.add_row(label, value)
    console.print(table)


def _breakage_rows(b):
    """Summary lines of breakage inside the DEM (none without it)."""
    if b is None:
        return []
    return [
        ("breakage", f"{b['breakage_events']:,} rocks broken into {b['fragments_inserted']:,} fragments, "
                     f"{b['damage_events']:,} damaging collisions, {b['worn_out_rocks']} rocks worn out"),
        ("qualified mass", f"{b['qualified_mass_kg']:.3g} kg below {b['qualified_size_m'] * 1e3:g} mm "
                           f"(fines {b['fines_kg']:.3g} kg, abraded {b['abraded_kg']:.3g} kg, waiting for a place "
                           f"{b['pending_fragment_kg']:.3g} kg)"),
        ("mass balance", f"{b['mass_balance_relative_error']:.1e} (rocks + pending + fines against the mass in)"),
    ]


@app.command()
def schema():
    """Print the JSON Schema of case files."""
    from millsim.case import case_json_schema

    print(json.dumps(case_json_schema(), indent=2))


@app.command()
def spectra(
    results: list[Path] = typer.Argument(..., help="results folder(s) of runs made with --record-events"),
    energy_split: str = typer.Option("stiffness", help="energy share of each body: stiffness or mass"),
    size_classes_mm: str = typer.Option("", help="size class edges in mm, comma separated (default: sqrt2 series)"),
    compare: Path = typer.Option(None, help="with several folders: write comparison figures with this file stem"),
):
    """Compute collision energy spectra from the collision records of existing runs (events.h5).

    Writes spectra.nc, spectra_summary.json and energy_spectra.png into each folder; with
    several folders and --compare, the spectra of all runs on one plot and their power,
    collision frequency and E80 side by side (Tavares & Carvalho Figures 5 and 6).
    """
    from millsim._validation import InputError
    from millsim.plots.spectra import plot_class_spectra, plot_cumulative_spectra, plot_run_comparison, \
        plot_specific_power
    from millsim.spectra import SizeClasses, spectra_from_store, spectra_summary, write_spectra_netcdf, \
        write_spectra_summary

    classes = None
    if size_classes_mm.strip():
        try:
            edges = [float(x) for x in size_classes_mm.split(",")]
        except ValueError:
            raise typer.BadParameter(f"--size-classes-mm {size_classes_mm!r}: give numbers separated by commas")
        try:
            classes = SizeClasses.from_mm(edges)
        except InputError as err:
            raise typer.BadParameter(f"--size-classes-mm: {err}") from None
    runs = {}
    for folder in results:
        store = folder / "events.h5"
        if not store.exists():
            raise typer.BadParameter(f"{folder} holds no collision records (events.h5): run `millsim run "
                                     "--record-events` to record them")
        try:
            radius = json.loads((folder / "summary.json").read_text())["case_parameters"]["diameter"] / 2
        except (OSError, KeyError, ValueError):
            radius = None
        try:
            ds = spectra_from_store(store, size_classes=classes, energy_split=energy_split, mill_radius=radius)
        except InputError as err:
            raise typer.BadParameter(str(err)) from None
        write_spectra_netcdf(ds, folder / "spectra.nc")
        write_spectra_summary(ds, folder / "spectra_summary.json")
        plot_class_spectra(ds, folder / "energy_spectra.png")
        if float(ds.holdup_kg.sel(kind="rock").sum()) > 0:
            plot_specific_power(ds, folder / "specific_power.png")
        runs[folder.name or str(folder)] = ds
        head = spectra_summary(ds)
        console.print(f"{folder}: {head['n_batches']} batches, net power {head['net_power_w']:.2f} W, "
                      f"dissipation / net power {head['energy_balance']:.3f}")
    if compare is not None:
        plot_cumulative_spectra(runs, compare.with_name(compare.stem + "_spectra.png"))
        plot_run_comparison(runs, compare.with_name(compare.stem + "_runs.png"))


def _pbm_case(folder):
    """The case of a results folder, with the embedded batch [pbm] section when it has none."""
    from millsim.case import load_case
    from millsim.pbm.mill import with_default_pbm

    case_file = folder / "case.toml"
    if not case_file.is_file():
        raise typer.BadParameter(f"{folder} is not a millsim results folder (no case.toml)", param_hint="DIR")
    case = load_case(case_file)
    if case.pbm is None:
        case = with_default_pbm(case)
        console.print("the case has no \\[pbm] section: using the embedded batch grinding one "
                      "(millsim simulate --show-default shows it)")
    return case


def _run_and_report_pbm(case, spectra_ds, net_power_w, output):
    from millsim.pbm import run_pbm

    try:
        result = run_pbm(case, spectra_ds, net_power_w=net_power_w, observer=_ConsoleObserver())
    except RuntimeError as err:  # the integrator or the steady state failed: say so, no traceback
        console.print(f"[bold red]stopped[/]: {err}")
        raise typer.Exit(code=2) from None
    result.to_folder(output)
    _print_pbm(result, output)
    return result


def _print_pbm(result, output):
    s = result.summary
    t = result.trajectory
    g = t.grid
    sizes = [x for x in (2.0, 1.0, 0.5, 0.25, 0.125, 0.075) if g.lower_mm[-2] < x < g.upper_mm[0]]
    psd = Table(title=f"hold-up size distribution against time ({s['mode']})")
    psd.add_column("time (min)")
    for x in sizes:
        psd.add_column(f"% < {x:g} mm", justify="right")
    psd.add_column("P80 (mm)", justify="right")
    import numpy as np

    from millsim.plots.pbm import _passing

    edges = np.asarray(g.upper_mm)
    for k, time_s in enumerate(t.times_s):
        passing = _passing(t.holdup_kg[k].sum(axis=(0, 2)))
        row = [f"{time_s / 60:.3g}"]
        for x in sizes:
            row.append(f"{np.interp(np.log(x), np.log(edges[::-1]), passing[::-1]):.1f}")
        row.append(f"{s['p80_mm_by_time'][k]:.3g}")
        psd.add_row(*row)
    console.print(psd)
    table = Table(title="millsim population balance: summary", show_header=False)
    rows = [("classes", f"{s['size_classes']} sizes x {s['energy_classes']} fracture-energy classes x "
                        f"{len(s['components'])} component(s)"),
            ("mass balance", f"{s['mass_balance_relative_error']:.1e} (relative)"),
            ("hold-up at the end", f"{s['holdup_kg']:.4g} kg"),
            ("P80", f"{s['feed_p80_mm']:.3g} mm -> {s['product_p80_mm']:.3g} mm"),
            ("net power (DEM)", "n/a" if s["net_power_kw"] is None else f"{s['net_power_kw']:.3g} kW"),
            ("specific energy", "n/a" if s["specific_energy_kwh_per_t"] is None
             else f"{s['specific_energy_kwh_per_t']:.3g} kWh/t"),
            ("throughput", "batch" if s["throughput_t_per_h"] is None else f"{s['throughput_t_per_h']:.4g} t/h"),
            ("steady state", "n/a (batch)" if s["steady_state_reached"] is None
             else ("reached" if s["steady_state_reached"] else "not reached")),
            ("results", str(output))]
    if s.get("breakage_rate_features"):  # AG/SAG mills: the apparent breakage rates against seed 000's Figure 8
        features = s["breakage_rate_features"]
        failing = [f["feature"] for f in features if not f["holds"]]
        rows.insert(-1, ("Figure 8's rate features", f"{len(features) - len(failing)} of {len(features)} hold"
                         + (f" (not: {'; '.join(failing)})" if failing else "")))
    for label, value in rows:
        table.add_row(label, value)
    console.print(table)


def _run_cycle(case, output, observer, cycle=None):
    from millsim._validation import InputError
    from millsim.dem.simulation import SimulationUnstable
    from millsim.pbm.cycle import GrindingCycle

    try:
        cycle = cycle or GrindingCycle(case, output)
        console.print(f"[bold]millsim {millsim.__version__}[/]: {case.name}: the DEM <-> population balance cycle "
                      f"({cycle.approach}: stretches of {cycle.stretch_s:g} s, tolerance {cycle.tolerance:.0%}, at "
                      f"most {cycle.max_dem_runs} DEM runs)")
        result = cycle.run(observer)
    except InputError as err:
        raise typer.BadParameter(str(err)) from None
    except RuntimeError as err:
        console.print(f"[bold red]stopped[/]: {err}\nThe cycle so far is in {output / 'cycle.pkl'}.")
        raise typer.Exit(code=2) from None
    except SimulationUnstable as err:
        console.print(f"[bold red]stopped[/]: {err}\nGo on after a fix with: millsim simulate --resume {output}")
        raise typer.Exit(code=2) from None
    _print_pbm(result, output)


@app.command()
def pbm(
    results: Path = typer.Argument(..., help="results folder of a `millsim run` (case.toml, spectra.nc, summary.json)"),
    output: Path = typer.Option(None, "--output", "-o", help="where to write (default: the results folder)"),
):
    """Run the population balance on the spectra of an existing run (its case's [pbm] section).

    Writes pbm_summary.json, pbm.nc and the population-balance figures; prints the size
    distribution against time.
    """
    from millsim._validation import InputError
    from millsim.spectra import read_spectra_netcdf

    if not (results / "spectra.nc").is_file():
        raise typer.BadParameter(f"{results} holds no spectra.nc: run `millsim run` first", param_hint="DIR")
    try:
        case = _pbm_case(results)
        ds = read_spectra_netcdf(results / "spectra.nc")
        summary = json.loads((results / "summary.json").read_text())
        _run_and_report_pbm(case, ds, summary["net_power_kw"] * 1e3, output or results)
    except InputError as err:
        raise typer.BadParameter(str(err)) from None


@app.command()
def simulate(
    case_file: Path = typer.Argument(None, help="case file with a [pbm] section; none: the embedded batch "
                                                "ball-mill grinding case"),
    output: Path = typer.Option(Path("millsim-simulate"), "--output", "-o", help="results folder"),
    show_default: bool = typer.Option(False, "--show-default", help="print the embedded case and stop"),
    resume: Path = typer.Option(None, "--resume", help="go on with the DEM <-> MPBM cycle checkpointed in this "
                                                        "folder (cycle.pkl)"),
    approach: str = typer.Option("dynamic", "--approach", help="the cycle: 'dynamic' marches the population "
                                 "balance in time; 'steady' solves its steady state after each DEM run"),
):
    """Grinding prediction: the DEM of the case, its spectra, then the population balance.

    A ball mill (balls only in the DEM, the ore sub-DEM) needs one DEM run: its spectra do not depend
    on the ore hold-up (Tavares & Carvalho 2009). A mill with DEM-size rocks (charge.ore_filling > 0)
    runs the DEM <-> MPBM cycle: the DEM charge is rebuilt from the hold-up whenever it has moved, to
    steady state. Prints the size distribution against time and a summary.
    """
    if resume is not None:
        from millsim._validation import InputError
        from millsim.pbm.cycle import GrindingCycle

        try:
            cycle = GrindingCycle.resume(resume)
        except InputError as err:
            raise typer.BadParameter(str(err), param_hint="--resume") from None
        _run_cycle(cycle.case, resume, _ConsoleObserver(), cycle)
        return
    from millsim._validation import InputError
    from millsim.case import default_grinding_case_text, load_case
    from millsim.run import MillRun

    if show_default:
        typer.echo(default_grinding_case_text(), nl=False)
        return
    try:
        case = load_case(case_file) if case_file is not None else load_case(default_grinding_case_text())
    except InputError as err:
        raise typer.BadParameter(str(err), param_hint="CASE_FILE") from None
    if case.pbm is None:
        raise typer.BadParameter("the case has no [pbm] section (see millsim simulate --show-default)",
                                 param_hint="CASE_FILE")
    observer = _ConsoleObserver()
    if case.charge.ore_filling > 0:
        from millsim.pbm.cycle import GrindingCycle

        try:
            cycle = GrindingCycle(case, output, approach=approach)
        except InputError as err:
            raise typer.BadParameter(str(err), param_hint="--approach") from None
        _run_cycle(case, output, observer, cycle)
        return
    try:
        mill_run = MillRun(case, output, observer=observer,
                           case_file=str(case_file) if case_file is not None else "(embedded grinding case)")
    except InputError as err:
        raise typer.BadParameter(str(err), param_hint="CASE_FILE") from None
    console.print(f"[bold]millsim {millsim.__version__}[/]: {case.name}: DEM of {len(mill_run.simulation.state):,} "
                  f"bodies, then the population balance ({case.pbm.mode}, {case.pbm.duration / 60:.3g} min)")
    result = _advance(mill_run, observer, None)
    try:
        _run_and_report_pbm(case, result.spectra, result.summary.net_power_kw * 1e3, output)
    except InputError as err:
        raise typer.BadParameter(str(err)) from None


class _SweepProgress:
    """Points done, running and failed, and the time left, on a progress bar (a plain line per point elsewhere)."""

    def __init__(self, bar):
        self.bar, self.task = bar, None

    def started(self, n_points, n_to_run, workers):
        self.task = self.bar.add_task("points", total=n_to_run, info=f"on {workers} worker(s)")

    def progress(self, done, running, failed, left, seconds_left):
        eta = "" if seconds_left is None else f", about {seconds_left / 60:.1f} min left"
        self.bar.update(self.task, completed=done + failed,
                             info=f"{done} done, {running} running, {failed} failed, {left} to go{eta}")

    def point_finished(self, label, status, wall_s, error=None):
        took = "" if wall_s is None else f" in {wall_s:.0f} s"
        if status == "failed":
            console.print(f"[red]{label} failed[/]{took}: {error}", soft_wrap=True)
        elif not console.is_terminal:
            console.print(f"{label} done{took}")


@app.command()
def sweep(
    sweep_file: Path = typer.Argument(..., help="sweep file (TOML): a base case, axes, a design (see docs/sweeps.md)"),
    output: Path = typer.Option(Path("millsim-sweep"), "--output", "-o", help="sweep folder (run again to resume)"),
    workers: int = typer.Option(None, help="local worker processes (default: the sweep file's, else min(points, "
                                           "cores))"),
    threads: int = typer.Option(None, help="Numba threads per worker (default: cores // workers)"),
    scheduler: str = typer.Option(None, help="address of a running Dask scheduler (a cluster) instead of local "
                                             "workers"),
    figures: bool = typer.Option(True, help="write the sweep's figures"),
):
    """Run every point of a sweep (a base case over axes of case fields) on Dask, each point a normal run in
    DIR/points/, and write the table DIR/sweep.parquet and figures. Run it again on the same folder to go on:
    finished points are skipped, points stopped halfway resume from their checkpoints, failed ones run again."""
    from millsim._validation import InputError
    from millsim.sweep import load_sweep, run_sweep

    try:
        spec, root = load_sweep(sweep_file)
    except InputError as err:
        raise typer.BadParameter(str(err), param_hint="SWEEP_FILE") from None
    spec = _with_cluster_options(spec, workers=workers, threads_per_worker=threads, scheduler=scheduler)
    console.print(f"[bold]millsim {millsim.__version__}[/]: sweep {spec.sweep.name or sweep_file.name} "
                  f"({spec.sweep.design}) into {output}")
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.fields[info]}"),
                  console=console, transient=False) as progress:
        try:
            result = run_sweep(spec, output, root=root, spec_text=sweep_file.read_text(),
                               observer=_SweepProgress(progress), figures=figures)
        except InputError as err:
            progress.stop()
            console.print(f"[bold red]error[/]: {err}", soft_wrap=True)
            raise typer.Exit(code=1) from None
    table = result.table
    inputs = table.attrs.get("inputs", [])
    shown = Table(title=f"millsim sweep: {len(table)} points ({result.ran} run now, {result.skipped} done before)")
    for column in ["point", "status", *inputs, "net_power_kw", "toe_angle_deg", "shoulder_angle_deg"]:
        if column in table.columns:
            shown.add_column(column, overflow="fold")
    for _, row in table.iterrows():
        shown.add_row(*[_cell(row[c.header]) for c in shown.columns])
    console.print(shown)
    console.print(f"table: {output / 'sweep.parquet'}; each point's results: {output / 'points'}")
    if result.failed:
        console.print(f"[red]{result.failed} point(s) failed[/]: see their error.json; run the sweep again to retry")
        raise typer.Exit(code=4)


def _with_cluster_options(spec, **options):
    """``spec`` with its [cluster] changed by the command-line options given (workers, threads, scheduler)."""
    from pydantic import ValidationError

    from millsim.sweep import Cluster

    given = {k: v for k, v in options.items() if v is not None}
    if not given:
        return spec
    try:
        cluster = Cluster.model_validate({**spec.cluster.model_dump(), **given})
    except ValidationError as err:
        e = err.errors()[0]
        name = {"threads_per_worker": "threads"}.get(str(e["loc"][0]), str(e["loc"][0]))
        raise typer.BadParameter(f"--{name} = {e.get('input')!r} is invalid: {e['msg']}") from None
    return spec.model_copy(update={"cluster": cluster})


def _cell(value):
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return f"{value:.4g}" if isinstance(value, float) else str(value)


@app.command("sweep-plot")
def sweep_plot(
    folder: Path = typer.Argument(..., help="a sweep folder (millsim sweep -o DIR)"),
    output: str = typer.Argument(..., help="the column to plot, e.g. net_power_kw or collision_frequency_per_s."
                                           "ball-ball"),
    against: str = typer.Option(..., "--against", "-x", help="the input on the x axis, e.g. operation.speed"),
    group: str = typer.Option(None, "--group", "-g", help="one line per value of this input"),
    figure: Path = typer.Option(None, "--figure", "-f", help="the PNG to write (default: DIR/sweep_OUTPUT.png)"),
):
    """Plot any output of a sweep's table against any input."""
    from millsim._validation import InputError
    from millsim.plots.sweep import plot_output_against_input
    from millsim.sweep import read_table

    path = figure or folder / f"sweep_{output.replace('.', '_')}.png"
    try:
        plot_output_against_input(read_table(folder), output, against, path, group=group)
    except InputError as err:
        raise typer.BadParameter(str(err)) from None
    console.print(f"wrote {path}")


@app.command()
def calibrate(
    calibration_file: Path = typer.Argument(..., help="calibration file (TOML): the lab test, its measured value, "
                                                      "the coefficient's range, the set-up and the materials"),
    output: Path = typer.Option(Path("millsim-calibration"), "--output", "-o", help="results folder"),
    workers: int = typer.Option(None, help="local worker processes (default: the file's, else 2 or the cores)"),
    scheduler: str = typer.Option(None, help="address of a running Dask scheduler instead of local workers"),
):
    """Find the contact coefficient that makes a virtual lab test (rebound on an inclined plate: restitution;
    fastened balls on a tilting plate: ball-plate friction; an assembly of particles in a light ring sliding on a
    tilting plate: particle-plate friction; the angle of repose of a
    heap from a lifted tube: particle-particle friction) reproduce a measured value, by a bracketed search whose
    runs go to Dask in parallel; write calibration.json, calibrated.toml (a fragment for a case file) and a
    figure."""
    from millsim._validation import InputError
    from millsim.calibration import TargetOutOfRange, calibrate as run_calibration, load_calibration

    try:
        spec, materials = load_calibration(calibration_file)
    except InputError as err:
        raise typer.BadParameter(str(err), param_hint="CALIBRATION_FILE") from None
    spec = _with_cluster_options(spec, workers=workers, scheduler=scheduler)
    test = spec.virtual_test()
    console.print(f"[bold]millsim {millsim.__version__}[/]: calibrating {spec.test.kind} ({test.output}, measured "
                  f"{spec.test.measured}) over {spec.test.low:g}-{spec.test.high:g}, tolerance {spec.test.tolerance:g}")

    def on_round(points):
        console.print("  " + ", ".join(f"{x:.4f} -> {y * (1000 if test.unit == 'm' else 1):.4g}"
                                       f"{' mm' if test.unit == 'm' else ' ' + test.unit}" for x, y in points))

    try:
        result = run_calibration(spec, materials, output=output, on_round=on_round)
    except TargetOutOfRange as err:
        console.print(f"[bold red]out of range[/]: {err}", soft_wrap=True)
        raise typer.Exit(code=1) from None
    except InputError as err:
        console.print(f"[bold red]error[/]: {err}", soft_wrap=True)
        raise typer.Exit(code=1) from None
    s = result.search
    scale, shown = (1000, "mm") if test.unit == "m" else (1, test.unit)
    console.print(f"{result.sought} of {' - '.join(spec.test.pair)} = [bold]{s.coefficient:.4f}[/] (bracket "
                  f"{s.bracket[0]:.4f}-{s.bracket[1]:.4f}, {s.n_runs} runs in {s.rounds} rounds); a check run there "
                  f"gives {result.check.value * scale:.4g} {shown} against {s.target * scale:.4g} {shown} measured")
    console.print(f"wrote {output / 'calibrated.toml'}, {output / 'calibration.json'}, {output / 'calibration.png'}")


@app.command()
def ores():
    """List the ores of the breakage library and their sources."""
    from millsim.breakage import list_ores, load_ore

    table = Table(title="ore library")
    table.add_column("name")
    table.add_column("source")
    for name in list_ores():
        table.add_row(name, load_ore(name).ore.source)
    console.print(table)


@app.command()
def version():
    """Print the millsim version."""
    console.print(millsim.__version__)


if __name__ == "__main__":
    app()
