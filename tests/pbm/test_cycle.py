"""The DEM <-> MPBM cycle on a small SAG-like mill: the DEM charge follows the hold-up, mass is kept."""

import json

import numpy as np
import pytest

from millsim._validation import InputError
from millsim.case import default_grinding_case_text, load_case
from millsim.pbm.cycle import GrindingCycle, rock_mass_by_class

SMALL_SAG = """
name = "small SAG slice"
[mill]
diameter = "0.6 m"
length = "0.3 m"
slice_length = "0.15 m"
[liner]
count = 8
height = "20 mm"
top_width = "20 mm"
[operation]
speed = "75 %Nc"
[charge]
ball_filling = 0.08
ball_sizes = ["40 mm"]
ore_filling = 0.15
ore_size_range = ["16 mm", "45 mm"]
[materials.steel]
density = "7800 kg/m3"
youngs_modulus = "100 MPa"
[materials.ore]
density = "2700 kg/m3"
youngs_modulus = "100 MPa"
[materials.liner]
density = "7800 kg/m3"
youngs_modulus = "100 MPa"
[[contacts]]
pair = ["steel", "steel"]
restitution = 0.7
friction = 0.35
[[contacts]]
pair = ["steel", "ore"]
restitution = 0.5
friction = 0.4
[[contacts]]
pair = ["ore", "ore"]
restitution = 0.4
friction = 0.6
[[contacts]]
pair = ["steel", "liner"]
restitution = 0.7
friction = 0.5
[[contacts]]
pair = ["ore", "liner"]
restitution = 0.5
friction = 0.4
[run]
simulated = "0.6 s"
warmup = "0.3 s"
settle = "0.2 s"
vtk_every = "0 s"
checkpoint_every = "10 s"
[pbm]
mode = "continuous"
top_size = "45.25 mm"
bottom_size = "0.1 mm"
energy_classes = 12
abrasion_rate = "1e-5 kg/J"
[[pbm.components]]
name = "ore"
ore = "seed002-sag-ore"
density = "2700 kg/m3"
[feed]
rate = "0.5 t/h"
sizes = ["45.25 mm", "22.6 mm", "8 mm", "1 mm"]
passing = [100.0, 50.0, 20.0, 5.0]
[grate]
aperture = "12 mm"
fine_size = "1 mm"
max_discharge_rate = "0.02 1/s"
"""


@pytest.fixture(scope="module")
def cycle(tmp_path_factory):
    out = tmp_path_factory.mktemp("cycle")
    cyc = GrindingCycle(load_case(SMALL_SAG), out, stretch_s=120.0, tolerance=0.05, max_dem_runs=2,
                        max_stretches=6, record_s=0.4, hold_s=0.1)
    result = cyc.run()
    return cyc, result, out


def test_the_cycle_keeps_mass_over_every_stretch(cycle):
    cyc, result, _ = cycle
    s = result.summary
    assert s["mass_balance_relative_error"] < 1e-10
    traj = result.trajectory
    assert np.all(np.diff(traj.times_s) > 0)
    assert traj.fed_kg[-1] == pytest.approx(0.5 / 3.6 * traj.times_s[-1], rel=1e-12)


def test_a_new_dem_charge_follows_the_hold_up(cycle):
    cyc, result, out = cycle
    assert len(cyc.stages) == 2  # the charge moved: the DEM was rebuilt once
    grid = result.trajectory.grid
    first, second = (np.asarray(st.dem_rock_kg) for st in cyc.stages)
    i = len(cyc.stages[0].dem_rock_kg)
    assert i == grid.n_sizes
    # the rebuilt charge is the hold-up of the DEM-size classes when the DEM took over, to half a rock a class
    at = np.searchsorted(result.trajectory.times_s, cyc.stages[1].mill_time_s)
    target = result.trajectory.holdup_kg[at].sum(axis=(0, 2)) * grid.dem_size
    rock = 2700.0 * np.pi / 6 * (grid.upper_mm * 1e-3) ** 3 * cyc.length_scale / 2
    assert np.all(np.abs(second - target) <= rock + 1e-12)
    assert not np.allclose(first, second)
    assert (out / "dem_runs" / "spectra_00.nc").is_file() and (out / "dem_runs" / "spectra_01.nc").is_file()
    summary = json.loads((out / "pbm_summary.json").read_text())
    assert summary["dem_runs"] == 2 and len(summary["cycle"]) == 2
    assert summary["throughput_t_per_h"] > 0 and summary["specific_energy_kwh_per_t"] > 0
    np.testing.assert_allclose(rock_mass_by_class(cyc.mill_run, grid, cyc.length_scale), second)


def test_a_finished_cycle_resumes_without_rerunning(cycle):
    cyc, result, out = cycle
    again = GrindingCycle.resume(out)
    assert again.finished and len(again.stages) == len(cyc.stages)
    np.testing.assert_array_equal(again.run().trajectory.holdup_kg, result.trajectory.holdup_kg)


def test_the_cycle_refuses_a_ball_mill_bad_settings_and_a_missing_checkpoint(tmp_path):
    with pytest.raises(InputError, match="DEM-size"):
        GrindingCycle(load_case(default_grinding_case_text()))
    with pytest.raises(InputError, match="cycle.pkl"):
        GrindingCycle.resume(tmp_path)
    sag = load_case(SMALL_SAG)
    for field, value, message in (("stretch_s", 0.0, "stretch_s"), ("tolerance", -0.1, "tolerance"),
                                  ("max_dem_runs", 0, "max_dem_runs"), ("record_s", -1.0, "record_s"),
                                  ("hold_s", float("nan"), "hold_s")):
        with pytest.raises(InputError, match=message):
            GrindingCycle(sag, **{field: value})
    with pytest.raises(InputError, match="feed.sizes"):
        load_case(SMALL_SAG.replace('"8 mm", "1 mm"]', '"8 mm", "-1 mm"]'))
