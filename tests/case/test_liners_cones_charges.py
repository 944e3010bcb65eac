"""Liner and charge options of case files: cone ends, wave liners, flat plates, face angles, seasoned
ball charges, automatic warm-up and drive losses."""

import math
import re

import numpy as np
import pytest

from millsim._validation import InputError
from millsim.case import build_mill, default_case_text, load_case
from millsim.case.build import liner_profile
from millsim.mill.charge import seasoned_ball_charge


def _full_length(text, length="60 mm"):
    return re.sub(r"slice_length = .*\n", "", text).replace('length = "300 mm"', f'length = "{length}"')


def test_a_mill_with_cone_ends_holds_its_charge_in_the_belly_and_turns_its_cones():
    text = _full_length(default_case_text()).replace(
        'length = "60 mm"', 'length = "60 mm"\ncone_length = "40 mm"\ntrunnion_diameter = "100 mm"')
    case = load_case(text)
    model = build_mill(case)
    assert len(model.drum_walls) == 3 and model.z_belly == pytest.approx(0.04)
    z = model.sim.state.position[:, 2]
    assert z.min() >= 0.04 and z.max() <= 0.10 + 1e-12  # placed in the belly, between the cones
    model.start_rotation()
    assert all(model.sim.wall_rotation(w)[1] == pytest.approx(model.angular_speed) for w in model.drum_walls)
    # each cone meets the shell at D/2 and the trunnion at 50 mm
    for w in model.drum_walls[1:]:
        v = model.sim.walls[w].vertices
        rho = np.hypot(v[:, 0], v[:, 1])
        assert rho.max() == pytest.approx(0.15, rel=1e-9)
        assert rho[rho > 1e-9].min() == pytest.approx(0.05, rel=1e-9)
    assert load_case(case.resolved_toml()) == case


@pytest.mark.parametrize("extra, message", [
    ('cone_length = "40 mm"', "both cone_length and trunnion_diameter"),
    ('cone_length = "40 mm"\ntrunnion_diameter = "400 mm"', "smaller than mill.diameter"),
    ('cone_length = "-40 mm"\ntrunnion_diameter = "100 mm"', "cone_length"),
])
def test_bad_cone_ends_name_the_field(extra, message):
    text = _full_length(default_case_text()).replace('length = "60 mm"', f'length = "60 mm"\n{extra}')
    with pytest.raises(InputError, match=message):
        load_case(text)


def test_a_wave_liner_has_its_crests_and_troughs_where_asked():
    text = default_case_text().replace('type = "lifters"\ncount = 8\nheight = "10 mm"',
                                       'type = "wave"\ncount = 12\nheight = "8 mm"')
    case = load_case(text)
    rho = np.hypot(*liner_profile(case).T)
    assert rho.max() == pytest.approx(0.15, abs=1e-12) and rho.min() == pytest.approx(0.142, abs=1e-12)
    model = build_mill(case)
    r = model.sim.state.radius
    p = model.sim.state.position
    assert (np.hypot(p[:, 0], p[:, 1]) + r).max() <= 0.142 + 1e-12  # placed inside the crests


def test_flat_plates_are_chords_between_the_lifters():
    case = load_case(default_case_text().replace('top_width = "10 mm"', 'top_width = "10 mm"\nplates = "flat"'))
    prof = liner_profile(case)
    curved = liner_profile(load_case(default_case_text()))
    assert len(prof) == 8 * 4  # four corners of each bar, nothing between bars
    assert len(curved) > len(prof)
    # the middle of a plate lies on the chord, inside the shell by R (1 - cos(half the gap))
    a, b = prof[3], prof[4]  # base corner of bar 0, base corner of bar 1
    mid = np.hypot(*(0.5 * (a + b)))
    half_gap = 0.5 * math.acos(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)))
    assert mid == pytest.approx(np.linalg.norm(a) * math.cos(half_gap), rel=1e-12)


def test_a_face_angle_gives_a_trapezoidal_base():
    case = load_case(default_case_text().replace('top_width = "10 mm"', 'top_width = "10 mm"\nface_angle = 30'))
    assert case.liner.base_width == pytest.approx(0.010 + 2 * 0.010 * math.tan(math.radians(30)), rel=1e-12)
    assert load_case(case.resolved_toml()) == case
    with pytest.raises(InputError, match="base_width or face_angle"):
        load_case(default_case_text().replace('top_width = "10 mm"',
                                              'top_width = "10 mm"\nface_angle = 30\nbase_width = "20 mm"'))


def test_seasoned_charge_follows_the_linear_wear_law():
    """Balls wearing at a constant rate of diameter loss: equal numbers of balls per mm of diameter,
    mass finer than d = (d^4 - d_0^4)/(D^4 - d_0^4)."""
    sizes, fractions = seasoned_ball_charge(0.100, 0.025, n_classes=12)
    assert fractions.sum() == pytest.approx(1.0, abs=1e-12)
    edges = np.geomspace(0.025, 0.100, 13)
    number_per_width = fractions / sizes**3 / np.diff(edges)
    assert number_per_width / number_per_width.mean() == pytest.approx(np.ones(12), rel=1e-9)
    assert fractions[-1] == pytest.approx((0.1**4 - edges[-2] ** 4) / (0.1**4 - 0.025**4), rel=1e-12)
    assert np.all((sizes > edges[:-1]) & (sizes < edges[1:]))


def test_a_seasoned_case_sets_its_ball_sizes_and_round_trips():
    text = default_case_text().replace('ball_sizes = ["10 mm"]', 'ball_charge = "seasoned"\n'
                                       'makeup_ball_size = "12 mm"\ndiscard_ball_size = "6 mm"\nseasoned_classes = 3')
    case = load_case(text)
    sizes, fractions = seasoned_ball_charge(0.012, 0.006, 3)
    assert case.charge.ball_sizes == pytest.approx(sizes.tolist(), rel=1e-12)
    assert case.charge.fractions == pytest.approx(fractions.tolist(), rel=1e-12)
    assert load_case(case.resolved_toml()) == case
    with pytest.raises(InputError, match="seasoned charge sets ball_sizes"):
        load_case(text.replace('ball_charge = "seasoned"', 'ball_charge = "seasoned"\nball_sizes = ["9 mm"]'))
    with pytest.raises(InputError, match="makeup_ball_size > discard_ball_size"):
        load_case(text.replace('discard_ball_size = "6 mm"', 'discard_ball_size = "16 mm"'))


def test_auto_warmup_and_drive_losses_are_read_and_checked():
    text = default_case_text().replace('warmup_max = "2.5 s"', 'warmup_max = "3 s"') \
        + '\n[drive]\nlosses = { motor = 0.085, gearbox = 0.02 }\n'
    case = load_case(text)
    assert case.run.warmup == "auto" and case.run.warmup_max == pytest.approx(3.0)
    assert case.drive.losses == {"motor": 0.085, "gearbox": 0.02}
    assert load_case(case.resolved_toml()) == case
    with pytest.raises(InputError, match="warmup_max"):
        load_case(text.replace('warmup_max = "3 s"', 'warmup_max = "5 s"'))
    with pytest.raises(InputError, match="drive.losses.motor"):
        load_case(text.replace("motor = 0.085", "motor = 1.5"))


def test_spin_up_is_a_quarter_revolution_unless_given_and_never_outlasts_the_warmup():
    case = load_case(default_case_text())
    assert case.run.spin_up == "auto"
    assert case.spin_up_time() == pytest.approx(0.25 * 2 * math.pi / abs(case.angular_speed()), rel=1e-12)
    given = load_case(default_case_text().replace('settle = "0.4 s"', 'settle = "0.4 s"\nspin_up = "0.8 s"'))
    assert given.spin_up_time() == pytest.approx(0.8) and load_case(given.resolved_toml()) == given
    short = default_case_text().replace('warmup = "auto"', 'warmup = "0.1 s"')
    assert load_case(short).spin_up_time() == pytest.approx(0.1)  # auto: cut to the warm-up
    with pytest.raises(InputError, match="run.spin_up = 0.8 s must not exceed run.warmup = 0.1 s"):
        load_case(short.replace('settle = "0.4 s"', 'settle = "0.4 s"\nspin_up = "0.8 s"'))
    with pytest.raises(InputError, match="run.spin_up"):
        load_case(default_case_text().replace('settle = "0.4 s"', 'settle = "0.4 s"\nspin_up = "-1 s"'))


def test_a_record_too_short_for_five_power_samples_is_refused():
    short = default_case_text().replace('warmup = "auto"', 'warmup = "1 s"')
    assert load_case(short.replace('simulated = "4.6 s"', 'simulated = "1.1 s"')).run.simulated == pytest.approx(1.1)
    with pytest.raises(InputError, match=r"run.simulated = 1.07 s leaves 0.07 s after the warm-up \(1 s\): at least "
                                         r"5 x run.power_every = 0.1 s"):
        load_case(short.replace('simulated = "4.6 s"', 'simulated = "1.07 s"'))


def test_characteristic_velocity_reaches_the_engine_and_sets_the_linear_stiffness():
    """LIGGGHTS' hooke stiffness grows as V^(2/5): 10 m/s instead of 1 m/s stiffens the contact 10^0.4 = 2.51 times
    and shortens the recommended time step by its square root, 1.585."""
    base = default_case_text().replace('normal = "hertz"', 'normal = "hysteretic"')
    fast = base.replace('normal = "hysteretic"', 'normal = "hysteretic"\ncharacteristic_velocity = "10 m/s"')
    case = load_case(fast)
    assert case.contact_model.characteristic_velocity == pytest.approx(10.0)
    assert load_case(case.resolved_toml()) == case
    slow_sim, fast_sim = build_mill(load_case(base)).sim, build_mill(case).sim
    assert fast_sim.contact.characteristic_velocity == pytest.approx(10.0)
    ratio = slow_sim.stability_time_step() / fast_sim.stability_time_step()
    assert ratio == pytest.approx(10**0.2, rel=1e-9)
    with pytest.raises(InputError, match="contact_model.characteristic_velocity"):
        load_case(base.replace('normal = "hysteretic"', 'normal = "hysteretic"\ncharacteristic_velocity = "0 m/s"'))
    with pytest.raises(InputError, match="characteristic_velocity"):
        load_case(base.replace('normal = "hysteretic"', 'normal = "hysteretic"\ncharacteristic_velocity = "10 mm"'))
    with pytest.raises(InputError, match=r"characteristic_velocity = 1e\+09 m/s is invalid: it must lie in \(0, 100\]"):
        load_case(base.replace('normal = "hysteretic"', 'normal = "hysteretic"\ncharacteristic_velocity = "1e9 m/s"'))
