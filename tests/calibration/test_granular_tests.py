"""The angle-of-repose test (seed 001 section 2.3.3): the heap's flank read off a cone of known angle, a heap at
rest at its angle, and (validate) the angle of repose rising with friction and with rolling resistance, and the
same as LIGGGHTS 3.8's on the same heaps. The sliding of an assembly in a floating ring (section 2.3.4): the
plate carries the whole weight, and the assembly slides at or below Coulomb's angle, later with more friction."""

import functools
import math

import numpy as np
import pytest

from millsim._validation import InputError
from millsim.calibration import AssemblySlidingTest, CalibrationMaterials, ReposeTest, heap_flank_angle

SOFT = 1e8  # Pa: softened, as the seed cases (neither output depends on it)


def _materials(mu_pp, mu_pw, rolling=0.0):
    return CalibrationMaterials({"ore": (2700.0, SOFT, 0.25), "steel": (7800.0, SOFT, 0.3)},
                                {("ore", "ore"): {"restitution": 0.5, "friction": mu_pp, "rolling_friction": rolling},
                                 ("ore", "steel"): {"restitution": 0.5, "friction": mu_pw,
                                                    "rolling_friction": rolling}},
                                {"normal": "hertz", "rolling": "epsd2"})


@pytest.mark.parametrize("alpha", [25.0, 39.1])
def test_the_flank_of_a_cone_of_particles_is_the_cone_angle(alpha):
    """A jittered lattice of 10 mm spheres cut to a cone: the flank within 0.75 deg (the lattice's steps)."""
    rng = np.random.default_rng(1)
    d, foot = 0.01, 0.25
    k = np.arange(-foot, foot, d)
    x, y, z = np.meshgrid(k, k, np.arange(d / 2, foot, 0.9 * d))
    p = np.column_stack([x.ravel(), y.ravel(), z.ravel()]) + rng.uniform(-0.2, 0.2, (x.size, 3)) * d
    inside = p[:, 2] + d / 2 <= (foot - np.hypot(p[:, 0], p[:, 1])) * math.tan(math.radians(alpha))
    angle, sectors, _, _ = heap_flank_angle(p[inside], np.full(inside.sum(), d / 2), 0.0, d)
    assert angle == pytest.approx(alpha, abs=0.75)
    assert np.ptp(sectors) < 2.0


def test_a_heap_too_flat_for_a_slope_says_so():
    p = np.column_stack([np.linspace(0, 0.1, 20), np.zeros(20), np.full(20, 0.005)])
    with pytest.raises(InputError, match="too few for a slope"):
        heap_flank_angle(p, np.full(20, 0.005), 0.0, 0.01)


REPOSE = dict(particle_diameter_m=0.008, particle_material="ore", fill_mass_kg=0.3, tube_diameter_m=0.05,
              lift_speed_m_per_s=0.1, settle_s=0.3, max_rest_s=1.0)


@functools.lru_cache(maxsize=None)
def _heap(friction, rolling, seed=0):
    """The repose heap of REPOSE's layout ``seed`` at one friction (particle-particle and particle-floor) and
    rolling resistance; run once per pytest run (the run is deterministic) and shared by the tests that use it."""
    return ReposeTest(**REPOSE, seed=seed).run(_materials(friction, friction, rolling=rolling))


def _readable_heap(friction, rolling, seed):
    """The heap of layout ``seed``, or None where it is too flat in one sector to read (about one in eight)."""
    try:
        return _heap(friction, rolling, seed)
    except InputError as err:
        assert "too few for a slope" in str(err)
        return None


def _layout_angles(friction, rolling, seeds):
    """The angles (deg) of the heaps of layouts ``seeds`` that can be read (one heap's angle moves by about 2 deg
    from layout to layout, and its shape with it)."""
    heaps = (_readable_heap(friction, rolling, seed) for seed in seeds)
    return np.array([h.value for h in heaps if h is not None])


def _apart(a, b):
    """How many combined standard errors (of the means over layouts) the mean angle of ``b`` lies above ``a``."""
    return (b.mean() - a.mean()) / math.hypot(a.std(ddof=1) / math.sqrt(a.size), b.std(ddof=1) / math.sqrt(b.size))


def test_a_heap_of_spheres_with_rolling_resistance_comes_to_rest_at_its_angle():
    """Friction 0.8, EPSD2 0.3, the first readable heap of layouts 0-3 (of the tests below, alone): 22.1 deg measured
    (layout 1); within 4.5 deg of 22.6 (about 4 standard errors of the sectors' mean, twice the layout-to-layout
    scatter), and at rest. About one heap in eight is too flat in one sector to read, layout 0's among them, and
    which ones changes with the round-off of the force sums: the next layout stands in."""
    result = next((h for h in (_readable_heap(0.8, 0.3, seed) for seed in range(4)) if h is not None), None)
    assert result is not None, "none of layouts 0-3 gave a heap that can be read"
    assert result.value == pytest.approx(22.6, abs=4.5)
    assert result.traces["rest_speed_m_per_s"] < REPOSE.get("rest_speed_m_per_s", 0.005)
    assert result.traces["floor_particles"] > 0 and result.traces["particles"] == 410


CONTRAST_LAYOUTS = range(8)  # the heaps a friction or rolling-resistance contrast is read over
LAYOUTS = range(12)  # friction 0.8, EPSD2 0.3: also the heaps compared with LIGGGHTS


@pytest.mark.validate
def test_the_angle_of_repose_rises_with_friction():
    """410 spheres of 8 mm with EPSD2 rolling resistance 0.3, lifted from a 50 mm tube at 0.1 m/s: the mean angle
    over layouts at friction 0.1 (13.9 +- 0.4 deg, 8 layouts) more than 4 combined standard errors below friction
    0.8's (22.35 +- 0.60, 10 of 12 layouts readable; 11.9 apart when measured). Friction 0.2 (19.8 +- 0.6) lies
    only about 3 standard errors below 0.8 at this heap's size: too narrow a contrast to assert."""
    low, high = _layout_angles(0.1, 0.3, CONTRAST_LAYOUTS), _layout_angles(0.8, 0.3, LAYOUTS)
    assert low.size >= 6 and high.size >= 9
    assert 10.0 < low.mean() < high.mean() < 35.0
    assert _apart(low, high) > 4.0


@pytest.mark.validate
def test_the_angle_of_repose_rises_with_rolling_resistance():
    """Friction 0.8: the mean angle over layouts without rolling resistance (15.1 +- 0.7 deg, 8 layouts) more than 4
    combined standard errors below EPSD2 0.3's (22.35 +- 0.60, 10 of 12 layouts; 7.9 apart when measured)."""
    rolling, locked = _layout_angles(0.8, 0.0, CONTRAST_LAYOUTS), _layout_angles(0.8, 0.3, LAYOUTS)
    assert rolling.size >= 6
    assert _apart(rolling, locked) > 4.0


# LIGGGHTS 3.8 on the heaps of layouts 0-11 of REPOSE at friction 0.8, EPSD2 0.3 (the same lattices, time step
# and schedule; `python validation/repose_side_by_side.py --seeds 12`, 2026-12-18): the mean angle over the 9
# readable heaps and its standard error (deg)
LIGGGHTS_REPOSE_DEG = (22.57, 0.75)


@pytest.mark.validate
def test_the_angle_of_repose_is_liggghts_on_the_same_heaps():
    """Friction 0.8, EPSD2 0.3, layouts 0-11 (about 3.5 minutes): millsim's mean angle (22.35 +- 0.60 deg over 10
    readable heaps) within 2.5 combined standard errors of LIGGGHTS 3.8's 22.57 +- 0.75 on the same layouts. Only
    means over layouts are compared; a heap too flat in one sector to read (2 of 12 layouts in millsim, 3 in
    LIGGGHTS) is left out."""
    a = _layout_angles(0.8, 0.3, LAYOUTS)
    assert a.size >= 9
    ref, ref_se = LIGGGHTS_REPOSE_DEG
    se = a.std(ddof=1) / math.sqrt(a.size)
    assert abs(a.mean() - ref) < 2.5 * math.hypot(se, ref_se)


def test_a_repose_tube_narrower_than_four_particles_is_refused():
    with pytest.raises(InputError, match="tube_diameter = 30 mm is invalid"):
        ReposeTest(**{**REPOSE, "tube_diameter_m": 0.03}).run(_materials(0.5, 0.5))


SLIDING = dict(particle_diameter_m=0.008, particle_material="ore", plate_material="steel", fill_mass_kg=0.06,
               ring_diameter_m=0.048, ring_height_m=0.03, ring_mass_kg=0.002, start_angle_deg=8.0,
               tilt_rate_deg_per_s=4.0, settle_s=0.3)


@functools.lru_cache(maxsize=None)
def _slide(friction):
    """82 spheres of 8 mm (particle-particle friction 0.5, EPSD2 0.3) in a 48 mm ring of 2 g on a steel plate of
    ``friction``, tilted at 4 deg/s from 8 deg; run once per pytest run."""
    return AssemblySlidingTest(**SLIDING).run(_materials(0.5, friction, rolling=0.3))


def _ring_share():
    return SLIDING["ring_mass_kg"] / SLIDING["fill_mass_kg"]


@pytest.mark.parametrize("friction", [0.3, 0.5])
def test_the_plate_under_a_floating_ring_carries_the_assemblys_weight(friction):
    """Before the slide the plate's tangential over normal load is tan(angle) (1 + ring mass / fill mass): the
    frictionless ring takes none of the fill's weight and pushes its own onto it. Over the tilt from 2 deg after
    the start to 0.5 deg before the slide, the mean and median relative deviation within 0.5 % (measured 0.04 %;
    the ring's own weight left out would be 3.2 % off, a ring fixed to the plate far more); single readings stray
    by a few per cent where the packing rearranges."""
    result = _slide(friction)
    t = result.traces
    angle = t["angle_deg"]
    held = (angle > SLIDING["start_angle_deg"] + 2.0) & (angle < result.value - 0.5)
    expected = np.tan(np.radians(angle[held])) * (1 + _ring_share())
    deviation = t["plate_load_ratio"][held] / expected - 1
    assert held.sum() > 300
    assert abs(np.mean(deviation)) < 0.005 and abs(np.median(deviation)) < 0.005


def test_an_assembly_slides_at_most_at_coulombs_angle_and_later_with_more_friction():
    """No contact holds more than friction times its normal load, so the assembly slides at or below
    atan(friction / (1 + ring mass / fill mass)) (16.19 deg for 0.3, 25.82 for 0.5), plus the slip criterion's
    lag (0.07 deg at 2 deg/s for fastened balls; 0.25 allowed at 4 deg/s). At friction 0.3 it slides nearly as
    a block (15.87 deg measured; within 1.5 deg asserted); at 0.5 the spheres at the plate roll under the fill
    first (20.39 deg). The ring goes with it."""
    coulomb = {mu: math.degrees(math.atan(mu / (1 + _ring_share()))) for mu in (0.3, 0.5)}
    low, high = _slide(0.3), _slide(0.5)
    assert coulomb[0.3] - 1.5 < low.value < coulomb[0.3] + 0.25
    assert low.value + 2.0 < high.value < coulomb[0.5] + 0.25
    for result in (low, high):
        assert result.traces["ring_shift_m"][-1] > 0.5 * SLIDING.get("slide_distance_m", 0.002)


def test_a_sliding_ring_narrower_than_four_particles_is_refused():
    with pytest.raises(InputError, match="ring_diameter = 30 mm is invalid"):
        AssemblySlidingTest(**{**SLIDING, "ring_diameter_m": 0.03}).run(_materials(0.5, 0.5))
