"""The registry of laws and wall types, the column layouts and contact detection apart from the laws."""

import math

import numpy as np
import pytest

from millsim._validation import InputError
from millsim.dem import Cylinder, Plane, TriangleMesh
from millsim.dem import layout
from millsim.dem.contact_laws import achieved_restitution, damping_ratio_from_restitution, rayleigh_time_step
from millsim.dem.detection import cylinder_candidate, plane_candidate, sphere_sphere
from millsim.dem.registry import NORMAL_LAWS, ROLLING_LAWS, WALL_TYPES, wall_type_of
from tests.dem.conftest import make_sim, steel


def test_the_case_schema_offers_exactly_the_registered_laws():
    from typing import get_args

    from millsim.case.schema import ContactModelSpec

    fields = ContactModelSpec.model_fields
    assert set(get_args(fields["normal"].annotation)) == set(NORMAL_LAWS)
    assert set(get_args(fields["rolling"].annotation)) == set(ROLLING_LAWS)


def test_law_codes_and_wall_codes_are_distinct():
    assert len({law.code for law in NORMAL_LAWS.values()}) == len(NORMAL_LAWS)
    assert len({law.code for law in ROLLING_LAWS.values()}) == len(ROLLING_LAWS)
    assert len({t.code for t in WALL_TYPES.values()}) == len(WALL_TYPES)


@pytest.mark.parametrize("normal", ["hertz", "linear"])
def test_exact_damping_calibration_gives_the_restitution_back(normal):
    """Restitution 0.6 in, 0.6 out: the registry's calibration for the law, integrated as the kernels do."""
    gamma = NORMAL_LAWS[normal].damping_ratio(0.6, "exact", limit_force=True)
    assert achieved_restitution(gamma, normal, True) == pytest.approx(0.6, abs=1e-7)


def test_hysteretic_and_liggghts_damping_take_the_closed_form():
    closed = damping_ratio_from_restitution(0.6)  # -ln e / sqrt(pi^2 + ln^2 e)
    assert closed == pytest.approx(-math.log(0.6) / math.sqrt(math.pi**2 + math.log(0.6) ** 2), rel=1e-15)
    assert NORMAL_LAWS["hysteretic"].damping_ratio(0.6, "exact") == closed
    assert NORMAL_LAWS["hertz"].damping_ratio(0.6, "liggghts") == closed


def test_hertz_time_step_is_the_fraction_of_the_rayleigh_time_of_the_smallest_particle():
    sim = make_sim(steel(), "hertz", time_step_fraction=0.2)
    sim.add_particles([[0, 0, 0], [0.05, 0, 0]], [0.004, 0.01], "steel")
    recommended, bound = sim._time_step_estimates()
    t_r = math.pi * 0.004 * math.sqrt(7800.0 / (1e8 / 2.6)) / (0.1631 * 0.3 + 0.8766)
    assert bound == pytest.approx(t_r, rel=1e-14)
    assert rayleigh_time_step(0.004, 7800.0, 1e8 / 2.6, 0.3) == pytest.approx(t_r, rel=1e-14)
    assert recommended == pytest.approx(0.2 * t_r, rel=1e-14)


def test_hysteretic_bound_is_the_linear_bound_times_restitution():
    """Walton-Braun unloads at k/e^2, and t_c = pi / sqrt(k (1 - gamma^2) / m*) scales as k^-1/2: the bound is e times
    the linear spring's for the same pair."""
    bounds = {}
    for normal in ("linear", "hysteretic"):
        sim = make_sim(steel(e=0.5, kn=2e5), normal)
        sim.add_particles([[0, 0, 0], [0.05, 0, 0]], 0.005, "steel")
        bounds[normal] = sim.stability_time_step()
    assert bounds["hysteretic"] == pytest.approx(0.5 * bounds["linear"], rel=1e-12)


def test_every_registered_wall_type_is_accepted_and_others_are_refused_by_name():
    mesh = TriangleMesh(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]]), np.array([[0, 1, 2]]), "wall")
    for wall, name in ((Plane((0, 0, 0), (0, 0, 1), "wall"), "plane"), (Cylinder(0.1, "wall"), "cylinder"),
                       (mesh, "mesh")):
        assert wall_type_of(wall).name == name
    sim = make_sim(steel())
    with pytest.raises(InputError, match="Plane, Cylinder, TriangleMesh"):
        sim.add_wall(object())


def test_column_layouts_cover_their_rows_without_overlap():
    hist = [layout.H_SHEAR, layout.H_SHEAR + 1, layout.H_SHEAR + 2, layout.H_ROLL, layout.H_ROLL + 1, layout.H_ROLL + 2,
            layout.H_FT_OLD, layout.H_FT_OLD + 1, layout.H_FT_OLD + 2, layout.H_MR_OLD, layout.H_MR_OLD + 1,
            layout.H_MR_OLD + 2, layout.H_FN_OLD, layout.H_DELTA_OLD, layout.H_DELTA_MAX, layout.H_E_NORMAL,
            layout.H_E_TANGENTIAL, layout.H_E_ROLLING, layout.H_E_LOADING, layout.H_V_IMPACT, layout.H_T_START]
    assert sorted(hist) == list(range(layout.N_HIST))
    kin = [layout.K_ORIGIN + k for k in range(3)] + [layout.K_AXIS + k for k in range(3)] + [
        layout.K_SPEED, layout.K_ANGLE, layout.K_COS, layout.K_SIN, layout.K_MASS] + [
        c + k for c in (layout.K_SHIFT, layout.K_VELOCITY, layout.K_WORLD_VELOCITY, layout.K_SHIFT_BUILT, layout.K_FREE)
        for k in range(3)]
    assert sorted(kin) == list(range(layout.N_KIN))
    tri = [c + k for c in (layout.T_A, layout.T_B, layout.T_C, layout.T_NORMAL, layout.T_EDGE_ACTIVE,
                           layout.T_VERTEX_ACTIVE) for k in range(3)]
    assert sorted(tri) == list(range(layout.N_TRI))
    meta = [layout.M_LO + k for k in range(3)] + [layout.M_CELL] + [layout.M_DIMS + k for k in range(3)] + [
        layout.M_OFFSET, layout.M_REACH, layout.M_LEVELS]
    assert sorted(meta) == list(range(layout.N_META))
    from millsim.dem.events import EVENT_COLUMNS

    assert EVENT_COLUMNS.index("z") == layout.EV_Z and len(EVENT_COLUMNS) == layout.N_EV


def test_sphere_sphere_takes_the_nearest_periodic_image():
    pos = np.array([[0.0, 0.0, 0.01], [0.003, 0.004, 0.99]])
    dx, dy, dz, rsq = sphere_sphere(pos, 0, 1, True, 1.0)
    assert (dx, dy) == (-0.003, -0.004) and dz == pytest.approx(0.02, abs=1e-15)
    assert rsq == pytest.approx(0.003**2 + 0.004**2 + 0.02**2, rel=1e-12)
    assert sphere_sphere(pos, 0, 1, False, 0.0)[2] == pytest.approx(-0.98, abs=1e-15)


def test_nearest_image_is_the_rounded_image_without_a_division():
    # dz - lz round(dz / lz), as the floor formula computed it, for separations within 1.5 box lengths
    from millsim.dem.detection import nearest_image

    rng = np.random.default_rng(4)
    for lz in (0.012, 0.2, 1.0, 3.7):
        dz = rng.uniform(-1.49 * lz, 1.49 * lz, 20000)
        got = np.array([nearest_image(v, lz) for v in dz])
        np.testing.assert_array_equal(got, dz - lz * np.floor(dz / lz + 0.5))
        assert np.all(np.abs(got) <= 0.5 * lz)


def test_wrapping_into_the_period_is_numpy_s_mod_to_the_last_bit():
    # lo + np.mod(x - lo, L), the wrap the rebuild applies to the positions along a periodic axis
    from millsim.dem.detection import wrap_into_period

    rng = np.random.default_rng(5)
    for lo, length in [(0.0, 0.2), (-0.1, 0.3), (0.05, 0.0125)]:
        x = np.concatenate([rng.uniform(lo - 3 * length, lo + 4 * length, 50000), lo + length * np.arange(-4, 5),
                            [lo - 1e-300, lo + length - 1e-17, -0.0, np.nan]])
        values = np.column_stack([x, x, x])
        wrap_into_period(values, 2, lo, length)
        expected = lo + np.mod(x - lo, length)
        np.testing.assert_array_equal(values[:, 2], expected)  # NaN where NaN
        np.testing.assert_array_equal(np.signbit(values[:, 2]), np.signbit(expected))
        np.testing.assert_array_equal(values[:, :2], np.column_stack([x, x]))  # the other columns untouched
        inside = np.isfinite(x)
        assert np.all((values[inside, 2] >= lo) & (values[inside, 2] <= lo + length))


def test_chunks_share_the_pairs_and_particles_equally_as_searchsorted_on_linspace_would():
    from millsim.dem.simulation import _balanced_chunks

    rng = np.random.default_rng(6)
    for n in (1, 2, 5, 100, 10240):
        for n_chunks in (1, 2, 3, 8):
            pairs = rng.integers(0, 12, n) * (rng.random(n) < 0.7)
            start = np.concatenate([[0], np.cumsum(pairs)]).astype(np.int64)
            work = start.astype(float) + np.arange(n + 1)  # pairs plus one unit per particle
            expected = np.searchsorted(work, np.linspace(0.0, work[-1], n_chunks + 1))
            expected[0], expected[-1] = 0, n
            bounds = _balanced_chunks(start, n_chunks)
            np.testing.assert_array_equal(bounds, np.unique(expected))
            if bounds.size == n_chunks + 1:  # each share within one particle's work of the mean
                share = np.diff(work[bounds])
                assert np.all(np.abs(share - work[-1] / n_chunks) <= pairs.max() + 1)


def _candidates():
    return (np.zeros(16, np.int64), np.zeros((16, 3)), np.zeros((16, 3)), np.zeros(16), np.zeros(16, np.int64))


def test_plane_and_cylinder_detection_give_distance_normal_and_contact_point():
    g = np.zeros(layout.N_GEOM)
    g[layout.G_POINT:layout.G_POINT + 3] = (0.0, 0.1, 0.0)
    g[layout.G_NORMAL:layout.G_NORMAL + 3] = (0.0, 1.0, 0.0)
    w, n, p, d, t = _candidates()
    assert plane_candidate(0.2, 0.104, 0.3, 0.005, 4, g, w, n, p, d, t, 0) == 1
    assert w[0] == 4 and d[0] == pytest.approx(0.004, abs=1e-15) and np.allclose(n[0], (0, 1, 0))
    assert np.allclose(p[0], (0.2, 0.1, 0.3), atol=1e-15)
    assert plane_candidate(0.2, 0.106, 0.3, 0.005, 4, g, w, n, p, d, t, 0) == 0  # 1 mm clear of the plane

    g = np.zeros(layout.N_GEOM)
    g[layout.G_AXIS:layout.G_AXIS + 3] = (0.0, 0.0, 1.0)
    g[layout.G_RADIUS] = 0.4
    w, n, p, d, t = _candidates()
    # centre at rho = 0.397 on the diagonal: 3 mm from the shell, normal towards the axis
    c = 0.397 / math.sqrt(2.0)
    assert cylinder_candidate(c, c, 0.1, 0.005, 0, g, w, n, p, d, t, 0) == 1
    assert d[0] == pytest.approx(0.003, abs=1e-12)
    assert np.allclose(n[0], (-1 / math.sqrt(2), -1 / math.sqrt(2), 0.0), atol=1e-12)
    assert np.allclose(p[0], (0.4 / math.sqrt(2), 0.4 / math.sqrt(2), 0.1), atol=1e-12)


def test_particle_types_are_numbers_the_engine_checks():
    sim = make_sim(steel())
    with pytest.raises(InputError, match="particle_type = 200"):
        sim.add_particles([[0, 0, 0]], 0.005, "steel", particle_type=200)
    sim.add_particles([[0, 0, 0]], 0.005, "steel", particle_type=3)
    assert sim.state.particle_type.tolist() == [3]
    from millsim.bodies import body_type

    with pytest.raises(InputError, match="kind = 'pebble'.*ball.*rock"):
        body_type("pebble")
