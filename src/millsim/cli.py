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
    os.replace(tmp, path)


@app.command()
def run(
    output: Path = typer.Option(Path("millsim-results"), "--output", "-o", help="results folder"),
    simulated: float = typer.Option(3.0, help="simulated time, s"),
    warmup: float = typer.Option(1.5, help="time before power is averaged, s"),
    seed: int = typer.Option(12345, help="random seed of the starting charge"),
):
    """Run the embedded default case, a small lab ball mill slice, and write a results folder.

    Case files (TOML) are not read yet: the default case is a 300 mm x 50 mm periodic slice with 8
    lifters, 30 % filling of 10 mm steel balls, at 75 % of critical speed.
    """
    from millsim.mill import DrumSlice, PowerLogger

    if not simulated > warmup >= 0:
        raise typer.BadParameter(f"simulated = {simulated} s must exceed warmup = {warmup} s (>= 0)")
    case = DrumSlice(seed=seed)
    sim = case.build()
    power = PowerLogger()
    sim.attach(power, every=0.02)
    console.print(f"[bold]millsim {millsim.__version__}[/]: lab ball mill slice D = {case.diameter * 1000:.0f} mm, "
                  f"L = {case.length * 1000:.0f} mm, {case.n_balls()} balls of {case.ball_diameter * 1000:.0f} mm, "
                  f"{case.speed_fraction_critical:.0%} of critical ({case.angular_speed * 60 / (2 * math.pi):.1f} rpm)")
    t_wall = time.perf_counter()
    settle = 0.2
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.fields[info]}"),
                  TimeRemainingColumn(), console=console, transient=False) as progress:
        task = progress.add_task("simulating", total=settle + simulated, info="")
        sim.run(settle)
        case.start_rotation(sim)
        chunk = 0.1
        done = 0.0
        while done < simulated - 1e-12:
            step_t = min(chunk, simulated - done)
            t0 = time.perf_counter()
            s0 = sim.step
            sim.run(step_t)
            done += step_t
            rate = (sim.step - s0) / max(time.perf_counter() - t0, 1e-9)
            progress.update(task, completed=settle + done,
                            info=f"t = {sim.time:.2f} s, {rate:,.0f} steps/s, {len(sim.events):,} collisions")
    wall = time.perf_counter() - t_wall
    mean_w, se_w = power.mean_and_stderr(since=settle + warmup)
    summary = {
        "case": "default lab ball mill slice",
        "case_parameters": {k: v for k, v in asdict(case).items() if k != "extra"},
        "case_hash": hashlib.sha256(json.dumps(asdict(case), sort_keys=True).encode()).hexdigest()[:16],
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
    }
    output.mkdir(parents=True, exist_ok=True)
    _write_json_atomic(output / "summary.json", summary)
    _figures(output, power, sim, case, settle + warmup)
    table = Table(title="millsim run: summary", show_header=False)
    for label, value in [
        ("particles", f"{summary['n_particles']:,}"),
        ("time step", f"{sim.time_step:.3g} s"),
        ("simulated / wall time", f"{simulated:.2f} s / {wall:.1f} s"),
        ("net power (slice)", f"{mean_w:.1f} +/- {se_w:.1f} W"),
        ("net power per metre", f"{mean_w / case.length:.0f} W/m"),
        ("collisions", f"{len(sim.events):,}"),
        ("results", str(output)),
    ]:
        table.add_row(label, value)
    console.print(table)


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
