"""Regression guard of the embedded `millsim run` case (the lab ball mill, seed 12345, its full protocol).

The reference values are the mean of eight runs with seeds 12345 and 1-7 (2026-12-16,
`python -c "from millsim.run import run_case; ..."` with `run.seed` overridden); the tolerance is four
seed-to-seed standard deviations. A change that only reorders floating-point sums gives a trajectory that
differs like another seed's, which this lets through; a change of the physics by more than about 1.5 % of
the power does not.

| quantity | mean of 8 seeds | seed-to-seed standard deviation |
| --- | --- | --- |
| net power of the 50 mm slice | 15.917 W | 0.067 W (0.42 %) |
| dissipation / net power (spectra) | 1.0033 | 0.0027 |
| ball-ball collisions per second | 214 109 | 1 609 (0.75 %) |
| ball-liner collisions per second | 11 568 | 155 (1.3 %) |
| toe / shoulder | 240 / 35 deg | one 5-degree bin (one seed of eight: shoulder 30) |
"""

import pytest

from millsim.case import default_case
from millsim.run import run_case


@pytest.fixture(scope="module")
def embedded_run():
    return run_case(default_case().with_overrides({"run.vtk_every": "0 s"}))


def test_net_power_of_the_embedded_case(embedded_run):
    s = embedded_run.summary
    assert s.seed == 12345 and s.n_particles == 1215
    assert s.net_power_w == pytest.approx(15.917, abs=4 * 0.067)
    assert s.net_power_kw == pytest.approx(s.net_power_w * 6 / 1000, rel=1e-12)  # the 300 mm mill from 50 mm
    assert s.net_power_w_stderr < 0.2  # two revolutions or more averaged
    assert s.warmup_reached_steady and s.power_averaged_over_revolutions >= 2


def test_energy_balance_of_the_embedded_case(embedded_run):
    """Dissipation over the liner's work: 1.0033 +/- 0.011 raw; with the change of the charge's kinetic and
    potential energy over the recorded revolutions, within 0.5 % of 1."""
    s, ds = embedded_run.summary, embedded_run.spectra
    assert s.energy_balance == pytest.approx(1.0033, abs=4 * 0.0027)
    work = float((ds.net_power_w * ds.batch_duration_s).sum())
    dissipated = float((ds.dissipation_w * ds.batch_duration_s).sum())
    assert (dissipated + float(ds.mechanical_energy_change_j.sum())) / work == pytest.approx(1.0, abs=0.005)


def test_collision_frequencies_of_the_embedded_case(embedded_run):
    f = embedded_run.summary.collision_frequency_per_s
    assert f["ball-ball"] == pytest.approx(214_109, abs=4 * 1609)
    assert f["ball-liner"] == pytest.approx(11_568, abs=4 * 155)
    assert set(f) == {"ball-ball", "ball-liner"}  # a ball mill: no rock classes, no end walls (a periodic slice)


def test_toe_and_shoulder_of_the_embedded_case(embedded_run):
    s = embedded_run.summary
    assert s.toe_angle_deg == pytest.approx(240.0, abs=5.0 + 1e-9)
    assert s.shoulder_angle_deg == pytest.approx(35.0, abs=5.0 + 1e-9)
    # Morrell (1996) at the achieved filling and the speed's share of the inside-liner critical speed
    assert s.model_cross_checks["morrell_toe_deg"] == pytest.approx(231.69, abs=0.01)
    assert s.model_cross_checks["morrell_shoulder_deg"] == pytest.approx(48.56, abs=0.01)
