"""The run layer: a case run from Python equals `millsim run`; overrides; protocol; observers; resuming."""

import io
import json
import math

import pytest
from typer.testing import CliRunner

from millsim._validation import InputError
from millsim.case import default_case, load_case
from millsim.cli import app
from millsim.run import MillRun, PlainTextObserver, Record, RunObserver, Settle, Tail, WarmUp, default_protocol, \
    run_case

QUICK = {"run.simulated": "0.4 s", "run.warmup": "0.1 s", "run.vtk_every": "0 s"}


def test_the_python_api_and_millsim_run_give_the_same_numbers_bit_for_bit(tmp_path, capsys):
    """Two runs of one case and seed, one from Python and one from the command line: the same summary to the
    last digit (the same case and seed give the same numbers)."""
    case = default_case().with_overrides(QUICK)
    result = run_case(case, output=tmp_path / "api")
    assert capsys.readouterr().out == ""  # library use is quiet
    cli = CliRunner().invoke(app, ["run", "--output", str(tmp_path / "cli"), "--simulated", "0.4", "--warmup", "0.1",
                                   "--vtk-every", "0"])
    assert cli.exit_code == 0, cli.output
    from_cli = json.loads((tmp_path / "cli" / "summary.json").read_text())
    from_api = json.loads((tmp_path / "api" / "summary.json").read_text())
    assert from_api == json.loads(json.dumps(result.summary.to_dict()))
    for key in ("wall_s", "case_file"):
        from_cli.pop(key), from_api.pop(key)
    assert from_api == from_cli
    assert result.summary["net_power_w"] > 0 and result.summary.n_particles == 1215
    # the results are plain data: the power trace, the spectra and the velocity field as Datasets
    assert result.power.net_power_w.size == result.power.time.size > 10
    assert float(result.spectra.collision_frequency.sel(contact_class="ball-ball")) > 0
    assert result.velocity_field.solids_fraction.shape == (40, 40)
    assert result.snapshot.position.shape == (1215, 3)
    for name in ("case.toml", "spectra.nc", "timeseries.nc", "velocity_field.nc", "power_trace.png",
                 "charge_shape.png", "energy_spectra.png"):
        assert (tmp_path / "api" / name).exists(), name
    assert load_case(tmp_path / "api" / "case.toml") == case


def test_overrides_take_dotted_names_with_the_units_of_the_file():
    case = default_case()
    new = case.with_overrides({"operation.speed": "80 %Nc", "run.seed": 3, "materials.steel.density": "7.85 g/cm3",
                               "contacts.0.friction": 0.3, "charge.ball_sizes": ["8 mm", "12 mm"]})
    assert new.speed_fraction_critical() == pytest.approx(0.80, rel=1e-12)
    assert new.run.seed == 3 and new.contacts[0].friction == 0.3
    assert new.materials["steel"].density == pytest.approx(7850.0, rel=1e-12)
    assert new.charge.ball_sizes == pytest.approx([0.008, 0.012], rel=1e-12)
    assert case.run.seed == 12345 and case.speed_fraction_critical() == pytest.approx(0.75)  # not changed
    assert case.with_overrides({}) == case
    # a field derived by validation is derived again from its override
    assert case.with_overrides({"liner.face_angle": 30.0}).liner.base_width == pytest.approx(
        0.010 + 2 * 0.010 * math.tan(math.radians(30.0)), rel=1e-12)
    seasoned = case.with_overrides({"charge.ball_charge": "seasoned", "charge.makeup_ball_size": "12 mm",
                                    "charge.discard_ball_size": "6 mm"})
    assert max(seasoned.charge.ball_sizes) <= 0.012 and len(seasoned.charge.ball_sizes) == 4
    again = seasoned.with_overrides({"charge.makeup_ball_size": "10 mm"})
    assert max(again.charge.ball_sizes) <= 0.010


@pytest.mark.parametrize("overrides, words", [
    ({"operation.sped": "80 %Nc"}, "'sped' is not a field of operation; valid fields: speed"),
    ({"mill.diameter": 0.3}, "has no unit"),
    ({"charge.ball_filling": 0.7}, "charge.ball_filling = 0.7 is invalid: it must lie in [0, 0.5]"),
    ({"operation.speed": "170 %Nc"}, "it must lie in (0, 1.5] of critical"),
    ({"contacts.7.friction": 0.3}, "not a contact pair index; valid: 0 to 1"),
    ({"mill.diameter.inner": "1 m"}, "mill.diameter is a value, not a section"),
    ({"run.seed": -1}, "run.seed"),
])
def test_bad_overrides_name_the_field_and_what_is_valid(overrides, words):
    with pytest.raises(InputError) as err:
        default_case().with_overrides(overrides)
    assert words in str(err.value)


def test_the_default_protocol_follows_the_case():
    case = default_case()
    settle, warm, record, tail = default_protocol(case)
    rs = case.run
    assert isinstance(settle, Settle) and settle.duration_s == rs.settle
    assert isinstance(warm, WarmUp) and warm.duration_s is None and warm.max_s == rs.warmup_max  # "auto"
    assert warm.spin_up_s == pytest.approx(0.25 * 2 * math.pi / abs(case.angular_speed()))
    assert isinstance(record, Record) and record.end_time_s == rs.settle + rs.simulated
    assert isinstance(tail, Tail) and tail.end_time_s == rs.settle + rs.simulated
    fixed = default_protocol(case.with_overrides({"run.warmup": "1 s"}))
    assert fixed[1].duration_s == 1.0


def test_a_run_reports_through_its_observer_and_stops_where_asked(tmp_path):
    lines = io.StringIO()

    class Phases(RunObserver):
        seen = []

        def phase_started(self, run, phase):
            self.seen.append((phase.name, round(run.simulation.time, 6)))

    case = default_case().with_overrides(QUICK | {"run.warmup": "auto", "run.warmup_max": "0.2 s"})
    run = MillRun(case, tmp_path, observer=Phases())
    assert not run.advance(until=0.45)  # into the warm-up: not finished, a checkpoint written
    assert (tmp_path / "checkpoint.pkl").exists() and run.phase.name == "warm-up"
    assert Phases.seen == [("settle", 0.0), ("warm-up", pytest.approx(case.run.settle, abs=1e-4))]  # a whole number of steps
    again = MillRun.resume(tmp_path, observer=PlainTextObserver(stream=lines, every_s=0.0))
    assert again.advance() and not (tmp_path / "checkpoint.pkl").exists()
    text = lines.getvalue()
    assert "warm-up: not steady after 0.20 s of rotation" in text and "about 0 min left" in text
    assert again.result().summary.warmup_reached_steady is False


def test_a_run_is_refused_a_time_to_stop_at_that_is_not_a_time(tmp_path):
    run = MillRun(default_case().with_overrides(QUICK))
    with pytest.raises(InputError, match="until"):
        run.advance(until=-1.0)
    with pytest.raises(InputError, match="has not finished"):
        run.result()


def test_the_spectra_share_energy_by_the_real_moduli_where_the_dem_softened_them(tmp_path):
    """materials.X.real_youngs_modulus: the split by stiffness of the spectra uses it, not the DEM's 100 MPa."""
    case = default_case().with_overrides(QUICK | {"materials.steel.real_youngs_modulus": "200 GPa"})
    assert case.materials["steel"].split_modulus == (200e9, 0.3)
    assert case.materials["liner"].split_modulus == (100e6, 0.3)
    ds = run_case(case).spectra
    names = list(case.materials)
    moduli = dict(zip(names, ds.attrs["split_youngs_moduli_pa"]))
    assert moduli == {"steel": 200e9, "liner": 100e6}
    with pytest.raises(InputError, match=r"materials\.real_youngs_modulus"):
        default_case().with_overrides({"materials.steel.real_youngs_modulus": "-1 GPa"})
