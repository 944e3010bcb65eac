"""The population balance of a case on its own DEM spectra: the Python call, `millsim pbm`, bad input."""

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from millsim._validation import InputError
from millsim.case import default_grinding_case_text, load_case
from millsim.cli import app
from millsim.pbm import BedCapture, PbmGrid, environment_from_spectra, run_pbm, sqrt2_size_edges_mm
from millsim.run import run_case

QUICK = {"run.simulated": "0.4 s", "run.warmup": "0.1 s", "run.vtk_every": "0 s", "run.settle": "0.2 s",
         "pbm.duration": "4 min", "pbm.outputs": 5}


@pytest.fixture(scope="module")
def grinding(tmp_path_factory):
    case = load_case(default_grinding_case_text()).with_overrides(QUICK)
    out = tmp_path_factory.mktemp("grinding")
    result = run_case(case, output=out)
    return case, result, out


def test_batch_grinding_conserves_mass_and_gets_finer(grinding):
    case, run, _ = grinding
    result = run_pbm(case, run.spectra, net_power_w=run.summary.net_power_kw * 1e3)
    s = result.summary
    assert s["mass_balance_relative_error"] < 1e-10
    sizes = result.trajectory.holdup_kg.sum(axis=(1, 3))
    passing = np.cumsum(sizes[:, ::-1], axis=1)[:, ::-1] / sizes.sum(axis=1, keepdims=True)
    assert np.all(np.diff(passing[:, 1:], axis=0) > 0)  # finer at every sieve, at every step in time
    assert np.all(np.diff(s["p80_mm_by_time"]) < 0)
    assert "breakage_rate_features" not in s  # Figure 8's features are those of AG/SAG mills (DEM-size rock)
    # the charge: the ball bed's voids (40 % of 30 % of the mill) filled by an ore bed of 40 % porosity
    charge_kg = 0.3 * (math.pi * 0.15**2 * 0.3) * 0.4 * 0.6 * 2700.0
    assert s["holdup_kg"] == pytest.approx(charge_kg, rel=1e-10)  # a batch keeps its charge
    assert s["specific_energy_kwh_per_t"] == pytest.approx(run.summary.net_power_kw * 240.0 / 3600.0 / (charge_kg / 1e3),
                                                           rel=1e-12)


def test_millsim_pbm_on_a_results_folder_gives_the_python_numbers(grinding):
    case, run, out = grinding
    res = CliRunner().invoke(app, ["pbm", str(out)])
    assert res.exit_code == 0, res.output
    written = json.loads((out / "pbm_summary.json").read_text())
    expected = run_pbm(case, run.spectra, net_power_w=run.summary.net_power_kw * 1e3).summary
    assert written["p80_mm_by_time"] == expected["p80_mm_by_time"]
    assert written["mass_balance_relative_error"] < 1e-10
    for name in ("pbm.nc", "pbm_size_distributions.png", "pbm_breakage_rates.png", "pbm_convergence.png"):
        assert (out / name).is_file()


def test_bed_capture_is_the_monolayer_disc_and_scales_with_frequency(grinding):
    _, run, _ = grinding
    capture = BedCapture(porosity=0.4, layers=1.0)
    # two 10 mm balls: R* = 2.5 mm; 2 mm particles: 2 pi R* x^2 rho (1 - eps)
    assert capture.captured_mass_kg(2e-3, 2.5e-3, 2700.0) == pytest.approx(
        2 * math.pi * 2.5e-3 * 4e-6 * 2700.0 * 0.6, rel=1e-14)
    grid = PbmGrid(tuple(sqrt2_size_edges_mm(4.0, 0.1)))
    one = environment_from_spectra(run.spectra, grid, [2700.0], capture, length_scale=1.0, ball_diameter_m=0.01)
    six = environment_from_spectra(run.spectra, grid, [2700.0], capture, length_scale=6.0, ball_diameter_m=0.01)
    for a, b in zip(one.stressing, six.stressing):
        np.testing.assert_allclose(b.rate, 6.0 * a.rate, rtol=1e-14)
        np.testing.assert_array_equal(b.specific_energy_j_per_kg, a.specific_energy_j_per_kg)
    bb = one.stressing[0]
    assert bb.name == "ball-ball bed"
    freq = float(run.spectra["collision_frequency"].sel(contact_class="ball-ball"))
    x = grid.representative_size_mm[0] * 1e-3
    # every ball-ball collision (none unsuccessful without rocks) captures m_c of the top class
    assert bb.rate[0, 0].sum() == pytest.approx(freq * capture.captured_mass_kg(x, 2.5e-3, 2700.0), rel=1e-9)


def test_bad_pbm_input_names_the_field(grinding):
    case, run, _ = grinding
    text = default_grinding_case_text()
    with pytest.raises(InputError, match="pbm.bottom_size"):
        load_case(text.replace('bottom_size = "0.038 mm"', 'bottom_size = "8 mm"'))
    with pytest.raises(InputError, match=r"needs a \[feed\] and a \[grate\]"):
        load_case(text.replace('mode = "batch"', 'mode = "continuous"'))
    grate = '\n[grate]\naperture = "6 mm"\nfine_size = "0.5 mm"\nmax_discharge_rate = "0.01 1/s"\n'
    with pytest.raises(InputError, match="grate.aperture"):
        load_case(text + grate)
    feed = '\n[feed]\nrate = "0.1 t/h"\nsizes = ["4 mm", "2 mm"]\npassing = [90.0, 10.0]\n'
    with pytest.raises(InputError, match="100 %"):
        load_case(text + feed)
    for field, value in (("pbm.superficial_breakage_rate", "-2 m2/kWh"), ("pbm.abrasion_rate", "-1e-6 kg/J")):
        with pytest.raises(InputError, match=rf"{field.replace('.', r'[.]')} = .* must be >= 0"):
            case.with_overrides({field: value})
    with pytest.raises(InputError, match="wrong dimension"):
        case.with_overrides({"pbm.superficial_breakage_rate": "8 kg/J"})
    with pytest.raises(InputError, match="not in the library"):
        run_pbm(case.with_overrides({"pbm.components.0.ore": "unobtainium"}), run.spectra)
    other = run.spectra.copy()
    other.attrs["case"] = "another mill"
    with pytest.raises(InputError, match="another mill"):
        run_pbm(case, other)


def test_a_continuous_ball_mill_approaches_its_steady_state_and_discharges_its_feed(grinding):
    case, run, _ = grinding
    text = default_grinding_case_text().replace('mode = "batch"', 'mode = "continuous"').replace(
        'duration = "10 min"', 'duration = "48 h"')
    text += ('\n[feed]\nrate = "0.005 t/h"\nsizes = ["4 mm", "2 mm", "0.5 mm"]\npassing = [100.0, 50.0, 10.0]\n'
             '\n[grate]\naperture = "1 mm"\nfine_size = "0.1 mm"\nmax_discharge_rate = "0.01 1/s"\n')
    continuous = load_case(text).with_overrides({k: v for k, v in QUICK.items() if k.startswith("run.")})
    result = run_pbm(continuous, run.spectra, net_power_w=run.summary.net_power_kw * 1e3)
    s = result.summary
    assert s["mass_balance_relative_error"] < 1e-10
    # damage makes the approach slow: on the short DEM run's spectra the hold-up's gap to the steady state falls by
    # e in several hours of mill time, how many depending on the DEM run's realisation; after 48 h the mill holds
    # within 2 % of the direct steady state and discharges what it is fed to 1 %
    assert s["holdup_kg"] == pytest.approx(s["steady_holdup_kg"], rel=0.02)
    assert s["throughput_t_per_h"] == pytest.approx(0.005, rel=0.01)
    assert s["specific_energy_kwh_per_t"] == pytest.approx(run.summary.net_power_kw / s["throughput_t_per_h"],
                                                           rel=1e-12)
    assert s["product_p80_mm"] < 1.0 < s["feed_p80_mm"]  # nothing coarser than the grate gets out for long
    # the hold-up as a bed of 40 % porosity in the 0.3 m x 0.3 m mill
    assert s["holdup_bed_filling"] == pytest.approx(s["holdup_kg"] / (2700.0 * 0.6 * math.pi * 0.15**2 * 0.3),
                                                    rel=1e-12)


def test_the_grate_discharge_rate_from_the_slurry_flow(grinding):
    """grate.open_area with feed.water: Q = water + solids / rho, J_s by Morrell & Stephenson at Q, d_max = Q / (J_s V)."""
    from millsim.pbm import grate_slurry_holdup
    from millsim.pbm.mill import grate_discharge_from_case

    text = default_grinding_case_text().replace('mode = "batch"', 'mode = "continuous"')
    feed = ('\n[feed]\nrate = "0.005 t/h"\nsizes = ["4 mm", "2 mm", "0.5 mm"]\npassing = [100.0, 50.0, 10.0]\n'
            'water = "0.004 m3/h"\n')
    grate = '\n[grate]\naperture = "1 mm"\nfine_size = "0.1 mm"\nopen_area = "5 cm2"\nradial_position = 0.6\n'
    case = load_case(text + feed + grate)
    q = 0.004 + 5.0 / 2700.0  # m3/h
    j_s = grate_slurry_holdup(q, 5e-4, 0.6, case.speed_fraction_critical(), 0.3)
    discharge = grate_discharge_from_case(case)
    assert discharge.slurry_holdup == pytest.approx(j_s, rel=1e-12)
    assert discharge.max_rate_per_s == pytest.approx(q / 3600.0 / (j_s * math.pi * 0.15**2 * 0.3), rel=1e-12)
    again = case.with_overrides({"run.seed": 2})  # optional quantities keep their units through overrides
    assert (again.grate.open_area, again.feed.water) == (case.grate.open_area, case.feed.water)
    with pytest.raises(InputError, match="feed.water"):
        load_case(text + feed.replace('water = "0.004 m3/h"\n', '') + grate)
    with pytest.raises(InputError, match="one or the other"):
        load_case(text + feed + grate + 'max_discharge_rate = "0.01 1/s"\n')
    with pytest.raises(InputError, match="open_area and radial_position"):
        load_case(text + feed + grate.replace("radial_position = 0.6\n", ""))
    with pytest.raises(InputError, match="grate.radial_position"):
        load_case(text + feed + grate.replace("radial_position = 0.6", "radial_position = 1.5"))
