"""A run goes on with a changed charge, and from a portable snapshot; what cannot be continued is refused clearly."""

import math

import h5py
import numpy as np
import pytest

from millsim._validation import InputError
from millsim.case import default_case
from millsim.case.build import check_charge_size, liner_penetration
from millsim.run import MillRun

QUICK = {"run.simulated": "0.3 s", "run.warmup": "0.1 s", "run.vtk_every": "0 s", "run.settle": "0.2 s"}


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    out = tmp_path_factory.mktemp("first")
    run = MillRun(default_case().with_overrides(QUICK), out)
    assert run.advance()
    return run, out


def test_a_finished_run_goes_on_with_bodies_removed_resized_and_added(finished):
    run, _ = finished
    sim = run.simulation
    t0, angle0 = sim.time, sim.wall_angle(0)
    n0, dt0 = len(sim.state), sim.time_step
    ids = sim.state.particle_id
    # three balls out, two worn to 8 mm, and four 5 mm balls near the axis, where nothing is
    add = dict(positions=[[0.0, 0.09, 0.01], [0.0, 0.09, 0.03], [0.02, 0.1, 0.02], [-0.02, 0.1, 0.04]],
               diameters=0.005, material="steel", kind="ball")
    run.change_charge(remove=ids[:3], resize=(ids[3:5], 0.008), add=add)
    assert len(sim.state) == n0 - 3 + 4 and sim.time == t0 and sim.wall_angle(0) == angle0
    assert sim.time_step < dt0  # the 5 mm balls need a shorter step (Rayleigh time scales with the radius)
    worn = np.isin(sim.state.particle_id, ids[3:5])
    assert np.allclose(sim.state.radius[worn], 0.004)
    assert np.allclose(sim.state.mass[worn], 7800 * math.pi * 0.008**3 / 6, rtol=1e-12)
    filled = run.model.ball_filling
    assert filled == pytest.approx(0.3 * (n0 - 3 - 2 * (1 - 0.8**3) + 4 * 0.5**3) / n0, rel=2e-3)
    run.continue_for(record_s=0.2, hold_s=0.05)
    assert run.advance()
    result = run.result()
    assert result.averaging_started_s == pytest.approx(t0 + 0.05, abs=2 * sim.time_step)
    assert result.summary.n_particles == n0 + 1 and result.summary.net_power_w > 0
    assert sim.time == pytest.approx(t0 + 0.25, abs=2 * sim.time_step)


def test_bodies_that_reach_into_the_liner_are_refused_and_nothing_changes(finished):
    run, _ = finished
    n = len(run.simulation.state)
    r_tip = 0.15 - 0.01  # the lifter tips of the embedded 300 mm mill with 10 mm lifters
    with pytest.raises(InputError, match="into the liner"):
        run.change_charge(add=dict(positions=[[0.0, -0.147, 0.02]], diameters=0.01, material="steel", kind="ball"))
    with pytest.raises(InputError, match="material 'rubber' is not a case material"):
        run.change_charge(add=dict(positions=[[0, 0, 0.02]], diameters=0.01, material="rubber"))
    ids = run.simulation.state.particle_id
    with pytest.raises(InputError, match="does not exist"):
        run.change_charge(resize=([ids.max() + 10], 0.01))
    assert len(run.simulation.state) == n
    # the liner's distance is the lifter profile's, at the drum's angle: a body at the shell between two
    # lifters is clear, one at a lifter tip is not
    penetration = liner_penetration(run.model, [[0.0, -(r_tip - 0.006), 0.02]], 0.005)
    assert penetration[0] < 0


def test_the_charge_changes_only_between_phases():
    run = MillRun(default_case().with_overrides(QUICK))
    run.advance(until=0.1)  # in the settling
    with pytest.raises(InputError, match="between phases"):
        run.change_charge(remove=[0])


def test_a_snapshot_continues_the_run_in_the_same_mill_only(finished, tmp_path):
    run, out = finished
    path = out / "snapshot.h5"  # written when the run last finished
    n = len(run.simulation.state)
    with h5py.File(path) as f:  # plain arrays, readable without millsim
        assert f["position"].shape == (n, 3) and f["kind"][0] == b"ball" and f.attrs["time_s"] > 0.4
        angle = float(f["wall_angle"][0])
    case = default_case().with_overrides(QUICK)
    again = MillRun.from_snapshot(case, path)
    sim = again.simulation
    assert len(sim.state) == n and sim.wall_angle(0) == angle
    assert [p.name for p in again.protocol] == ["warm-up", "record", "tail"]  # turning: no settling, no spin-up
    assert again.advance() and again.result().summary.net_power_w > 0
    other = case.with_overrides({"mill.diameter": "320 mm"})
    with pytest.raises(InputError, match="differs from those of"):
        MillRun.from_snapshot(other, path)
    (tmp_path / "bad.h5").write_bytes(b"nothing")
    with pytest.raises(InputError, match="not a readable snapshot"):
        MillRun.from_snapshot(case, tmp_path / "bad.h5")


def test_a_charge_that_would_not_fit_in_memory_is_refused_before_it_is_placed():
    """1 mm balls at J_b = 0.3 in a 5 m mill, a 1 m slice: 0.3 x 0.6 x pi (2.5 m)^2 x 1 m / (pi/6 mm^3) = 6.75
    billion balls, 6.75 TB at the engine's 1 kB a particle."""
    case = default_case().with_overrides({
        "mill.diameter": "5 m", "mill.length": "6 m", "mill.slice_length": "1 m", "liner.height": "100 mm",
        "liner.top_width": "100 mm", "charge.ball_sizes": ["1 mm"]})
    with pytest.raises(InputError, match=r"about 6,750,000,000 particles and need about 6,750 GB"):
        check_charge_size(case, memory_bytes=24e9)
    with pytest.raises(InputError, match="particles and need"):
        MillRun(case)
    assert check_charge_size(default_case()) == 1215
