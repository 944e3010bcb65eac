"""Spectra from a running mill: the energy balance against the liner's net power, repeatability, the store."""

import math

import numpy as np
import pytest

from millsim._validation import InputError
from millsim.bodies import BALL, ROCK
from millsim.dem import Materials, Simulation
from millsim.mill import DrumSlice
from millsim.spectra import SpectraRecorder, spectra_from_store

CASE = dict(diameter=0.2, length=0.04, n_lifters=8, lifter_height=0.01, lifter_width=0.01, ball_diameter=0.01)


def _mill(warmup=1.0):
    case = DrumSlice(**CASE)
    sim = case.build()
    sim.run(0.2)
    case.start_rotation(sim)
    sim.run(warmup)
    return case, sim, 2 * math.pi / case.angular_speed


@pytest.fixture(scope="module")
def steady_mill(tmp_path_factory):
    """432 balls in a 200 mm lifted drum at 75 % of critical, two revolutions recorded after 1 s; with the
    work of the contacts in progress (not yet events) where the recording starts and ends."""
    case, sim, period = _mill()
    store = tmp_path_factory.mktemp("spectra") / "events.h5"
    in_progress = [sim.contact_work_in_progress()]
    rec = SpectraRecorder(sim, period, mill_radius=case.diameter / 2, store=store, samples_per_batch=8)
    sim.run(steps=rec.steps_for_batches(2))
    in_progress.append(sim.contact_work_in_progress())
    return rec.finish(), store, sim, in_progress


def test_dissipation_of_all_classes_equals_the_net_power(steady_mill):
    """Work of the liner on the charge = energy dissipated in the collisions that ended + change of the charge's
    kinetic and potential energy + change of the work of the contacts still open (measured: 0.9967 raw, 0.9993
    with the mechanical energy, 1.00012 with both: the event accounting is the integrator's discrete work)."""
    ds, _, _, in_progress = steady_mill
    assert ds.attrs["n_batches"] == 2
    assert ds.attrs["energy_balance"] == pytest.approx(1.0, abs=0.01)
    mech = float(ds.mechanical_energy_change_j.sum())
    work = float((ds.net_power_w * ds.batch_duration_s).sum())
    dissipated = float((ds.dissipation_w * ds.batch_duration_s).sum())
    assert (dissipated + mech) / work == pytest.approx(1.0, abs=0.002)
    assert (dissipated + mech + in_progress[1] - in_progress[0]) / work == pytest.approx(1.0, abs=5e-4)
    assert ds.attrs["net_power_w"] > 0


def test_a_ball_mill_has_ball_ball_and_ball_liner_collisions_only(steady_mill):
    ds, *_ = steady_mill
    f = ds.collision_frequency
    assert f.sel(contact_class="ball-ball") > 0 and f.sel(contact_class="ball-liner") > 0
    for c in ("ball-rock", "rock-rock", "rock-liner", "ball-end", "rock-end"):
        assert f.sel(contact_class=c) == 0
    # the cumulative frequency at the lowest edge cannot exceed the collision frequency
    low = ds.cumulative_frequency.sel(measure="total").isel(energy_j=0)
    assert np.all(low.values <= f.values + 1e-12)
    # E80 > E50 where both are resolved
    p = ds.energy_percentile_j.sel(contact_class="ball-ball", measure="total")
    assert float(p.sel(quantile=0.8)) > float(p.sel(quantile=0.5)) > 0


def test_the_store_gives_the_same_spectra(steady_mill):
    ds, store, *_ = steady_mill
    again = spectra_from_store(store, mill_radius=CASE["diameter"] / 2)
    for name in ("cumulative_frequency", "collision_count", "specific_cumulative_frequency", "holdup_kg", "section_rsd"):
        np.testing.assert_array_equal(again[name].values, ds[name].values)
    # energy sums are grouped in other blocks (per sample, not per engine flush): equal to round-off
    for name in ("dissipation_rate", "specific_power_cumulative", "net_power_w"):
        np.testing.assert_allclose(again[name].values, ds[name].values, rtol=1e-12, atol=1e-18)
    assert again.attrs["energy_balance"] == pytest.approx(ds.attrs["energy_balance"], rel=1e-12)


def test_same_case_same_seed_same_spectra():
    results = []
    for _ in range(2):
        case, sim, period = _mill(warmup=0.2)
        rec = SpectraRecorder(sim, 0.1, samples_per_batch=2)
        sim.run(0.2)
        results.append(rec.finish())
    a, b = results
    assert a.attrs["n_batches"] == 2
    for name in ("cumulative_frequency", "dissipation_rate", "specific_cumulative_frequency", "net_power_w"):
        np.testing.assert_array_equal(a[name].values, b[name].values)


def test_no_whole_batch_is_an_error():
    case, sim, period = _mill(warmup=0.0)
    rec = SpectraRecorder(sim, 1.0)
    sim.run(0.05)
    with pytest.raises(InputError, match="no whole batch"):
        rec.finish()


def test_recorder_bad_input():
    mats = Materials().add("steel", 7800.0, 1e8, 0.3)
    mats.set_pair("steel", "steel", 0.6, 0.3)
    with pytest.raises(InputError, match="no particles"):
        SpectraRecorder(Simulation(mats), 1.0)
    case, sim, _ = _mill(warmup=0.0)
    with pytest.raises(InputError, match="batch_duration"):
        SpectraRecorder(sim, 0.0)
    with pytest.raises(InputError, match="wall_roles"):
        SpectraRecorder(sim, 1.0, wall_roles=["liner", "end"])
    with pytest.raises(InputError, match="gap_fraction"):
        SpectraRecorder(sim, 1.0, gap_fraction=-0.5)
    with pytest.raises(InputError, match="mill_radius"):
        SpectraRecorder(sim, 1.0, mill_radius=0.0)
    with pytest.raises(InputError, match="split_moduli.*Young"):
        SpectraRecorder(sim, 1.0, split_moduli={"steel": (-2e11, 0.3)})
    with pytest.raises(InputError, match="split_moduli.*Poisson"):
        SpectraRecorder(sim, 1.0, split_moduli={"steel": (2e11, 0.7)})
    with pytest.raises(InputError, match="not defined"):
        SpectraRecorder(sim, 1.0, split_moduli={"granite": (70e9, 0.25)})
    with pytest.raises(InputError, match="samples_per_batch"):
        SpectraRecorder(sim, 1.0, samples_per_batch=0)
    with pytest.raises(InputError, match="capture_check_every"):
        SpectraRecorder(sim, 1.0, capture_check_every=-1.0)


def test_a_missing_store_says_how_to_record_events(tmp_path):
    with pytest.raises(InputError, match="--record-events"):
        spectra_from_store(tmp_path / "events.h5")


@pytest.fixture(scope="module")
def ball_and_rock_mill():
    """288 balls of 10 mm and 144 rocks of 6 mm in the same drum: every contact class but the end walls."""
    from millsim.dem import ContactModel
    from millsim.geometry import lifter_liner_mesh

    case = DrumSlice(**CASE)
    sites = case.initial_positions()
    rock = np.arange(len(sites)) % 3 == 0
    mats = Materials().add("steel", 7800.0, 1e8, 0.3).add("ore", 2700.0, 1e8, 0.25).add("liner", 7800.0, 1e8, 0.3)
    for a, b, mu in (("steel", "steel", 0.35), ("steel", "ore", 0.5), ("ore", "ore", 0.5), ("steel", "liner", 0.5),
                     ("ore", "liner", 0.5)):
        mats.set_pair(a, b, 0.6, mu, 0.05)
    sim = Simulation(mats, ContactModel("hertz", rolling="epsd2"), gravity=(0, -9.81, 0), periodic_z=(0, CASE["length"]))
    sim.add_wall(lifter_liner_mesh(CASE["diameter"], CASE["length"], CASE["n_lifters"], CASE["lifter_height"],
                                   CASE["lifter_width"], "liner"))
    sim.add_particles(sites[~rock], 0.005, "steel", particle_type=BALL)
    sim.add_particles(sites[rock], 0.003, "ore", particle_type=ROCK)
    sim.run(0.2)
    case.start_rotation(sim)
    sim.run(0.6)
    rec = SpectraRecorder(sim, 0.25, mill_radius=CASE["diameter"] / 2, capture_check_every=0.002,
                          split_moduli={"steel": (200e9, 0.3), "ore": (70e9, 0.25), "liner": (200e9, 0.3)})
    sim.run(steps=rec.steps_for_batches(2))
    return rec.finish()


def test_rock_classes_and_specific_power(ball_and_rock_mill):
    ds = ball_and_rock_mill
    f = ds.collision_frequency
    for c in ("ball-ball", "ball-rock", "rock-rock", "ball-liner", "rock-liner"):
        assert f.sel(contact_class=c) > 0, c
    assert f.sel(contact_class="ball-end") == 0 and f.sel(contact_class="rock-end") == 0
    # the 6 mm rocks sit in the 5.66-8 mm class; W_s there is finite and falls with specific energy
    ws = ds.specific_power_cumulative.sel(kind="rock", component=0, measure="total")
    held = ds.holdup_kg.sel(kind="rock", component=0)
    k = int(np.argmax(held.values))
    assert ds.size_class.values[k] == "5.66-8 mm"
    assert held.values[k] == pytest.approx(144 * 2700 * 4 / 3 * math.pi * 0.003**3, rel=1e-12)
    curve = ws.isel(size_class=k).values
    assert np.all(np.isfinite(curve)) and curve[0] > 0 and np.all(np.diff(curve) <= 1e-15)
    assert 0.0 < ds.attrs["unsuccessful_share"] < 1.0
    assert np.all(np.isfinite(ds.section_rsd.values))
    # 0.6 s after the drum starts the charge is still settling into its motion, so the balance holds
    # with the change of its mechanical energy: work in = dissipation + d(E_kin + E_pot)
    work = float((ds.net_power_w * ds.batch_duration_s).sum())
    dissipated = float((ds.dissipation_w * ds.batch_duration_s).sum())
    assert (dissipated + float(ds.mechanical_energy_change_j.sum())) / work == pytest.approx(1.0, abs=0.01)


def test_figures_of_a_ball_and_rock_mill(ball_and_rock_mill, tmp_path):
    from millsim.plots.spectra import plot_class_spectra, plot_run_comparison, plot_specific_power

    plot_specific_power(ball_and_rock_mill, tmp_path / "ws.png")
    plot_class_spectra(ball_and_rock_mill, tmp_path / "classes.png")
    plot_run_comparison({"a": ball_and_rock_mill, "b": ball_and_rock_mill}, tmp_path / "runs.png")
    for name in ("ws.png", "classes.png", "runs.png"):
        assert (tmp_path / name).stat().st_size > 5000
