"""The headline claims of VALIDATION.md: ``pytest -m validate`` (with the repose tests of tests/calibration, 19.8
minutes on 2 cores on 2026-12-17; VALIDATION.md gives each test's time and the machine's speed then).

Each test runs what VALIDATION.md reports and asserts the tolerance stated there: the drum-slice bench
cases on the bench's own schedule against LIGGGHTS 3.8's powers (../shared/bench/README.md), the example
mills against Morrell's C-model (the SAG mills over 2 s after their warm-up), the power's insensitivity
to contact stiffness, and the pilot SAG mill's apparent breakage rates against seed 000's Figure 8.
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.validate

ROOT = Path(__file__).parents[2]


def _bench(*args):
    """The last line of ``benchmarks/drum_slice.py ARGS`` (its JSON result)."""
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "drum_slice.py"), *args], capture_output=True,
                         text=True, timeout=1800, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


# LIGGGHTS 3.8 on 2 ranks, W per metre of slice (../shared/bench/README.md). The layered lattices are not here:
# whether a charge keeps that start's z layers (LIGGGHTS' 3105 W/m on S, 3140 on M) or mixes out of them (millsim's
# 3675 on S, 3810 on M) is decided by round-off, not by the contact laws (VALIDATION.md, case M and 2026-12-18).
@pytest.mark.parametrize("case, start, liggghts_w_per_m", [
    ("S", "z-jittered", 3858.0),
    ("M", "z-jittered", 3878.0),
])
def test_drum_slice_power_agrees_with_liggghts_within_3_percent(case, start, liggghts_w_per_m):
    result = _bench("--case", case, *(["--z-jitter"] if start == "z-jittered" else []))
    assert result["power_w_per_m"] == pytest.approx(liggghts_w_per_m, rel=0.03)


# The example mills: DEM net power against Morrell's k P_net (what a shell torque measures), within 15 %. The
# SAG mills are run to the end of their own warm-up (an automatic one at its cap) and then 2 s of power, not their
# files' whole revolutions: 2 s is 11 to 15 lifter passings in each (16 lifters at 2.53 s a revolution, 25 at
# 4.3 s, 48 at 6.35 s), so a part-revolution mean, with the 15 % tolerance far wider than the lifters' ripple; it
# saves a fifth to nearly half of each run. The lab mill runs as its file says.
@pytest.mark.parametrize("example, record_s", [("lab_ball_mill.toml", None), ("pilot_sag_seed000.toml", 2.0),
                                               ("sag_5250x500_seed002.toml", 2.0),
                                               ("sag_34x17ft_slice_seed001.toml", 2.0)])
def test_example_mill_power_within_15_percent_of_morrell(example, record_s):
    from millsim.case import load_case
    from millsim.run import run_case

    case = load_case(ROOT / "examples" / example).with_overrides({"run.vtk_every": "0 s"})
    if record_s is not None:
        warmup = case.run.longest_warmup
        case = case.with_overrides({"run.warmup": f"{warmup:g} s", "run.simulated": f"{warmup + record_s:g} s"})
    summary = run_case(case).summary
    assert summary.model_cross_checks["dem_over_morrell_charge_power"] == pytest.approx(1.0, abs=0.15)


def test_lab_mill_power_is_insensitive_to_contact_stiffness():
    """Young's modulus 0.5x and 2x of the embedded lab mill's 100 MPa: the net power within 5 %."""
    from millsim.case import default_case
    from millsim.run import run_case

    base = default_case().with_overrides({"run.vtk_every": "0 s", "run.warmup": "1.5 s", "run.simulated": "4 s"})
    power = {}
    for factor in (0.5, 1.0, 2.0):
        modulus = {f"materials.{m}.youngs_modulus": f"{factor * 100:g} MPa" for m in base.materials}
        power[factor] = run_case(base.with_overrides(modulus)).summary.net_power_w
    assert power[0.5] == pytest.approx(power[1.0], rel=0.05)
    assert power[2.0] == pytest.approx(power[1.0], rel=0.05)


def test_the_pilot_sag_mill_at_its_filling_has_figure_8s_breakage_rates():
    """Seed 000 Figure 8 (right) for the pilot SAG mill at its stated 15 % ore: with a 3 % minimum stressing energy
    and Yahyaei et al.'s superficial breakage rate of 8 per kWh/m2 (their pilot mills: 2 to 16), the steady state
    at the feed rate that holds the DEM's own charge has rates low for fines, a maximum between 5 and 30 mm, a dip
    between 30 and 60 mm, a rise to the top size and surface breakage above body breakage at the top (one DEM run
    of 6.8 s, as ``validation/pilot_figure8_map.py`` on a quick cycle's first run)."""
    from millsim.case import load_case
    from millsim.pbm import breakage_rate_features, feed_rate_for_dem_charge
    from millsim.run import run_case

    case = load_case(ROOT / "examples" / "pilot_sag_seed000.toml").with_overrides(
        {"run.vtk_every": "0 s", "run.simulated": "6 s", "run.warmup": "3 s"})
    assert case.pbm.minimum_energy_ratio == 0.03 and case.pbm.superficial_breakage_rate * 3.6e6 == pytest.approx(8.0)
    spectra = run_case(case).spectra
    charge_kg = float(spectra.holdup_kg.sel(kind="rock").sum()) * case.mill.length / case.simulated_length()
    _, pb, w = feed_rate_for_dem_charge(case, spectra, charge_kg)
    x = pb.grid.representative_size_mm[:-1]
    rates = {k: v[0, :-1] for k, v in pb.apparent_breakage_rates(w).items()}
    features = breakage_rate_features(x, rates["body"], rates["bed"], rates["surface"])
    assert [(name, holds) for name, _, holds in features] == [(name, True) for name, _, _ in features]
