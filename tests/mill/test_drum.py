import json
import math
import re

import numpy as np
import pytest
from typer.testing import CliRunner

from millsim._validation import InputError
from millsim.cli import app
from millsim.mill import DrumSlice, critical_speed


def test_critical_speed_standard_and_ball_corrected():
    assert critical_speed(0.8) == pytest.approx(math.sqrt(2 * 9.81 / 0.8))
    assert critical_speed(0.8, 0.015) == pytest.approx(math.sqrt(2 * 9.81 / 0.785))
    # bench case S: 75 % of critical with D - d
    assert 0.75 * critical_speed(0.8, 0.015) == pytest.approx(3.7494, abs=1e-3)


def test_ball_count_from_filling_and_porosity():
    case = DrumSlice(diameter=0.8, length=0.2, ball_diameter=0.015)
    assert case.n_balls() == 10240  # the bench README's case S


@pytest.mark.parametrize("kwargs, field", [
    (dict(filling=0.6), "filling"),
    (dict(filling=0.0), "filling"),
    (dict(speed_fraction_critical=1.6), "speed_fraction_critical"),
    (dict(lifter_height=0.08), "lifter_height"),
    (dict(length=0.02), "three ball"),
])
def test_bad_mill_input_names_the_field(kwargs, field):
    with pytest.raises(InputError, match=field):
        DrumSlice(**kwargs)


def test_millsim_run_writes_summary_and_figures(tmp_path, monkeypatch):
    import millsim.cli

    monkeypatch.setattr(millsim.cli, "_LOG_LINE_EVERY_S", 0.0)  # a plain progress line at every chunk
    out = tmp_path / "res"
    result = CliRunner().invoke(app, ["run", "--output", str(out), "--simulated", "0.8", "--warmup", "0.3"])
    assert result.exit_code == 0, result.output
    # not a terminal: plain progress lines, the last one at the end of the run
    assert re.search(r"t = 1\.20 s, [\d,]+ steps/s, [\d,]+ collisions, of 1\.2 s; about 0 min left", result.output)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["n_particles"] == 1215 and summary["seed"] == 12345
    # a lifted charge at 75 % of critical draws power: tens of watts for this slice
    assert 5.0 < summary["net_power_w"] < 50.0
    assert summary["net_power_w_stderr"] < 0.3 * summary["net_power_w"]
    assert (out / "power_trace.png").stat().st_size > 5000
    assert (out / "charge_snapshot.png").stat().st_size > 5000
    assert (out / "energy_spectra.png").stat().st_size > 5000
    spectra = json.loads((out / "spectra_summary.json").read_text())
    assert spectra["contact_classes"]["ball-ball"]["collision_frequency_per_s"] > 0
    # dissipation against the liner's work: a part-revolution after a short warm-up, so only roughly
    assert 0.8 < summary["energy_balance"] < 1.2
    assert not (out / "events.h5").exists()  # only with --record-events
    import xarray as xr

    with xr.open_dataset(out / "timeseries.nc", engine="h5netcdf") as ts:
        assert ts.net_power_w.size == ts.time.size > 30 and ts.attrs["seed"] == 12345
    # the charge is lifted on the right of a counter-clockwise mill: toe lower left, shoulder upper right
    assert 180.0 < summary["toe_angle_deg"] < 280.0 and 0.0 < summary["shoulder_angle_deg"] < 90.0
    assert summary["net_power_kw"] == pytest.approx(summary["net_power_w"] * 6.0 / 1000.0, rel=1e-12)
    checks = summary["model_cross_checks"]
    assert checks["bond_rowland_kw"] > 0 and checks["hogg_fuerstenau_kw"] > 0 and 200 < checks["morrell_toe_deg"] < 250
    assert checks["austin_ball_mill_kw"] > 0 and checks["morrell_gross_kw"] > checks["morrell_net_kw"] > 0
    assert checks["dem_over_morrell"] == pytest.approx(summary["net_power_kw"] / checks["morrell_belly_kw"], rel=1e-12)
    for name in ("charge_kind", "charge_shape", "velocity_field"):
        assert (out / f"{name}.png").stat().st_size > 5000, name
    with xr.open_dataset(out / "velocity_field.nc", engine="h5netcdf") as vf:
        assert vf.velocity_x.shape == (40, 40) and float(vf.solids_fraction.max()) > 0.3
    from millsim.case import default_case, load_case

    assert load_case(out / "case.toml") == default_case().model_copy(
        update={"run": default_case().run.model_copy(update={"simulated": 0.8, "warmup": 0.3})})
    assert (out / "vtk" / "particles.pvd").exists() and (out / "vtk" / "walls.pvd").exists()


def test_an_automatic_warmup_ends_when_the_mill_is_steady(tmp_path):
    from millsim.case import default_case_text

    case = tmp_path / "auto.toml"
    case.write_text(default_case_text().replace('simulated = "4.6 s"', 'simulated = "2.7 s"')
                    + '\n[drive]\nlosses = { motor = 0.085, gearbox = 0.02 }\n')
    out = tmp_path / "res"
    result = CliRunner().invoke(app, ["run", str(case), "--output", str(out), "--vtk-every", "0"])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    # three half-revolution windows (1.5 s) at least; steady before the 2.5 s cap
    assert summary["warmup"] == "auto" and 1.5 < summary["warmup_s"] < 2.5 and summary["warmup_reached_steady"]
    assert "warm-up: steady after" in result.output
    assert summary["drive_input_power_kw"] == pytest.approx(summary["net_power_kw"] / (0.915 * 0.98), rel=1e-12)


def test_an_automatic_warmup_that_runs_out_says_so(tmp_path):
    """Three steady half-revolution windows need 1.5 s here: a 0.6 s cap cannot be steady."""
    from millsim.case import default_case_text

    case = tmp_path / "short.toml"
    case.write_text(default_case_text().replace('simulated = "4.6 s"', 'simulated = "0.9 s"')
                    .replace('warmup_max = "2.5 s"', 'warmup_max = "0.6 s"'))
    out = tmp_path / "res"
    result = CliRunner().invoke(app, ["run", str(case), "--output", str(out), "--vtk-every", "0"])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["warmup_reached_steady"] is False and summary["warmup_s"] == pytest.approx(0.6, abs=1e-3)
    assert "not steady after 0.60 s of rotation" in result.output


def test_millsim_spectra_without_events_says_which_option_records_them(tmp_path):
    result = CliRunner().invoke(app, ["spectra", str(tmp_path)])
    assert result.exit_code != 0
    assert "--record-events" in result.output


def test_millsim_spectra_bad_options_name_the_option(tmp_path):
    result = CliRunner().invoke(app, ["spectra", str(tmp_path), "--size-classes-mm", "2,1"])
    assert result.exit_code != 0 and "size-classes-mm" in result.output
    result = CliRunner().invoke(app, ["spectra", str(tmp_path), "--size-classes-mm", "two"])
    assert result.exit_code != 0 and "numbers" in result.output
    result = CliRunner().invoke(app, ["run", "--output", str(tmp_path / "r"), "--vtk-every", "-1"])
    assert result.exit_code != 0 and "vtk-every" in result.output


def test_a_recording_run_killed_after_its_checkpoint_resumes_to_the_same_events(tmp_path):
    """--record-events: stop at 0.7 s (checkpoint), go on to 0.9 s (more records written), then resume from
    the 0.7 s checkpoint as if the run had been killed at 0.9 s: the records written after the
    checkpoint are dropped and the run ends with the events, spectra and summary of an uninterrupted one; and
    ``millsim spectra`` recomputes the uninterrupted run's spectra from its events."""
    import shutil

    import h5py
    import numpy as np

    args = ["--simulated", "0.6", "--warmup", "0.2", "--vtk-every", "0", "--record-events"]
    whole, parts = tmp_path / "whole", tmp_path / "parts"
    assert CliRunner().invoke(app, ["run", "--output", str(whole), *args]).exit_code == 0
    result = CliRunner().invoke(app, ["run", "--output", str(parts), *args, "--stop-at", "0.7"])
    assert result.exit_code == 3, result.output
    assert (parts / "checkpoint.pkl").exists() and not (parts / "summary.json").exists()
    shutil.copy(parts / "checkpoint.pkl", tmp_path / "at_0.7.pkl")
    result = CliRunner().invoke(app, ["run", "--resume", str(parts), "--stop-at", "0.9"])
    assert result.exit_code == 3, result.output
    shutil.copy(tmp_path / "at_0.7.pkl", parts / "checkpoint.pkl")
    result = CliRunner().invoke(app, ["run", "--resume", str(parts)])
    assert result.exit_code == 0, result.output
    with h5py.File(whole / "events.h5") as a, h5py.File(parts / "events.h5") as b:
        assert a["records"].shape == b["records"].shape and a["records"].shape[0] > 1000
        for name in ("records", "samples"):
            ra, rb = a[name][:], b[name][:]
            for field in ra.dtype.names:  # NaN where a field does not apply (a wall has no second body)
                assert np.array_equal(ra[field], rb[field], equal_nan=ra[field].dtype.kind == "f"), (name, field)
    sa = json.loads((whole / "spectra_summary.json").read_text())
    sb = json.loads((parts / "spectra_summary.json").read_text())
    assert sa == sb
    assert not (parts / "checkpoint.pkl").exists()  # a finished run leaves its results, not a checkpoint
    a = json.loads((whole / "summary.json").read_text())
    b = json.loads((parts / "summary.json").read_text())
    for key in ("net_power_w", "collisions", "energy_balance", "toe_angle_deg", "dissipated_energy_j", "n_particles"):
        assert a[key] == b[key], key
    result = CliRunner().invoke(app, ["run", "--resume", str(tmp_path / "nowhere")])
    assert result.exit_code != 0 and "no checkpoint" in result.output

    # millsim spectra recomputes the spectra of a run from its recorded events
    (whole / "spectra.nc").unlink()
    result = CliRunner().invoke(app, ["spectra", str(whole), str(whole), "--compare", str(tmp_path / "cmp")])
    assert result.exit_code == 0, result.output
    again = json.loads((whole / "spectra_summary.json").read_text())
    assert (whole / "spectra.nc").exists()
    assert again["contact_classes"]["ball-ball"]["collision_frequency_per_s"] == \
        sa["contact_classes"]["ball-ball"]["collision_frequency_per_s"]
    assert again["energy_balance"] == pytest.approx(sa["energy_balance"], rel=1e-12)
    assert (tmp_path / "cmp_spectra.png").exists() and (tmp_path / "cmp_runs.png").exists()


def test_an_unstable_run_stops_with_the_reason_and_keeps_its_power_trace(tmp_path, monkeypatch):
    from millsim.dem import Simulation
    from millsim.dem.simulation import SimulationUnstable

    real_run = Simulation.run

    def run_until_unstable(self, duration=None, steps=None):
        real_run(self, duration, steps)
        if self.time > 0.5:
            raise SimulationUnstable("simulation unstable at t = 0.5 s: a pair overlap reached 41% (test)")

    monkeypatch.setattr(Simulation, "run", run_until_unstable)
    out = tmp_path / "res"
    result = CliRunner().invoke(app, ["run", "--output", str(out), "--simulated", "0.6", "--warmup", "0.2",
                                      "--vtk-every", "0"])
    assert result.exit_code == 2
    assert "overlap reached 41%" in result.output and "Traceback" not in result.output
    import xarray as xr

    with xr.open_dataset(out / "timeseries.nc", engine="h5netcdf") as ts:
        assert ts.time.size > 10 and ts.attrs["stopped_at_s"] > 0.5


def test_power_is_averaged_over_whole_revolutions():
    """A torque with a once-per-revolution swing: the mean over whole revolutions is the true mean; a
    window ending mid-revolution is not."""
    from millsim.mill import PowerLogger

    log = PowerLogger()
    period = 0.5
    log.time = list(np.arange(0.01, 2.26, 0.01))
    log.power_w = [10.0 + 5.0 * math.sin(2 * math.pi * t / period) for t in log.time]
    mean, se = log.mean_and_stderr(since=0.0, period=period)
    assert mean == pytest.approx(10.0, abs=1e-9) and se < 1e-9  # four whole revolutions, 0.25 s left out
    assert abs(np.mean(log.power_w) - 10.0) > 0.1


def test_spin_up_ramps_the_drum_speed_linearly_and_then_lets_go():
    """omega(t) = omega_final min(1, t / T): half speed at T/2 (within the ramp's 1/100 steps), full at T,
    and the ramp detaches itself."""
    from millsim.case import build_mill, default_case
    from millsim.mill.drum import DrumSpinUp

    model = build_mill(default_case())
    sim, omega, ramp_s = model.sim, model.angular_speed, 0.2
    t0 = sim.time
    model.start_rotation(ramp_s)
    sim.run(0.1)
    for w in model.drum_walls:
        assert sim.wall_rotation(w)[1] == pytest.approx(0.5 * omega, rel=0.02)
    sim.run(0.15)
    assert all(sim.wall_rotation(w)[1] == pytest.approx(omega, rel=1e-12) for w in model.drum_walls)
    assert not any(isinstance(lg.callback, DrumSpinUp) for lg in sim.loggers)
    assert DrumSpinUp([0], 2.0, 0.5, t0).speed_at(t0 + 0.125) == pytest.approx(0.5)
    with pytest.raises(ValueError, match="duration"):
        DrumSpinUp([0], 2.0, 0.0, 0.0)
