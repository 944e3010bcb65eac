"""A sweep on a LocalCluster of two workers: the same numbers as its points run one by one; resuming skips the
points done, continues the one stopped halfway, records a failed one and does not stop for it."""

from typer.testing import CliRunner

from millsim.cli import app
from millsim.run import MillRun, run_case
from millsim.sweep import base_case, load_sweep, read_table, run_point, run_sweep, sweep_points

from .conftest import summary_numbers

SWEEP = """
[sweep]
name = "test sweep"
seed = 5
[[axes]]
field = "operation.speed"
values = ["65 %Nc", "75 %Nc", "85 %Nc", "90 %Nc"]
[overrides]
"mill.slice_length" = "30 mm"
"run.settle" = "0.1 s"
"run.warmup" = "0.05 s"
"run.simulated" = "0.15 s"
"run.vtk_every" = "0 s"
"run.checkpoint_every" = "0.1 s"
"run.figures" = false
[cluster]
workers = 2
threads_per_worker = 1
"""


def test_a_sweep_on_two_workers_equals_its_points_one_by_one_and_resumes(tmp_path, one_thread):
    spec, root = load_sweep(SWEEP)
    points = sweep_points(spec, base_case(spec, root))
    cases = [base_case(spec, root).with_overrides(p.overrides) for p in points]
    out = tmp_path / "sweep"
    where = [out / "points" / p.label for p in points]
    # as a sweep killed halfway leaves them: p000 done, p001 stopped at its checkpoint, p003's checkpoint unreadable
    assert run_point(cases[0], where[0], 1)["status"] == "done"
    stopped = MillRun(cases[1], where[1])
    assert not stopped.advance(until=0.2) and (where[1] / "checkpoint.pkl").is_file()
    where[3].mkdir(parents=True)
    (where[3] / "checkpoint.pkl").write_bytes(b"not a checkpoint")
    done_at = (where[0] / "summary.json").stat().st_mtime_ns

    result = run_sweep(spec, out, root=root, spec_text=SWEEP)
    assert (result.ran, result.skipped, result.failed) == (3, 1, 1)
    assert (where[0] / "summary.json").stat().st_mtime_ns == done_at  # not run again
    table = result.table
    assert list(table["status"]) == ["done", "done", "done", "failed"]
    assert "checkpoint" in table.loc[3, "error"] and (where[3] / "error.json").is_file()
    assert list(table["operation.speed"]) == [65.0, 75.0, 85.0, 90.0]
    assert table.attrs["units"]["operation.speed"] == "%Nc" and table.attrs["units"]["net_power_kw"] == "kW"

    # the same numbers, to the last digit, as each point run on its own
    for k in (1, 2):
        alone = tmp_path / f"alone{k}"
        run_case(cases[k], output=alone)
        assert summary_numbers(where[k]) == summary_numbers(alone), points[k].label
        assert table.loc[k, "net_power_kw"] == summary_numbers(alone)["net_power_kw"]
    assert table.loc[1, "seed"] != table.loc[2, "seed"]
    # the table on disk is the table returned, units and all
    back = read_table(out)
    assert back.attrs["units"] == table.attrs["units"]
    assert back["net_power_kw"].tolist()[:3] == table["net_power_kw"].tolist()[:3]
    for figure in ("sweep_power.png", "sweep_spectra.png", "sweep_runs.png"):
        assert (out / figure).stat().st_size > 10_000, figure

    # the failed point runs again next time, the others are left alone
    (where[3] / "checkpoint.pkl").unlink()
    again = run_sweep(spec, out, root=root)
    assert (again.ran, again.skipped, again.failed) == (1, 3, 0) and again.complete
    assert (where[0] / "summary.json").stat().st_mtime_ns == done_at

    # another sweep is not mixed into this folder
    other = SWEEP.replace('"85 %Nc"', '"80 %Nc"')
    cli = CliRunner().invoke(app, ["sweep", str(_write(tmp_path / "other.toml", other)), "-o", str(out)])
    assert cli.exit_code == 1 and "holds another sweep: its point p002" in cli.output
    plot = CliRunner().invoke(app, ["sweep-plot", str(out), "collision_frequency_per_s.ball-ball", "-x",
                                    "operation.speed"])
    assert plot.exit_code == 0, plot.output
    assert (out / "sweep_collision_frequency_per_s_ball-ball.png").is_file()


def _write(path, text):
    path.write_text(text)
    return path
