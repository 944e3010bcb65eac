"""The ``millsim`` command."""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
import time
from dataclasses import asdict
from pathlib import Path

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

import millsim

app = typer.Typer(add_completion=False, help="millsim: DEM, energy spectra and breakage for tumbling mills.")
console = Console()


def _write_json_atomic(path: Path, data):
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        json.dump(data, f, indent=2)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)


@app.command()
def run(
    output: Path = typer.Option(Path("millsim-results"), "--output", "-o", help="results folder"),
    simulated: float = typer.Option(4.6, help="simulated time after settling, s"),
    warmup: float = typer.Option(1.5, help="time before power and spectra are collected, s"),
    seed: int = typer.Option(12345, help="random seed of the starting charge"),
    record_events: bool = typer.Option(False, "--record-events",
                                       help="also stream every collision to events.h5 (for `millsim spectra`)"),
    vtk_every: float = typer.Option(0.1, help="ParaView frames every this many simulated seconds (0: none)"),
):
    """Run the embedded default case, a small lab ball mill slice, and write a results folder.

    Case files (TOML) are not read yet: the default case is a 300 mm x 50 mm periodic slice with 8
    lifters, 30 % filling of 10 mm steel balls, at 75 % of critical speed. After the warm-up the
    power is averaged and collision energy spectra are collected over whole revolutions.
    """
    from millsim.mill import DrumSlice, PowerLogger
    from millsim.spectra import SpectraRecorder

    if not simulated > warmup >= 0:
        raise typer.BadParameter(f"simulated = {simulated} s must exceed warmup = {warmup} s (>= 0)")
    if not vtk_every >= 0:
        raise typer.BadParameter(f"--vtk-every = {vtk_every}: it must be >= 0 (s; 0 writes no frames)")
    case = DrumSlice(seed=seed)
    sim = case.build()
    power = PowerLogger()
    sim.attach(power, every=0.02)
    if vtk_every > 0:
        from millsim.io import VTKFrameWriter

        sim.attach(VTKFrameWriter(output / "vtk"), every=vtk_every)
    console.print(f"[bold]millsim {millsim.__version__}[/]: lab ball mill slice D = {case.diameter * 1000:.0f} mm, "
                  f"L = {case.length * 1000:.0f} mm, {case.n_balls()} balls of {case.ball_diameter * 1000:.0f} mm, "
                  f"{case.speed_fraction_critical:.0%} of critical ({case.angular_speed * 60 / (2 * math.pi):.1f} rpm)")
    period = 2 * math.pi / case.angular_speed
    n_rev = int((simulated - warmup) / period)
    batch = period
    if n_rev < 1:
        # a quick look: one batch of what there is, said plainly
        batch, n_rev = simulated - warmup, 1
        console.print(f"[yellow]note[/]: {batch:.3g} s after the warm-up is less than one revolution "
                      f"({period:.3g} s); the spectra cover that part-revolution only")
    output.mkdir(parents=True, exist_ok=True)
    case_dict = {k: v for k, v in asdict(case).items() if k != "extra"}
    case_hash = hashlib.sha256(json.dumps(asdict(case), sort_keys=True).encode()).hexdigest()[:16]
    t_wall = time.perf_counter()
    settle = 0.2
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.fields[info]}"),
                  TimeRemainingColumn(), console=console, transient=False) as progress:
        task = progress.add_task("simulating", total=settle + simulated, info="")

        def advance(steps):
            chunk = max(1, int(round(0.1 / sim.time_step)))
            while steps > 0:
                n = min(chunk, steps)
                t0, s0 = time.perf_counter(), sim.step
                sim.run(steps=n)
                steps -= n
                rate = (sim.step - s0) / max(time.perf_counter() - t0, 1e-9)
                progress.update(task, completed=sim.time,
                                info=f"t = {sim.time:.2f} s, {rate:,.0f} steps/s, {len(sim.events):,} collisions")

        advance(int(round(settle / sim_time_step(sim))))
        case.start_rotation(sim)
        advance(int(round(warmup / sim.time_step)))
        recorder = SpectraRecorder(sim, batch, mill_radius=case.diameter / 2,
                                   store=output / "events.h5" if record_events else None,
                                   attrs=dict(case="default lab ball mill slice", case_hash=case_hash, seed=seed))
        advance(recorder.steps_for_batches(n_rev))
        spectra = recorder.finish()
        advance(int(round((settle + simulated - sim.time) / sim.time_step)))
    wall = time.perf_counter() - t_wall
    mean_w, se_w = power.mean_and_stderr(since=settle + warmup)
    from millsim.spectra import spectra_summary, write_spectra_netcdf, write_spectra_summary

    write_spectra_netcdf(spectra, output / "spectra.nc")
    write_spectra_summary(spectra, output / "spectra_summary.json")
    headline = spectra_summary(spectra)
    summary = {
        "case": "default lab ball mill slice",
        "case_parameters": case_dict,
        "case_hash": case_hash,
        "millsim_version": millsim.__version__,
        "seed": seed,
        "n_particles": len(sim.state),
        "time_step_s": sim.time_step,
        "simulated_s": simulated,
        "warmup_s": warmup,
        "wall_s": wall,
        "speed_fraction_critical": case.speed_fraction_critical,
        "net_power_w": mean_w,
        "net_power_w_stderr": se_w,
        "net_power_w_per_m": mean_w / case.length,
        "collisions": len(sim.events),
        "dissipated_energy_j": sim.events.dissipated_energy,
        "spectra_revolutions": int(spectra.attrs["n_batches"]),
        "energy_balance": headline["energy_balance"],
        "collision_frequency_per_s": {k: v["collision_frequency_per_s"] for k, v in headline["contact_classes"].items()},
        "E80_total_j": {k: v["E80_total_j"] for k, v in headline["contact_classes"].items()},
    }
    _write_json_atomic(output / "summary.json", summary)
    _figures(output, power, sim, case, settle + warmup)
    from millsim.plots.spectra import plot_class_spectra

    plot_class_spectra(spectra, output / "energy_spectra.png")
    table = Table(title="millsim run: summary", show_header=False)
    for label, value in [
        ("particles", f"{summary['n_particles']:,}"),
        ("time step", f"{sim.time_step:.3g} s"),
        ("simulated / wall time", f"{simulated:.2f} s / {wall:.1f} s"),
        ("net power (slice)", f"{mean_w:.1f} +/- {se_w:.1f} W"),
        ("net power per metre", f"{mean_w / case.length:.0f} W/m"),
        ("collisions", f"{len(sim.events):,}"),
        ("spectra", f"{summary['spectra_revolutions']} revolutions, dissipation / net power = "
                    f"{summary['energy_balance']:.3f}"),
        ("ball-ball E80 (total)", f"{summary['E80_total_j'].get('ball-ball') or float('nan'):.3g} J"),
        ("results", str(output)),
    ]:
        table.add_row(label, value)
    console.print(table)


def sim_time_step(sim):
    """The simulation's time step, setting the engine up if it is not yet (s)."""
    sim.run(steps=0)
    return sim.time_step


def _figures(output, power, sim, case, since):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(6, 3.5), constrained_layout=True)
    ax.plot(power.time, power.power_w, lw=1)
    ax.axvline(since, color="0.5", ls="--", lw=0.8, label="averaging starts")
    ax.set(xlabel="time (s)", ylabel="net power of the slice (W)", title="power trace")
    ax.legend()
    fig.savefig(output / "power_trace.png", dpi=120)
    plt.close(fig)
    st = sim.state
    speed = np.linalg.norm(st.velocity, axis=1)
    fig, ax = plt.subplots(figsize=(5, 5), constrained_layout=True)
    sc = ax.scatter(st.position[:, 0], st.position[:, 1], c=speed, s=6, cmap="viridis")
    from millsim.geometry import lifter_liner_profile

    prof = lifter_liner_profile(case.diameter, case.n_lifters, case.lifter_height, case.lifter_width)
    angle = sim.wall_angle(0)
    c, s = np.cos(angle), np.sin(angle)
    prof = prof @ np.array([[c, s], [-s, c]])
    ax.fill(np.r_[prof[:, 0], prof[0, 0]], np.r_[prof[:, 1], prof[0, 1]], fill=False, ec="k", lw=1)
    ax.set_aspect("equal")
    ax.set(xlabel="x (m)", ylabel="y (m)", title=f"charge at t = {sim.time:.2f} s")
    fig.colorbar(sc, ax=ax, label="speed (m/s)")
    fig.savefig(output / "charge_snapshot.png", dpi=120)
    plt.close(fig)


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
    collision frequency and E80 side by side (seed 000 Figures 5 and 6).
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
