"""Toe and shoulder of a charge of known shape; steady state of a signal of known decay."""

import math

import numpy as np
import pytest

from millsim._validation import InputError
from millsim.mill.charge_motion import ChargeShape, steady_state_time


def kidney(toe, shoulder, n=20000, seed=0):
    """Points filling the annular sector from the toe round the bottom to the shoulder (+2 pi)."""
    rng = np.random.default_rng(seed)
    theta = rng.uniform(toe, shoulder + 2 * math.pi, n)
    r = np.sqrt(rng.uniform(0.10**2, 0.14**2, n))
    return np.c_[r * np.cos(theta), r * np.sin(theta), np.zeros(n)]


@pytest.mark.parametrize("toe, shoulder", [(3.9, 0.8), (4.2, 1.1), (3.5, 0.3)])
def test_toe_and_shoulder_of_a_known_charge_within_one_bin(toe, shoulder):
    shape = ChargeShape(0.12, 0.14, bin_deg=5.0)
    pos = kidney(toe, shoulder)
    shape.add(pos, np.full(len(pos), 0.005))
    t, s = shape.angles()
    assert t == pytest.approx(toe, abs=math.radians(5.0))
    assert s == pytest.approx(shoulder, abs=math.radians(5.0))


def test_a_clockwise_mill_reads_the_same_angles_mirrored():
    pos = kidney(3.9, 0.8)
    pos[:, 0] *= -1.0
    shape = ChargeShape(0.12, 0.14, clockwise=True)
    shape.add(pos, np.full(len(pos), 0.005))
    t, s = shape.angles()
    assert t == pytest.approx(3.9, abs=math.radians(5.0)) and s == pytest.approx(0.8, abs=math.radians(5.0))


def test_a_centrifuged_charge_has_no_toe():
    rng = np.random.default_rng(1)
    theta = rng.uniform(0, 2 * math.pi, 20000)
    pos = np.c_[0.13 * np.cos(theta), 0.13 * np.sin(theta), np.zeros(20000)]
    shape = ChargeShape(0.12, 0.14)
    shape.add(pos, np.full(len(pos), 0.005))
    with pytest.raises(InputError, match="centrifuged"):
        shape.angles()


def test_steady_state_of_an_exponential_approach():
    # exp(-t/tau): window means fall below the band at t = tau ln(w / (band (1 - exp(-w)))) = 4.48 s
    t = np.arange(0.0, 20.0, 0.01)
    res = steady_state_time(t, np.exp(-t), window=0.25, band=0.01)
    assert 4.25 <= res.time_s <= 4.75
    assert abs(res.final_mean) < 1e-6


def test_a_drifting_signal_never_reaches_steady_state():
    t = np.arange(0.0, 10.0, 0.01)
    assert steady_state_time(t, 0.1 * t, window=0.5, band=0.01).time_s is None


def _approach(tau, t_end=6.0, dt=0.01):
    t = np.arange(dt, t_end, dt)
    com = np.stack([0.05 * (1 - np.exp(-t / tau)), -0.08 + 0.02 * np.exp(-t / tau), np.zeros_like(t)], 1)
    power = 100.0 * (1 - 0.8 * np.exp(-t / tau)) + 2.0 * np.sin(2 * math.pi * 8 * t)  # lifter ripple
    return t, com, power


def test_auto_warmup_waits_for_centre_of_mass_and_power():
    """Centre of mass and power approach steady values with tau = 0.3 s; band 1 mm and 5 %: the last three
    half-second windows agree once exp(-t/tau) has fallen to ~1 %, near t = 1.5-2 s."""
    t, com, power = _approach(0.3)
    from millsim.mill.charge_motion import warmed_up

    done = [warmed_up(t[t <= e], com[t <= e], power[t <= e], 0.0, 0.5, 1e-3) for e in np.arange(0.5, 6.0, 0.25)]
    first = 0.5 + 0.25 * done.index(True)
    assert 1.25 <= first <= 2.5 and all(done[done.index(True):])
    # a power still rising (by 7 % a second at the end) never counts as steady, however still the charge
    assert not warmed_up(t, com, power * (1 + 0.5 * t), 0.0, 0.5, 1e-3)


def test_velocity_field_of_a_rigidly_rotating_disc():
    """Particles of a disc turning at omega: each cell's mean velocity is omega x r at its centre (to the
    spread within the cell), the solids fraction their volume over the cell's."""
    from millsim.mill.charge_motion import VelocityField

    rng = np.random.default_rng(1)
    p = rng.uniform(-0.1, 0.1, (200000, 3))
    p[:, 2] = 0.0
    omega = 3.0
    v = np.stack([-omega * p[:, 1], omega * p[:, 0], np.zeros(len(p))], 1)
    field = VelocityField(0.1, 0.05, n=10)
    field.add(p, v, np.full(len(p), 1e-4))
    vx, vy = field.mean_velocity()
    c = 0.5 * (field.edges[1:] + field.edges[:-1])
    xx, yy = np.meshgrid(c, c)
    assert vx == pytest.approx(-omega * yy, abs=omega * 0.02 * 0.003 + 2e-3)
    assert vy == pytest.approx(omega * xx, abs=2e-3)
    cell = 0.02**2 * 0.05
    expected = 2000 * 4 / 3 * math.pi * 1e-12 / cell  # 2000 particles a cell on average
    assert field.solids_fraction().mean() == pytest.approx(expected, rel=1e-9)
