"""The ``millsim`` command."""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

import millsim

app = typer.Typer(add_completion=False, help="millsim: DEM, energy spectra and breakage for tumbling mills.")
console = Console()
_LOG_LINE_EVERY_S = 60.0  # wall seconds between plain progress lines when the output is not a terminal


def _write_text_atomic(path: Path, text: str):
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)


def _write_json_atomic(path: Path, data):
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        json.dump(data, f, indent=2)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)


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
    from millsim.case import build_mill, default_case_text, load_case
    from millsim.mill import PowerLogger

    if stop_at is not None and not (stop_at > 0 and math.isfinite(stop_at)):
        raise typer.BadParameter(f"--stop-at = {stop_at}: it must be a simulated time > 0 (s)")
    if show_default:
        typer.echo(default_case_text(), nl=False)  # plain: rich would wrap long lines and break the TOML
        return
    if resume is not None:
        from millsim.io.checkpoint import read_checkpoint

        try:
            state = read_checkpoint(resume / "checkpoint.pkl", millsim.__version__)
        except InputError as err:
            raise typer.BadParameter(str(err), param_hint="--resume") from None
        state.output = resume
        console.print(f"[bold]millsim {millsim.__version__}[/]: resuming {state.case.name} at "
                      f"t = {state.model.sim.time:.3f} s from {resume / 'checkpoint.pkl'}")
        _advance_run(state, stop_at)
        return
    try:
        case = load_case(case_file) if case_file is not None else load_case(default_case_text())
    except InputError as err:
        raise typer.BadParameter(str(err), param_hint="CASE_FILE") from None
    overrides = {k: v for k, v in dict(simulated=simulated, warmup=warmup, seed=seed, vtk_every=vtk_every).items()
                 if v is not None}
    if record_events:
        overrides["record_events"] = True
    if overrides:
        from pydantic import ValidationError

        try:
            case.run = type(case.run).model_validate(case.run.model_dump() | overrides, context={"si": True})
        except ValidationError as err:
            msg = "; ".join(e["msg"].removeprefix("Value error, ") for e in err.errors())
            raise typer.BadParameter(f"{msg} (from --{'/--'.join(k.replace('_', '-') for k in overrides)})") \
                from None
    rs = case.run
    try:
        model = build_mill(case)
    except InputError as err:
        raise typer.BadParameter(str(err), param_hint="CASE_FILE") from None
    sim = model.sim
    sim.events.keep = False  # the recorder bins collisions as they come: memory does not grow with time
    power = PowerLogger(model.drum_walls)
    sim.attach(power, every=rs.power_every)
    if rs.vtk_every:
        from millsim.io import VTKFrameWriter

        sim.attach(VTKFrameWriter(output / "vtk"), every=rs.vtk_every)
    phi = case.speed_fraction_critical()
    omega = abs(case.angular_speed())
    console.print(f"[bold]millsim {millsim.__version__}[/]: {case.name}: D = {case.mill.diameter * 1000:.0f} mm, "
                  f"simulated L = {model.length * 1000:.0f} mm, {len(sim.state):,} particles, {phi:.0%} of critical "
                  f"({omega * 60 / (2 * math.pi):.1f} rpm)")
    period = 2 * math.pi / omega
    output.mkdir(parents=True, exist_ok=True)
    resolved = case.resolved_toml()
    case_hash = hashlib.sha256(resolved.encode()).hexdigest()[:16]
    _write_text_atomic(output / "case.toml", resolved)
    state = _RunState(case=case, case_file=str(case_file) if case_file is not None else "(embedded default)",
                      case_hash=case_hash, model=model, power=power, period=period,
                      output=output, next_checkpoint=rs.checkpoint_every or 0.0)
    _advance_run(state, stop_at)


def _advance_run(state, stop_at=None):
    """Run the phases left (settle, warm-up, recording, tail), checkpointing, then write the results."""
    from millsim.dem.simulation import SimulationUnstable
    from millsim.io.checkpoint import write_checkpoint
    from millsim.mill.charge_motion import ChargeShape, VelocityField, warmed_up
    from millsim.spectra import SpectraRecorder

    case, model, rs = state.case, state.model, state.case.run
    sim, output = model.sim, state.output
    can_checkpoint = rs.checkpoint_every is not None
    t_wall = last_line = time.perf_counter()
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.fields[info]}"),
                  TimeRemainingColumn(), console=console, transient=False) as progress:
        task = progress.add_task("simulating", total=rs.settle + rs.simulated, info="", completed=sim.time)
        while state.phase < 4:
            if state.steps_left is None:  # entering a phase
                dt = sim_time_step(sim)
                if state.phase == 0:
                    state.steps_left = int(round(rs.settle / dt))
                elif state.phase == 1:
                    model.start_rotation(case.spin_up_time())
                    state.rotation_started_at = sim.time
                    auto = rs.warmup == "auto"
                    state.steps_left = int(round((rs.warmup_max if auto else rs.warmup) / dt))
                elif state.phase == 2:
                    state.warmup_s = sim.time - state.rotation_started_at
                    _plan_recording(state)
                    d_max = float(2 * sim.state.radius.max())
                    r_tips = case.mill.diameter / 2 - (case.liner.height if case.liner.type in ("lifters", "wave")
                                                       else 0.0)
                    state.shape = ChargeShape(max(0.0, r_tips - 2 * d_max), case.mill.diameter / 2,
                                              clockwise=case.operation.direction == "clockwise")
                    every = min(0.05, state.period / 20)
                    sim.attach(state.shape, every=every)
                    state.velocity = VelocityField(case.mill.diameter / 2, model.length, n=40)
                    sim.attach(state.velocity, every=every)
                    state.recorder = SpectraRecorder(sim, state.batch, mill_radius=case.mill.diameter / 2,
                                                     store=output / "events.h5" if rs.record_events else None,
                                                     attrs=dict(case=case.name, case_hash=state.case_hash,
                                                                seed=rs.seed))
                    state.steps_left = state.recorder.steps_for_batches(state.n_rev)
                else:
                    state.spectra = state.recorder.finish()
                    state.recorder = None
                    state.steps_left = int(round((rs.settle + rs.simulated - sim.time) / dt))
            chunk = max(1, int(round(0.1 / sim.time_step)))
            while state.steps_left > 0:
                n = min(chunk, state.steps_left)
                t0, s0 = time.perf_counter(), sim.step
                try:
                    sim.run(steps=n)
                except SimulationUnstable as err:
                    progress.stop()
                    _write_partial(state)
                    console.print(f"[bold red]stopped[/]: {err}\nThe power trace up to here is in "
                                  f"{output / 'timeseries.nc'}.")
                    raise typer.Exit(code=2) from None
                state.steps_left -= n
                if state.phase == 1 and rs.warmup == "auto" and warmed_up(
                        state.power.time, state.power.com, state.power.power_w,
                        state.rotation_started_at + case.spin_up_time(), state.period / 2, 0.01 * case.mill.diameter):
                    state.steps_left = 0
                    state.warmup_steady = True
                rate = (sim.step - s0) / max(time.perf_counter() - t0, 1e-9)
                info = f"t = {sim.time:.2f} s, {rate:,.0f} steps/s, {len(sim.events):,} collisions"
                progress.update(task, completed=sim.time, info=info)
                if not console.is_terminal and time.perf_counter() - last_line >= _LOG_LINE_EVERY_S:
                    # a log file (nohup, a batch queue) gets no live bar: a plain line a minute instead
                    left = (rs.settle + rs.simulated - sim.time) / max(rate * sim.time_step, 1e-12)
                    console.print(f"{info}, of {rs.settle + rs.simulated:g} s; about {left / 60:.0f} min left",
                                  soft_wrap=True)
                    last_line = time.perf_counter()
                due = can_checkpoint and sim.time >= state.next_checkpoint - 1e-12
                stop = stop_at is not None and sim.time >= stop_at - 1e-12
                if due or (stop and can_checkpoint):
                    state.wall_s += time.perf_counter() - t_wall
                    t_wall = time.perf_counter()
                    while state.next_checkpoint <= sim.time + 1e-12:
                        state.next_checkpoint += rs.checkpoint_every
                    write_checkpoint(output / "checkpoint.pkl", state, millsim.__version__)
                if stop:
                    progress.stop()
                    console.print(f"stopped at t = {sim.time:.3f} s as asked (--stop-at); "
                                  + (f"continue with: millsim run --resume {output}" if can_checkpoint
                                     else "no checkpoint (run.checkpoint_every is off)"))
                    raise typer.Exit(code=3)
            state.phase += 1
            state.steps_left = None
    state.wall_s += time.perf_counter() - t_wall
    _write_results(state)
    (output / "checkpoint.pkl").unlink(missing_ok=True)  # the run is complete: its results replace it


def _plan_recording(state):
    """Whole revolutions to record after the warm-up (one part-revolution batch if there is less)."""
    rs = state.case.run
    left = rs.simulated - state.warmup_s
    state.n_rev, state.batch = int(left / state.period + 1e-9), state.period
    if state.warmup_s is not None and rs.warmup == "auto":
        console.print(f"warm-up: steady after {state.warmup_s:.2f} s of rotation" if state.warmup_steady else
                      f"[yellow]warm-up[/]: not steady after {state.warmup_s:.2f} s of rotation (run.warmup_max); "
                      f"collecting from here anyway")
    if state.n_rev < 1:
        # a quick look: one batch of what there is, said plainly
        state.batch, state.n_rev = left, 1
        console.print(f"[yellow]note[/]: {left:.3g} s after the warm-up is less than one revolution "
                      f"({state.period:.3g} s); the spectra cover that part-revolution only")


def _write_partial(state):
    """What an unstable run computed before it stopped: the power trace and centre of mass."""
    from millsim.spectra import write_spectra_netcdf

    write_spectra_netcdf(state.power.to_dataset(dict(case=state.case.name, case_hash=state.case_hash,
                                                     seed=state.case.run.seed, millsim_version=millsim.__version__,
                                                     stopped_at_s=state.model.sim.time)),
                         state.output / "timeseries.nc")


def _write_results(state):
    from millsim._validation import InputError
    from millsim.mill.charge_motion import steady_state_time

    case, model, power, shape, spectra = state.case, state.model, state.power, state.shape, state.spectra
    output, case_hash, period = state.output, state.case_hash, state.period
    sim, rs = model.sim, case.run
    settle, wall = rs.settle, state.wall_s
    phi = case.speed_fraction_critical()
    omega = abs(case.angular_speed())
    since = settle + state.warmup_s
    mean_w, se_w = power.mean_and_stderr(since=since, period=period)
    try:
        toe, shoulder = shape.angles()
    except InputError as err:
        console.print(f"[yellow]note[/]: no toe or shoulder: {err}")
        toe = shoulder = float("nan")
    # steady state: the centre of mass stays within 1 % of D, window means over half revolutions
    com = np.asarray(power.com)
    steady = [steady_state_time(power.time, com[:, a], window=period / 2, band=0.01 * case.mill.diameter).time_s
              for a in (0, 1)] if len(com) > 4 else [None]
    steady_at = None if None in steady else max(steady)
    if steady_at is None or steady_at > since:
        console.print(f"[yellow]note[/]: the charge's centre of mass "
                      f"{'never settled' if steady_at is None else f'settled only at t = {steady_at:.2f} s'}"
                      f" (averaging began at {since:.2f} s): lengthen run.warmup or run.simulated")
    from millsim.spectra import spectra_summary, write_spectra_netcdf, write_spectra_summary

    write_spectra_netcdf(spectra, output / "spectra.nc")
    write_spectra_netcdf(power.to_dataset(dict(case=case.name, case_hash=case_hash, seed=rs.seed,
                                                millsim_version=millsim.__version__)), output / "timeseries.nc")
    write_spectra_summary(spectra, output / "spectra_summary.json")
    headline = spectra_summary(spectra)
    scale = model.length_scale
    summary = {
        "case": case.name,
        "case_file": state.case_file,
        "case_parameters": {"diameter": case.mill.diameter, "length": case.mill.length,
                            "simulated_length": model.length},
        "case_hash": case_hash,
        "millsim_version": millsim.__version__,
        "seed": rs.seed,
        "n_particles": len(sim.state),
        "ball_filling": model.ball_filling,
        "ore_filling": model.ore_filling,
        "time_step_s": sim.time_step,
        "simulated_s": rs.simulated,
        "warmup_s": state.warmup_s,
        "warmup": "auto" if rs.warmup == "auto" else "fixed",
        "warmup_reached_steady": None if rs.warmup != "auto" else state.warmup_steady,
        "wall_s": wall,
        "speed_fraction_critical": phi,
        "steady_state_at_s": steady_at,
        "toe_angle_deg": math.degrees(toe) if math.isfinite(toe) else None,
        "shoulder_angle_deg": math.degrees(shoulder) if math.isfinite(shoulder) else None,
        "net_power_w": mean_w,
        "net_power_w_stderr": se_w,
        "net_power_w_per_m": mean_w / model.length,
        "net_power_kw": mean_w * scale / 1000.0,
        "net_power_kw_stderr": se_w * scale / 1000.0,
        "power_averaged_over_revolutions": int(math.floor((power.time[-1] - since) / period + 1e-9)),
        "collisions": len(sim.events),
        "dissipated_energy_j": sim.events.dissipated_energy,
        "spectra_revolutions": int(spectra.attrs["n_batches"]),
        "energy_balance": headline["energy_balance"],
        "collision_frequency_per_s": {k: v["collision_frequency_per_s"] for k, v in headline["contact_classes"].items()},
        "E80_total_j": {k: v["E80_total_j"] for k, v in headline["contact_classes"].items()},
    }
    checks = summary["model_cross_checks"] = _cross_checks(case, model, shape, omega, summary["net_power_kw"])
    if case.drive.losses:
        from millsim.models import drive_input_power

        summary["drive_input_power_kw"] = drive_input_power(summary["net_power_kw"], case.drive.losses)
    _write_json_atomic(output / "summary.json", summary)
    write_spectra_netcdf(state.velocity.to_dataset(dict(case=case.name, case_hash=case_hash, seed=rs.seed,
                                                         millsim_version=millsim.__version__)),
                         output / "velocity_field.nc")
    _figures(output, power, sim, case, since, (toe, shoulder), state.velocity, checks)
    from millsim.plots.spectra import plot_class_spectra

    plot_class_spectra(spectra, output / "energy_spectra.png")
    table = Table(title="millsim run: summary", show_header=False)
    for label, value in [
        ("particles", f"{summary['n_particles']:,} (J_b = {model.ball_filling:.3f}, ore {model.ore_filling:.3f})"),
        ("time step", f"{sim.time_step:.3g} s"),
        ("simulated / wall time", f"{rs.simulated:.2f} s / {wall:.1f} s"),
        ("net power (simulated length)", f"{mean_w:.1f} +/- {se_w:.1f} W"),
        ("net power per metre", f"{mean_w / model.length:.0f} W/m"),
        ("net power (whole mill)", f"{summary['net_power_kw']:.3g} +/- {summary['net_power_kw_stderr']:.2g} kW"),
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
        *([("drive input (losses)", f"{summary['drive_input_power_kw']:.3g} kW")]
          if "drive_input_power_kw" in summary else []),
        ("steady state", "not reached" if steady_at is None else f"from t = {steady_at:.2f} s"),
        ("collisions", f"{len(sim.events):,}"),
        ("spectra", f"{summary['spectra_revolutions']} revolutions, dissipation / net power = "
                    f"{summary['energy_balance']:.3f}"),
        ("ball-ball E80 (total)", f"{summary['E80_total_j'].get('ball-ball') or float('nan'):.3g} J"),
        ("results", str(output)),
    ]:
        table.add_row(label, value)
    console.print(table)


@app.command()
def schema():
    """Print the JSON Schema of case files."""
    from millsim.case import case_json_schema

    print(json.dumps(case_json_schema(), indent=2))


@dataclass
class _RunState:
    """Everything a run needs to go on: pickled whole into checkpoint.pkl (millsim.io.checkpoint)."""

    case: object
    case_file: str
    case_hash: str
    model: object
    power: object
    period: float
    output: Path
    n_rev: int = 0
    batch: float = 0.0
    rotation_started_at: float | None = None
    warmup_s: float | None = None
    warmup_steady: bool = False  # the automatic warm-up ended because the mill was steady (not at warmup_max)
    velocity: object = None
    phase: int = 0  # 0 settle, 1 warm-up, 2 recording, 3 tail, 4 done
    steps_left: int | None = None
    shape: object = None
    recorder: object = None
    spectra: object = None
    wall_s: float = 0.0
    next_checkpoint: float = 0.0


def _cross_checks(case, model, shape, omega, dem_kw):
    """Empirical models beside the DEM (millsim.models), for the whole mill (kW) and its achieved fillings."""
    from millsim.dem.state import KINDS
    from millsim.models import (
        austin_ball_mill_power,
        austin_sag_power,
        bond_rowland_power,
        hogg_fuerstenau_power,
        morrell_charge_density,
        morrell_gross_power,
        morrell_net_power,
        morrell_no_load_power,
    )
    from millsim.models.morrell import MORRELL_K

    mill, charge = case.mill, case.charge
    st = model.sim.state
    mass = float(st.mass.sum()) * model.length_scale
    j_b, j_o = model.ball_filling, model.ore_filling
    j_t = j_b + j_o
    # the empirical models take the share of the critical speed of the inside-liner diameter
    phi = omega / math.sqrt(2 * 9.81 / mill.diameter)
    rho_b = case.materials[charge.ball_material].density if j_b > 0 else 7800.0
    rho_o = case.materials[charge.ore_material].density if j_o > 0 else rho_b
    cx, cy = shape.com / max(shape.n_snapshots, 1)
    alpha = math.degrees(math.atan2(cx, -cy))  # the centre of mass turned away from the vertical
    rho_c = morrell_charge_density(j_t, j_b, rho_o, rho_b, charge.porosity)
    cones = dict(cone_length=mill.cone_length, trunnion_diameter=mill.trunnion_diameter) if mill.has_cones else {}
    belly = morrell_net_power(mill.diameter, mill.length, j_t, min(phi, 1.5), rho_c)
    whole = morrell_net_power(mill.diameter, mill.length, j_t, min(phi, 1.5), rho_c, **cones)
    no_load = morrell_no_load_power(mill.diameter, mill.length, min(phi, 1.5), cones.get("cone_length", 0.0))
    # a periodic slice simulates the belly only; a full-length run has its cone ends
    simulated_cones = mill.has_cones and mill.slice_length is None
    compare = whole.net_w if simulated_cones else belly.net_w
    out = {"speed_fraction_critical_inside_liner": phi,
           "total_filling": j_t,
           "dem_centre_of_mass_angle_deg": alpha,
           "hogg_fuerstenau_kw": hogg_fuerstenau_power(mass, mill.diameter / 2, j_t, omega,
                                                       min(max(alpha, 0.0), 90.0)) / 1000.0,
           "morrell_toe_deg": math.degrees(belly.toe_rad), "morrell_shoulder_deg": math.degrees(belly.shoulder_rad),
           "morrell_inner_radius_m": belly.inner_radius_m,
           "morrell_charge_density_kg_m3": rho_c,
           "morrell_belly_kw": belly.cylinder_w / 1000.0,
           "morrell_cones_kw": whole.cones_w / 1000.0,
           "morrell_net_kw": whole.net_w / 1000.0,
           "morrell_no_load_kw": no_load / 1000.0,
           "morrell_gross_kw": morrell_gross_power(whole.net_w, no_load) / 1000.0,
           "dem_over_morrell": dem_kw / (compare / 1000.0),
           # what Morrell's gross power gives the charge: P_gross - P_no-load = k P_net (k = 1.26)
           "morrell_charge_power_kw": MORRELL_K * compare / 1000.0,
           "dem_over_morrell_charge_power": dem_kw / (MORRELL_K * compare / 1000.0),
           "dem_compared_with": "morrell_net_kw" if simulated_cones else "morrell_belly_kw"}
    if phi < 1.0:
        if j_o > 0:
            out["austin_sag_kw"] = austin_sag_power(mill.diameter, mill.length, j_t, j_b, phi, rho_o, rho_b,
                                                    porosity=charge.porosity) / 1000.0
        else:
            out["austin_ball_mill_kw"] = austin_ball_mill_power(mill.diameter, mill.length, j_b, phi, rho_b) / 1000.0
            ball_mass = float(st.mass[st.kind == KINDS["ball"]].sum()) * model.length_scale
            out["bond_rowland_kw"] = bond_rowland_power(ball_mass, mill.diameter, j_b, phi,
                                                        1000 * max(charge.ball_sizes)) / 1000.0
    return out


def sim_time_step(sim):
    """The simulation's time step, setting the engine up if it is not yet (s)."""
    sim.run(steps=0)
    return sim.time_step


def _figures(output, power, sim, case, since, toe_shoulder, velocity, checks):
    """power_trace.png, charge_snapshot.png (by speed), charge_kind.png, charge_shape.png (against Morrell)
    and velocity_field.png."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from millsim.case.build import liner_profile
    from millsim.dem.state import KINDS

    fig, ax = plt.subplots(figsize=(6, 3.5), constrained_layout=True)
    ax.plot(power.time, power.power_w, lw=1)
    ax.axvline(since, color="0.5", ls="--", lw=0.8, label="averaging starts")
    ax.set(xlabel="time (s)", ylabel="net power of the simulated length (W)", title="power trace")
    ax.legend()
    fig.savefig(output / "power_trace.png", dpi=120)
    plt.close(fig)
    r = case.mill.diameter / 2
    mirror = -1.0 if case.operation.direction == "clockwise" else 1.0

    def ray(ax, angle, label, style):
        if np.isfinite(angle):
            a = angle if mirror > 0 else np.pi - angle
            ax.plot([0, r * np.cos(a)], [0, r * np.sin(a)], style, lw=1, label=label)

    def outline(ax):
        if case.liner.type in ("lifters", "wave"):
            angle = sim.wall_angle(0)
            c, s_ = np.cos(angle), np.sin(angle)
            prof = liner_profile(case) @ np.array([[c, s_], [-s_, c]])
            ax.fill(np.r_[prof[:, 0], prof[0, 0]], np.r_[prof[:, 1], prof[0, 1]], fill=False, ec="k", lw=1)
        else:
            ax.add_patch(plt.Circle((0, 0), r, fill=False, ec="k", lw=1))
        ax.set_aspect("equal")
        ax.set(xlabel="x (m)", ylabel="y (m)", xlim=(-1.05 * r, 1.05 * r), ylim=(-1.05 * r, 1.05 * r))

    st = sim.state
    speed = np.linalg.norm(st.velocity, axis=1)
    size = 3e4 * (st.radius / r) ** 2 * (0.3 if len(st) > 20000 else 1.0)
    for name, colour, label in (("charge_snapshot", speed, "speed (m/s)"),
                                ("charge_kind", st.kind == KINDS["ball"], None)):
        fig, ax = plt.subplots(figsize=(5, 5), constrained_layout=True)
        order = np.argsort(st.position[:, 2])  # the near end on top
        if label:
            sc = ax.scatter(st.position[order, 0], st.position[order, 1], c=colour[order], s=size[order], cmap="viridis",
                            lw=0)
            fig.colorbar(sc, ax=ax, label=label, shrink=0.8)
        else:
            ax.scatter(st.position[order, 0], st.position[order, 1], s=size[order], lw=0,
                       c=np.where(colour[order], "#4c72b0", "#c44e52"))
            ax.scatter([], [], c="#4c72b0", label="balls")
            ax.scatter([], [], c="#c44e52", label="rocks")
            ax.legend(loc="upper left", fontsize=8)
        outline(ax)
        for n, angle in zip(("toe", "shoulder"), toe_shoulder):
            ray(ax, angle, None, "r--")
        ax.set_title(f"charge at t = {sim.time:.2f} s" + (", coloured by speed" if label else ", by kind"))
        fig.savefig(output / f"{name}.png", dpi=120)
        plt.close(fig)
    # charge shape: the mean solids fraction, DEM toe and shoulder, Morrell's charge shape
    fig, ax = plt.subplots(figsize=(5.5, 5), constrained_layout=True)
    e = velocity.edges
    im = ax.pcolormesh(e, e, velocity.solids_fraction(), cmap="Greys", vmin=0, vmax=0.7, shading="flat")
    fig.colorbar(im, ax=ax, label="mean solids fraction", shrink=0.8)
    outline(ax)
    ray(ax, toe_shoulder[0], "DEM toe / shoulder", "r-")
    ray(ax, toe_shoulder[1], None, "r-")
    toe_m, sh_m = np.radians(checks["morrell_toe_deg"]), np.radians(checks["morrell_shoulder_deg"])
    ray(ax, toe_m, "Morrell toe / shoulder", "b--")
    ray(ax, sh_m, None, "b--")
    arc = np.linspace(toe_m, sh_m + 2 * np.pi, 100)
    arc = arc if mirror > 0 else np.pi - arc
    ri = checks["morrell_inner_radius_m"]
    ax.plot(ri * np.cos(arc), ri * np.sin(arc), "b:", lw=1, label="Morrell inner charge surface")
    ax.legend(loc="upper left", fontsize=7)
    ax.set_title("charge shape: DEM (mean) against Morrell (1996)")
    fig.savefig(output / "charge_shape.png", dpi=120)
    plt.close(fig)
    # mean velocity field
    fig, ax = plt.subplots(figsize=(5.5, 5), constrained_layout=True)
    v = velocity.mean_velocity()
    c = 0.5 * (e[1:] + e[:-1])
    xx, yy = np.meshgrid(c, c)
    keep = velocity.solids_fraction() > 0.02
    sp = np.hypot(v[0], v[1])
    q = ax.quiver(xx[keep], yy[keep], v[0][keep], v[1][keep], sp[keep], cmap="viridis", angles="xy")
    fig.colorbar(q, ax=ax, label="mean speed (m/s)", shrink=0.8)
    outline(ax)
    ax.set_title("mean velocity of the charge")
    fig.savefig(output / "velocity_field.png", dpi=120)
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
