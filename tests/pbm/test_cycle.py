"""The DEM <-> MPBM cycle on a small SAG-like mill: the DEM charge follows the hold-up, mass is kept."""

import json

import numpy as np
import pytest

from millsim._validation import InputError
from millsim.case import default_grinding_case_text, load_case
from millsim.pbm import breakage_rate_features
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
    features = summary["breakage_rate_features"]  # Figure 8's five, read off the final rates
    assert [f["feature"] for f in features] == [name for name, _, _ in breakage_rate_features(
        [1.0, 10.0], [0.0, 0.0], [1.0, 1.0], [0.0, 0.0])] and all(isinstance(f["holds"], bool) for f in features)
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


def test_a_charge_between_two_simulated_ones_is_their_mix():
    """0.3 of one charge and 0.7 of another: weight 0.3 at distance 0; a simulated charge itself: reused alone."""
    from millsim.pbm.cycle import charge_interpolation

    c1 = np.array([10.0, 5.0, 0.0, 2.0])
    c2 = np.array([4.0, 7.0, 3.0, 1.0])
    c3 = np.array([0.0, 0.0, 9.0, 9.0])
    k1, k2, a, d = charge_interpolation(0.3 * c1 + 0.7 * c2, [c3, c1, c2])
    assert (k1, k2) == (1, 2) and a == pytest.approx(0.3, abs=1e-12) and d < 1e-12
    assert charge_interpolation(c2, [c1, c2, c3])[:3] == (1, 1, 1.0)
    # off the line between them, the distance is what is left: 1 kg of the 17 kg target
    off = 0.5 * c1 + 0.5 * c2 + np.array([0.0, 0.0, 0.0, 1.0])
    k1, k2, a, d = charge_interpolation(off, [c1, c2])
    assert (k1, k2, a) == (0, 1, 0.5) and d == pytest.approx(1.0 / 17.0, rel=1e-12)


def test_blended_rate_matrices_keep_mass_and_interpolate_the_rates():
    """Half the rates of each of two environments: the matrices are the mean, the column sums stay zero."""
    from millsim.breakage import load_ore
    from millsim.pbm import Environment, OreBreakage, PbmGrid, Stressing, build_operators, sqrt2_size_edges_mm
    from millsim.pbm.operators import blend_operators

    grid = PbmGrid(tuple(sqrt2_size_edges_mm(20.0, 0.5)), dem_cut_mm=6.0)
    C, N, _ = grid.shape
    ore = OreBreakage.from_ore(load_ore("seed002-sag-ore"))
    energy = np.broadcast_to(np.geomspace(1.0, 500.0, 8), (C, N, 8)).copy()
    one = build_operators(grid, [ore], Environment((Stressing("body", np.full((C, N, 8), 0.01), energy, "a"),)))
    two = build_operators(grid, [ore], Environment((Stressing("body", np.full((C, N, 8), 0.03), 2 * energy, "b"),)))
    both = build_operators(grid, [ore], Environment((Stressing("body", np.full((C, N, 8), 0.005), energy, "a"),
                                                     Stressing("body", np.full((C, N, 8), 0.015), 2 * energy, "b"))))
    mix = blend_operators(one, two, 0.5)
    np.testing.assert_allclose(mix.body, both.body, rtol=0, atol=1e-14)
    assert np.abs(mix.body.sum(axis=0)).max() < 1e-15
    with pytest.raises(InputError, match="weight"):
        blend_operators(one, two, 1.5)


def test_a_hold_up_between_two_dem_charges_runs_on_their_interpolated_spectra(cycle):
    """The finished cycle, given a hold-up whose DEM-size part is half of each DEM run's charge, goes on with
    the rates interpolated half and half, without a new DEM run, and reports the mean of their powers."""
    cyc, result, out = cycle
    again = GrindingCycle.resume(out)
    again.output = None  # leave the fixture's folder as it is
    grid = result.trajectory.grid
    first, second = (np.asarray(st.dem_rock_kg) for st in again.stages)
    target = 0.5 * (first + second)
    w = again.holdup.reshape(grid.shape).copy()
    pristine = again._balance().operators.pristine
    for i in np.nonzero(grid.dem_size)[0]:
        w[:, i, :] = target[i] * pristine[:, i, :]
    again.holdup = w.ravel()
    before = len(again.trajectory)
    again.finished, again.stretch_s, again.max_stretches = False, 1e-3, before + 3
    res = again.run()
    assert len(again.stages) == 2
    # (the 1 ms stretch moves the DEM-size hold-up by about 1e-5 of itself before the charges are compared)
    assert again.reuses[0]["stages"] == [0, 1] and again.reuses[0]["weight"] == pytest.approx(0.5, abs=1e-4)
    weight = res.summary["final_spectra"]["weight"]
    assert weight == pytest.approx(0.5, abs=1e-4)
    mix_kw = weight * again.stages[0].net_power_kw + (1 - weight) * again.stages[1].net_power_kw
    assert res.summary["net_power_kw"] == pytest.approx(mix_kw, rel=1e-12)
    # the hold-up was replaced by hand, so mass is kept over each stretch after it, not since t = 0
    assert max(t.mass_balance_relative_error for t in again.trajectory[before:]) < 1e-10


def test_a_rock_collision_divides_its_energy_between_the_rock_and_the_bed_beside_it(cycle):
    """rock_bed_energy_share s_r: the bed of a ball-rock collision takes s_r of its energy, the rock (1 - s_r) of
    its share; ball-ball beds keep bed_energy_share. 0.25 against 0.5: rock energies x 1.5, rock beds x 0.5."""
    from millsim.pbm import BedCapture, environment_from_spectra
    from millsim.pbm.mill import grid_from_case

    cyc, _, _ = cycle
    grid = grid_from_case(cyc.case)
    ds = cyc.spectra_of_stage[0]

    def stressing(share):
        env = environment_from_spectra(ds, grid, [2700.0], BedCapture(rock_bed_energy_share=share))
        return {s.name: s for s in env.stressing}

    half, quarter = stressing(0.5), stressing(0.25)
    body = half["ball-rock impact"]
    live = body.rate > 0
    np.testing.assert_allclose(quarter["ball-rock impact"].specific_energy_j_per_kg[live],
                               1.5 * body.specific_energy_j_per_kg[live], rtol=1e-12)
    np.testing.assert_array_equal(quarter["ball-rock impact"].rate, body.rate)
    bed = half["ball-rock bed"]
    live = bed.rate > 0
    np.testing.assert_allclose(quarter["ball-rock bed"].specific_energy_j_per_kg[live],
                               0.5 * bed.specific_energy_j_per_kg[live], rtol=1e-12)
    np.testing.assert_array_equal(quarter["ball-ball bed"].specific_energy_j_per_kg,
                                  half["ball-ball bed"].specific_energy_j_per_kg)


def test_the_steady_approach_solves_steady_states_and_stops_at_the_dem_run_limit(cycle, tmp_path):
    """approach = "steady" on the finished cycle's spectra with no DEM run left: each steady state is solved and
    recorded, the DEM charge cannot follow, so the steady state is not reached; a feed the beds cannot break
    has no steady state and the cycle marches in time instead."""
    cyc, _, out = cycle
    again = GrindingCycle.resume(out)
    again.output = None
    again.case = again.case.with_overrides({"feed.rate": "0.05 t/h"})
    again.approach, again.finished, again.max_stretches = "steady", False, 4
    res = again.run()
    assert len(again.stages) == 2 and again.iterations
    assert again.iterations[-1]["charge_change"] > again.tolerance
    assert res.summary["steady_state_reached"] is False and res.summary["approach"] == "steady"
    assert res.summary["steady_iterations"][0]["holdup_kg"] == pytest.approx(again.iterations[0]["holdup_kg"])
    assert again.trajectory[-1].mass_balance_relative_error < 1e-10
    # the stretch from the steady state of the spectra in use leaves the hold-up where it is
    final = again.trajectory[-1].holdup_kg
    assert np.abs(final[-1] - final[0]).sum() < 1e-6 * final[0].sum()
    res.to_folder(tmp_path)
    assert (tmp_path / "pbm_convergence.png").is_file() and (tmp_path / "pbm_last_stretch.png").is_file()

    flooded = GrindingCycle.resume(out)
    flooded.output = None
    flooded.case = flooded.case.with_overrides({"feed.rate": "50 t/h"})
    flooded.approach, flooded.finished = "steady", False
    flooded.max_stretches = len(flooded.trajectory) + 1
    res = flooded.run()
    assert "no steady state" in flooded.iterations[0]["no_steady_state"]
    assert res.summary["approach"] == "dynamic" and len(flooded.trajectory) == flooded.max_stretches


def test_wegsteins_step_lands_on_the_fixed_point_of_a_linear_map():
    """T(c) = 120 - 0.5 c: from c = 200 (T = 20) and c = 110 (T = 65) the slope is -0.5, the step 1/1.5 of
    the way to T, and c = 110 + (65 - 110)/1.5 = 80 = T(80). A slope near 0 steps all the way (at most 1);
    one steady state alone gives the relaxation."""
    cyc = GrindingCycle(load_case(SMALL_SAG), relaxation=0.3)
    assert cyc._step_factor() == 0.3
    cyc.iterations = [dict(dem_charge_kg=200.0, dem_size_kg=20.0, charge_change=0.9),
                      dict(dem_charge_kg=110.0, dem_size_kg=65.0, charge_change=0.4)]
    step = cyc._step_factor()
    assert 110.0 + step * (65.0 - 110.0) == pytest.approx(80.0, rel=1e-12)
    cyc.iterations = [dict(dem_charge_kg=371.0, dem_size_kg=61.2, charge_change=0.8),
                      dict(dem_charge_kg=210.6, dem_size_kg=53.4, charge_change=0.7)]
    assert cyc._step_factor() == 1.0


def test_rocks_added_to_a_periodic_slice_touch_no_body_nor_its_image_across_the_ends(cycle):
    """free_positions in the 0.15 m periodic slice: 300 new 16 mm rocks, each clear of every body, of the bodies'
    images one period up and down, and of each other."""
    from millsim.pbm.cycle import free_positions

    cyc, _, out = cycle
    again = GrindingCycle.resume(out)
    model = again.mill_run.model
    zlo, zhi = model.sim.periodic_z
    lz = zhi - zlo
    d = np.full(300, 0.016)
    new = free_positions(model, d, np.random.default_rng(5))
    st = model.sim.state
    pos = np.asarray(st.position).copy()
    pos[:, 2] = zlo + np.mod(pos[:, 2] - zlo, lz)
    for k, p in enumerate(new):
        gap = np.abs(pos - p)
        gap[:, 2] = np.minimum(gap[:, 2], lz - gap[:, 2])
        assert np.all(np.linalg.norm(gap, axis=1) >= st.radius + 0.008 - 1e-12)
        others = np.abs(np.delete(new, k, axis=0) - p)
        others[:, 2] = np.minimum(others[:, 2], lz - others[:, 2])
        assert np.all(np.linalg.norm(others, axis=1) >= 0.016 - 1e-12)


def test_the_superficial_breakage_rate_wears_coarse_rocks_faster_per_joule(cycle):
    """Yahyaei et al. (2015): dm / m = R dE_ss, E_ss the energy per surface area; a sphere taking P W/kg then
    loses a = R P rho d / 6 of its mass a second, in proportion to its size at the same specific power."""
    from millsim.pbm import environment_from_spectra
    from millsim.pbm.mill import grid_from_case

    cyc, _, _ = cycle
    ds = cyc.spectra_of_stage[0]
    case = load_case(SMALL_SAG).with_overrides({"pbm.superficial_breakage_rate": "8 m2/kWh"})
    assert case.pbm.superficial_breakage_rate == pytest.approx(8 / 3.6e6, rel=1e-12)  # m2/J
    grid = grid_from_case(case)
    env = environment_from_spectra(ds, grid, [2700.0], superficial_rate_m2_per_kwh=8.0)
    sheared = environment_from_spectra(ds, grid, [2700.0], abrasion_rate_kg_per_j=1e-5)
    both = environment_from_spectra(ds, grid, [2700.0], abrasion_rate_kg_per_j=1e-5, superficial_rate_m2_per_kwh=8.0)
    held = ds.holdup_kg.sel(kind="rock", component=0).values
    power = ds.specific_power_cumulative.sel(kind="rock", component=0, measure="total").values[:, 0]
    d_m = np.sqrt(ds.size_class_low_m.values * ds.size_class_high_m.values)
    checked = 0
    for k in np.nonzero(held > 0)[0]:
        i = int(grid.size_index(d_m[k] * 1e3))
        if not grid.dem_size[i]:
            continue
        assert env.surface.rate[0, i] == pytest.approx(8.0 / 3.6e6 * power[k] * 2700.0 * d_m[k] / 6, rel=1e-12)
        assert both.surface.rate[0, i] == pytest.approx(env.surface.rate[0, i] + sheared.surface.rate[0, i], rel=1e-12)
        checked += 1
    assert checked >= 2


def test_the_feed_rate_that_keeps_a_dem_charge_holds_it_at_steady_state(cycle):
    """The DEM-size steady mass is proportional to the feed rate: one rescaled rate gives the charge to 1e-9."""
    from millsim.pbm import feed_rate_for_dem_charge

    cyc, _, _ = cycle
    ds = cyc.spectra_of_stage[0]
    sag = load_case(SMALL_SAG)
    for target_kg in (8.0, 16.0):
        case, pb, w = feed_rate_for_dem_charge(sag, ds, target_kg)
        held = (w.reshape(pb.grid.shape).sum(axis=(0, 2)) * pb.grid.dem_size).sum()
        assert held == pytest.approx(target_kg, rel=1e-9)
        assert np.abs(pb.derivative(w)).max() < 1e-10 * case.feed.rate
    low, _, _ = feed_rate_for_dem_charge(sag, ds, 8.0)
    high, _, _ = feed_rate_for_dem_charge(sag, ds, 16.0)
    assert high.feed.rate / low.feed.rate == pytest.approx(2.0, rel=1e-9)
    with pytest.raises(InputError, match="continuous"):
        feed_rate_for_dem_charge(sag.with_overrides({"pbm.mode": "batch"}), ds, 12.0)
    with pytest.raises(InputError, match="dem_size_kg"):
        feed_rate_for_dem_charge(sag, ds, -1.0)


def test_the_cycles_table_says_how_many_of_figure_8s_features_hold(cycle, capsys):
    from millsim.cli import _print_pbm

    _, result, out = cycle
    _print_pbm(result, out)
    text = " ".join(capsys.readouterr().out.split())  # the table's wrapping undone
    held = sum(f["holds"] for f in result.summary["breakage_rate_features"])
    assert f"{held} of 5 hold" in text
