"""Neighbour search against brute force; periodic and mesh contacts against their flat equivalents."""

import math

import numpy as np
import pytest

from millsim._validation import InputError
from millsim.dem import Cylinder, Plane, TriangleMesh
from millsim.dem.neighbor import build_pairs
from tests.dem.conftest import make_sim, steel, tumbling_lifter_drum

R = 0.005


def brute_pairs(pos, rad, skin, lz=None):
    d = pos[:, None, :] - pos[None, :, :]
    if lz:
        d[..., 2] -= lz * np.round(d[..., 2] / lz)
    dist = np.linalg.norm(d, axis=-1)
    skin = np.broadcast_to(np.asarray(skin, float), rad.shape)  # one skin, or one per particle
    cut = rad[:, None] + rad[None, :] + 0.5 * (skin[:, None] + skin[None, :])
    i, j = np.nonzero(np.triu(dist < cut, 1))
    return set(zip(i.tolist(), j.tolist()))


def listed_pairs(start, pj):
    out = set()
    for i in range(start.size - 1):
        for j in pj[start[i]:start[i + 1]]:
            out.add((min(i, j), max(i, j)))
    return out


def assert_every_pair_listed_once(pos, rad, skin, lz=None, particle_skin=None):
    """build_pairs against brute force: no pair twice, none missing, none extra (``lz``: periodic along z)."""
    start, pj = build_pairs(pos, rad, skin, lz is not None, 0.0, lz or 0.0, particle_skin=particle_skin)
    assert start[-1] == len(listed_pairs(start, pj))  # no duplicates
    assert listed_pairs(start, pj) == brute_pairs(pos, rad, skin if particle_skin is None else particle_skin, lz)


@pytest.mark.parametrize("periodic", [False, True])
def test_multilevel_grid_finds_every_pair_once_for_30_to_1_sizes(periodic):
    rng = np.random.default_rng(0)
    n = 1500
    rad = np.exp(rng.uniform(np.log(0.0025), np.log(0.075), n))  # 5 mm rocks to 150 mm balls
    pos = rng.uniform(-0.4, 0.4, (n, 3))
    pos[:, 2] = rng.uniform(0.0, 0.5, n)
    assert_every_pair_listed_once(pos, rad, 0.001, 0.5 if periodic else None)


@pytest.mark.parametrize("length", [0.012, 0.03, 0.045, 0.2])
def test_half_stencil_finds_every_pair_once_in_dense_periodic_beds(length):
    # one size class: 1, 2, 3 and 16 cells along the periodic z (the half stencil needs 3 or more)
    rng = np.random.default_rng(3)
    n = 3000
    rad = np.full(n, 0.005)
    pos = rng.uniform(-0.1, 0.1, (n, 3))
    pos[:, 2] = rng.uniform(0.0, length, n)
    assert_every_pair_listed_once(pos, rad, 0.0025, length)


@pytest.mark.parametrize("width", [0.01, 0.03, 0.045])
def test_rows_of_one_two_and_three_cells_along_x_give_every_pair_once(width):
    # the search visits the cells x - 1 .. x + 1 of a row as one range, clipped at both ends of the grid:
    # beds 1, 2 and 3 cells wide along x (cell 15 mm) put every cell at an end
    rng = np.random.default_rng(11)
    n = 2000
    rad = np.full(n, 0.005)
    pos = rng.uniform(-0.1, 0.1, (n, 3))
    pos[:, 0] = rng.uniform(0.0, width, n)
    assert_every_pair_listed_once(pos, rad, 0.005)


def test_periodic_search_finds_the_same_pairs_for_bodies_outside_the_box():
    # a charge placed below zlo or beyond zhi (as a user may hand it in) is searched as if wrapped
    rng = np.random.default_rng(8)
    n = 2000
    rad = np.full(n, 0.005)
    pos = rng.uniform(-0.1, 0.1, (n, 3))
    pos[:, 2] = rng.uniform(0.0, 0.1, n)
    shifted = pos.copy()
    shifted[::3, 2] += 0.1
    shifted[1::3, 2] -= 0.1
    inside = build_pairs(pos, rad, 0.002, True, 0.0, 0.1)
    outside = build_pairs(shifted, rad, 0.002, True, 0.0, 0.1)
    assert listed_pairs(*outside) == listed_pairs(*inside) == brute_pairs(pos, rad, 0.002, 0.1)
    assert np.diff(inside[0]).mean() > 1.5  # dense enough: 1.8 pairs per body in the half list


@pytest.mark.parametrize("hint", [0.01, 1.0, 50.0])
def test_one_pass_search_gives_the_counted_list_whatever_room_it_was_given(hint):
    # room for 1 % of the pairs (every block searched again), about right, or far too much
    rng = np.random.default_rng(5)
    n = 4000
    rad = np.exp(rng.uniform(np.log(0.003), np.log(0.02), n))
    pos = rng.uniform(-0.15, 0.15, (n, 3))
    pos[:, 2] = rng.uniform(0.0, 0.3, n)
    counted = build_pairs(pos, rad, 0.002, True, 0.0, 0.3)
    counts = np.diff(counted[0])
    assert counts.mean() > 1.0  # dense enough for the test to mean something
    one_pass = build_pairs(pos, rad, 0.002, True, 0.0, 0.3, expected_pairs=hint * counts)
    np.testing.assert_array_equal(one_pass[0], counted[0])
    np.testing.assert_array_equal(one_pass[1], counted[1])
    assert listed_pairs(*one_pass) == brute_pairs(pos, rad, 0.002, 0.3)


@pytest.mark.parametrize("periodic", [False, True])
def test_a_tenth_with_wider_skins_among_30_to_1_sizes_every_pair_within_reach_once(periodic):
    # the fast bodies of a mill get up to twice the skin: pairs closer than r_i + r_j + (s_i + s_j) / 2, each once,
    # whichever of the two is wide, across the size levels too
    rng = np.random.default_rng(5)
    n = 1500
    rad = np.exp(rng.uniform(np.log(0.0025), np.log(0.075), n))
    pos = rng.uniform(-0.4, 0.4, (n, 3))
    pos[:, 2] = rng.uniform(0.0, 0.5, n)
    skin = 0.004
    s = np.full(n, skin)
    wide = rng.random(n) < 0.1
    s[wide] *= rng.uniform(1.0, 2.0, wide.sum())
    assert_every_pair_listed_once(pos, rad, skin, 0.5 if periodic else None, particle_skin=s)


@pytest.mark.parametrize("length", [0.012, 0.03, 0.2])
def test_wider_skins_in_dense_periodic_beds_list_every_pair_within_reach_once(length):
    # one size class, 1, 2 and 16 cells along the periodic z; a wide sphere's reach can span the whole period
    rng = np.random.default_rng(6)
    n = 3000
    rad = np.full(n, 0.005)
    pos = rng.uniform(-0.1, 0.1, (n, 3))
    pos[:, 2] = rng.uniform(0.0, length, n)
    skin = 0.0025
    s = np.full(n, skin)
    wide = rng.random(n) < 0.1
    s[wide] *= 2.0
    assert_every_pair_listed_once(pos, rad, skin, length, particle_skin=s)
    # no particle wider than the skin: the very list of one skin
    plain = build_pairs(pos, rad, skin, True, 0.0, length)
    same = build_pairs(pos, rad, skin, True, 0.0, length, particle_skin=np.full(n, skin))
    assert np.array_equal(plain[0], same[0]) and np.array_equal(plain[1], same[1])


def test_small_particles_do_not_scan_cells_sized_for_large_balls():
    # 200 balls of 60 mm among 20 000 rocks of 2 mm: the rocks sit in their own fine level (cells
    # sized for 2 mm, not 60 mm), the balls in the coarsest, and the list still equals brute force
    from scipy.spatial import cKDTree

    from millsim.dem.neighbor import particle_levels

    rng = np.random.default_rng(1)
    pos = rng.uniform(-0.5, 0.5, (20200, 3))
    rad = np.concatenate([np.full(200, 0.03), np.full(20000, 0.001)])
    skin = 0.0005
    level, rmax = particle_levels(rad)
    assert level[200:].max() == 0 and rmax[0] == 0.001
    assert level[:200].min() == rmax.size - 1 and rmax[-1] == 0.03
    start, pj = build_pairs(pos, rad, skin, False, 0, 0)
    tree = cKDTree(pos)
    expected = {(i, j) for i, j in tree.query_pairs(0.06 + skin)
                if np.linalg.norm(pos[i] - pos[j]) < rad[i] + rad[j] + skin}
    assert listed_pairs(start, pj) == expected


def two_spheres_force(z0, periodic):
    mats = steel(e=0.5, mu=0.3, youngs=1e8)
    sim = make_sim(mats, "hertz", periodic_z=(0.0, 0.1) if periodic else None, time_step_fraction=0.1)
    sim.add_particles([[0, 0, z0], [0.001, 0.0005, z0 + 2 * R - 1e-4]], R, "steel",
                      velocities=[[0.1, 0, 0.05], [0, -0.1, -0.05]])
    sim.run(steps=1)
    order = np.argsort(sim.state.particle_id)  # the engine reorders particles for locality
    return sim.state.force[order], sim.state.torque[order]


def test_contact_across_periodic_boundary_equals_unwrapped():
    f_seam, t_seam = two_spheres_force(0.1 - R + 2e-5, periodic=True)  # second sphere wraps to z ~ 0
    f_mid, t_mid = two_spheres_force(0.05, periodic=False)
    assert np.abs(f_mid).max() > 0
    np.testing.assert_allclose(f_seam, f_mid, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(t_seam, t_mid, rtol=1e-9, atol=1e-14)


def square_mesh(n=2, half=0.05):
    """A flat square z = 0 of n x n cells, two triangles each, normals +z."""
    g = np.linspace(-half, half, n + 1)
    vx, vy = np.meshgrid(g, g, indexing="ij")
    verts = np.stack([vx.ravel(), vy.ravel(), np.zeros(vx.size)], 1)
    faces = []
    for a in range(n):
        for b in range(n):
            v0 = a * (n + 1) + b
            v1, v2, v3 = v0 + (n + 1), v0 + (n + 1) + 1, v0 + 1
            faces += [(v0, v1, v2), (v0, v2, v3)]
    return TriangleMesh(verts, np.array(faces), "wall")


def sphere_on(wall, xy, vel=(0.2, 0.1, -0.3), omega=(5.0, -3.0, 2.0)):
    mats = steel(e=0.5, mu=0.3, mur=0.05, youngs=1e8)
    sim = make_sim(mats, "hertz", rolling="epsd2", time_step_fraction=0.1)
    sim.add_wall(wall)
    sim.add_particles([[xy[0], xy[1], R - 1e-4]], R, "steel", velocities=[vel], angular_velocities=[omega])
    sim.run(steps=3)
    return sim


@pytest.mark.parametrize("xy", [(0.013, 0.007), (0.0, 0.011), (0.0, 0.0), (0.025, 0.025)],
                         ids=["face", "edge", "vertex", "diagonal-edge"])
def test_mesh_face_edge_and_vertex_contacts_equal_the_flat_plane(xy):
    plane = sphere_on(Plane((0, 0, 0), (0, 0, 1), "wall"), xy)
    mesh = sphere_on(square_mesh(4), xy)
    assert plane.n_contacts() == mesh.n_contacts() == 1
    np.testing.assert_allclose(mesh.state.force, plane.state.force, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(mesh.state.torque, plane.state.torque, rtol=1e-9, atol=1e-14)
    np.testing.assert_allclose(mesh.wall_torque, plane.wall_torque, rtol=1e-9, atol=1e-14)


def test_a_sphere_on_the_second_of_two_meshes_feels_what_it_feels_on_that_mesh_alone():
    """Each mesh's grid cells index the concatenated cell lists after those of the meshes before it."""
    xy = (0.013, 0.007)
    alone = sphere_on(square_mesh(4), xy)
    far = square_mesh(6)
    far = TriangleMesh(far.vertices + [0.0, 0.0, -0.5], far.faces, "wall")  # out of reach, listed first
    mats = steel(e=0.5, mu=0.3, mur=0.05, youngs=1e8)
    sim = make_sim(mats, "hertz", rolling="epsd2", time_step_fraction=0.1)
    sim.add_wall(far)
    sim.add_wall(square_mesh(4))
    sim.add_particles([[xy[0], xy[1], R - 1e-4]], R, "steel", velocities=[(0.2, 0.1, -0.3)],
                      angular_velocities=[(5.0, -3.0, 2.0)])
    sim.run(steps=3)
    assert sim.n_contacts() == 1
    np.testing.assert_allclose(sim.state.force, alone.state.force, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(sim.wall_force[1], alone.wall_force[0], rtol=1e-12, atol=1e-15)
    assert np.all(sim.wall_force[0] == 0.0)


def test_mesh_grid_levels_halve_from_the_largest_radius_down_to_the_smallest():
    from millsim.dem.registry import mesh_grid_reaches

    assert mesh_grid_reaches(0.05, 0.004, (1.8, 1.8, 0.3)) == [0.00625, 0.0125, 0.025, 0.05]
    assert mesh_grid_reaches(0.005, 0.005, (0.8, 0.8, 0.2)) == [0.005]  # one size: one grid, as before levels
    assert mesh_grid_reaches(0.05, 0.025, (1.8, 1.8, 0.3)) == [0.025, 0.05]
    # a level that would need more than MESH_LEVEL_MAX_CELLS cells is not made: 1 mm cells over 10 m
    assert mesh_grid_reaches(0.05, 0.0005, (10.0, 10.0, 1.0))[0] > 0.0005


def _spheres_on_a_lifter_liner(radii, mesh_triangle_lists=True):
    from millsim.geometry import lifter_liner_mesh

    sim = make_sim(steel(e=0.5, mu=0.3, mur=0.05, youngs=1e8), "hertz", rolling="epsd2", periodic_z=(0.0, 0.2))
    sim.mesh_triangle_lists = mesh_triangle_lists
    sim.add_wall(lifter_liner_mesh(0.8, 0.2, 12, 0.04, 0.04, "wall", angular_speed=0.5, n_z=4))
    # each size, at its own lifter, pressed 0.1 mm into the shell midway to the next lifter and onto the
    # lifter's top; the smaller ones also into the corner at the lifter's foot on its other side
    pos, rad = [], []
    for k, r in enumerate(radii):
        lifter = 2 * np.pi * k / 12  # lifter k; neighbouring sizes 0.1 m apart along z
        spots = [(lifter + np.pi / 12, 0.4 - r + 1e-4), (lifter, 0.36 - r + 1e-4)]
        if r <= 0.02:
            spots.append((lifter - (0.02 + r - 1e-4) / (0.4 - r), 0.4 - r + 1e-4))
        for angle, rho in spots:
            pos.append((rho * np.cos(angle), rho * np.sin(angle), 0.05 + 0.1 * (k % 2)))
            rad.append(r)
    sim.add_particles(pos, rad, "steel", velocities=np.full((len(pos), 3), 0.1))
    sim.run(steps=5)
    return sim


def test_spheres_of_ten_sizes_feel_the_same_mesh_contacts_on_the_grid_levels_of_their_size(monkeypatch):
    """Each sphere looks up the finest mesh grid that covers its radius: the contacts of one grid sized for
    the largest, bit for bit (the grids searched each step, without the rebuild's triangle lists)."""
    from millsim.dem import registry
    from millsim.dem.layout import M_LEVELS

    radii = np.geomspace(0.004, 0.04, 10)
    levels = _spheres_on_a_lifter_liner(radii, mesh_triangle_lists=False)
    assert levels.model.walls.grid_meta[0, M_LEVELS] == 4  # 5, 10, 20 and 40 mm
    monkeypatch.setattr(registry, "MESH_LEVEL_MAX_CELLS", 0)
    single = _spheres_on_a_lifter_liner(radii, mesh_triangle_lists=False)
    assert single.model.walls.grid_meta[0, M_LEVELS] == 1
    assert levels.n_contacts() == single.n_contacts() >= 10
    assert np.array_equal(levels.state.force, single.state.force)
    assert np.array_equal(levels.state.torque, single.state.torque)
    assert np.array_equal(levels.wall_torque, single.wall_torque)


def test_the_rebuilds_triangle_lists_give_the_grid_searchs_contacts_bit_for_bit():
    """Spheres of ten sizes on a turning lifter liner, then a polydisperse charge tumbling in a periodic lifter
    drum for 0.4 s (many rebuilds, spheres crossing the periodic ends): the wall kernel testing each near
    particle's listed triangles gives the forces, positions and liner torque of the grid search, bit for bit."""
    radii = np.geomspace(0.004, 0.04, 10)
    listed = _spheres_on_a_lifter_liner(radii)
    searched = _spheres_on_a_lifter_liner(radii, mesh_triangle_lists=False)
    assert listed._wall_contacts.listed.any() and not searched._wall_contacts.listed.any()
    assert listed.n_contacts() == searched.n_contacts() >= 10
    assert np.array_equal(listed.state.force, searched.state.force)
    assert np.array_equal(listed.wall_torque, searched.wall_torque)

    def tumbling(lists):
        # a skin of the smallest radius: a band of it at each periodic end holds enough spheres to test the images
        sim = tumbling_lifter_drum(4.0, 0.3, skin=0.005)
        sim.mesh_triangle_lists = lists
        sim.run(0.4)
        return sim

    a, b = tumbling(True), tumbling(False)
    wider = tumbling(True)
    wider.skin *= 2.0  # wider than the walls' list grids were built for: their grids are searched instead
    wider._rebuild()
    assert not wider._wall_contacts.listed.any()
    assert a.n_rebuilds == b.n_rebuilds > 20
    z = a.state.position[:, 2]
    assert a._wall_contacts.listed.any() and np.sum((z < a.skin) | (z > 0.06 - a.skin)) > 10  # listed with images
    assert np.array_equal(a.state.position, b.state.position)
    assert np.array_equal(a.state.angular_velocity, b.state.angular_velocity)
    assert np.array_equal(a.wall_torque, b.wall_torque) and np.abs(a.wall_torque[0, 2]) > 0
    assert a.wall_work[0] == b.wall_work[0]


def test_the_triangle_lists_kept_from_one_pass_are_the_lists_made_again():
    """The rebuild makes each near particle's triangle lists once and keeps them in scratch; a chunk whose lists
    outgrow it makes them again. With no scratch at all (every chunk makes its lists twice) the lists are the
    same, entry for entry, for spheres of ten sizes on a turning lifter liner."""
    from millsim.dem.detection import mesh_triangle_lists

    sim = _spheres_on_a_lifter_liner(np.geomspace(0.004, 0.04, 10))
    sim.skin_by_speed = False  # the lists of the radii themselves (not of wider reaches) at the rebuild below
    sim._rebuild()
    st, walls, near = sim.state, sim.model.walls, sim._wall_contacts.near
    args = (st.position, st.radius, sim.skin, near, walls, sim._wall_kin, True, 0.0, 0.2, True)
    once = mesh_triangle_lists(*args)
    twice = mesh_triangle_lists(*args, 0)
    assert once[2].sum() == near.size and once[1].size >= 5 * near.size  # every near sphere has its list
    for a, b in zip(once, twice):
        assert np.array_equal(a, b)
    assert np.array_equal(once[1], sim._wall_contacts.list_triangles)


def test_the_near_wall_test_from_the_list_grid_finds_the_particles_the_grid_search_finds():
    """The near-wall test asks of each sphere in a mesh's annulus whether some triangle comes within its radius
    plus the skin; one cell of the mesh's list grid answers as the cells of the coarsest grid do: 4000 spheres of
    4 to 40 mm scattered over the annulus of a turned lifter liner, the same particles near, and about half of
    them."""
    from millsim.dem.detection import near_wall_particles

    sim = _spheres_on_a_lifter_liner(np.geomspace(0.004, 0.04, 10))
    rng = np.random.default_rng(11)
    n = 4000
    rho, phi = rng.uniform(0.3, 0.42, n), rng.uniform(0.0, 2 * np.pi, n)
    pos = np.column_stack([rho * np.cos(phi), rho * np.sin(phi), rng.uniform(0.0, 0.2, n)])
    radius = rng.uniform(0.004, 0.04, n)
    args = (pos, radius, sim.skin, sim.model.walls, sim._wall_kin)
    by_cells = near_wall_particles(*args, False)
    by_list = near_wall_particles(*args, True)
    assert np.array_equal(by_cells, by_list)
    assert 0.3 * n < by_list.size < 0.9 * n


def test_convex_mesh_edge_is_one_contact():
    # a box corner edge: two faces at 90 degrees meeting along the x axis at y = z = 0
    verts = np.array([[-0.05, 0, 0], [0.05, 0, 0], [0.05, -0.05, 0], [-0.05, -0.05, 0],
                      [-0.05, 0, -0.05], [0.05, 0, -0.05]], float)
    faces = np.array([[0, 3, 2], [0, 2, 1], [0, 1, 5], [0, 5, 4]])
    mesh = TriangleMesh(verts, faces, "wall")
    # the top face's normal is +z, the side face's +y
    assert np.allclose(mesh.normals[0], [0, 0, 1]) and np.allclose(mesh.normals[2], [0, 1, 0])
    s = 0.7071 * (R - 1e-4)
    sim = sphere_on(mesh, (0.01, s), vel=(0, 0, 0), omega=(0, 0, 0))
    sim.state.position[0] = [0.01, s, s]
    sim.run(steps=1)
    assert sim.n_contacts() == 1
    f = sim.state.force[0]
    assert f[1] == pytest.approx(f[2], rel=1e-6) and f[1] > 0


def faceted_shell(n_sides=96, radius=0.4, length=0.2, n_z=4):
    """A drum shell of n_sides flat chords and n_z segments along z, normals facing the axis."""
    ang = 2 * np.pi * np.arange(n_sides) / n_sides
    zs = np.linspace(0, length, n_z + 1)
    verts = np.array([[radius * np.cos(a), radius * np.sin(a), z] for z in zs for a in ang])
    faces = []
    for k in range(n_z):
        for i in range(n_sides):
            a, b = k * n_sides + i, k * n_sides + (i + 1) % n_sides
            c, d = b + n_sides, a + n_sides
            faces += [(a, c, b), (a, d, c)]
    return TriangleMesh(verts, np.array(faces), "wall")


def test_flat_and_concave_mesh_edges_are_inactive_convex_ones_active():
    from millsim.dem.walls import mesh_feature_activity, mesh_with_periodic_images
    from millsim.geometry import lifter_liner_mesh

    own = faceted_shell().triangles()
    flags = mesh_feature_activity(mesh_with_periodic_images(own, 0.0, 0.2, margin=0.01))
    # inside a drum shell every edge is a chord kink (concave), a diagonal or a z seam (flat): none is
    # a contact of its own; the periodic images give the end edges their neighbours
    assert flags[:len(own)].sum() == 0
    liner = lifter_liner_mesh(0.8, 0.2, 12, 0.04, 0.04, "wall", n_z=1).triangles()
    flags = mesh_feature_activity(liner)
    v = liner[:, :9].reshape(-1, 3, 3)
    tip, foot = math.hypot(0.36, 0.02), 0.4
    n_tip = n_foot = 0
    for t in range(len(liner)):
        for e in range(3):
            a, b = v[t, e], v[t, (e + 1) % 3]
            if abs(a[2] - b[2]) < 0.1 or np.abs(a[:2] - b[:2]).max() > 1e-12:
                continue  # only the long edges along z (not the ends, open here, nor the diagonals)
            ra, rb = math.hypot(*a[:2]), math.hypot(*b[:2])
            if abs(ra - tip) < 1e-9 and abs(rb - tip) < 1e-9:
                assert flags[t, e] == 1.0  # a lifter's tip corner: convex
                n_tip += 1
            elif abs(ra - foot) < 1e-9 and abs(rb - foot) < 1e-9:
                assert flags[t, e] == 0.0  # a chord kink or a lifter's foot: concave
                n_foot += 1
    assert n_tip >= 2 * 12 and n_foot > 12 * 8


@pytest.mark.parametrize("z", [0.05, 0.05 + 2e-7, 0.0, 0.123])
def test_sphere_on_a_faceted_shell_seam_feels_one_radial_contact(z):
    # a sphere pressed on the shell near a chord kink, on or beside the seam between two z segments:
    # the force is the nearest chord's normal force alone, with no axial part (flat and concave edges
    # would otherwise add contacts of their own, which give the charge of a drum slice spurious axial forces)
    from millsim.dem.contact_laws import effective_youngs_modulus

    sim = make_sim(steel(e=0.5, mu=0.0), "hertz", time_step=1e-7, periodic_z=(0.0, 0.2))
    shell = faceted_shell()
    sim.add_wall(shell)
    p = np.array([-0.07745775, -0.38735007, z])
    sim.add_particles([p], R, "steel")
    sim.run(steps=1)
    f = sim.state.force[0]
    assert sim.n_contacts() == 1
    assert abs(f[2]) <= 1e-9 * np.linalg.norm(f)
    tri = shell.triangles()
    gap = np.einsum("ij,ij->i", p - tri[:, :3], tri[:, 9:12])  # distance to every chord's plane
    delta = R - gap[gap > 0].min()
    y_eff = effective_youngs_modulus(1e8, 0.3, 1e8, 0.3)
    assert np.linalg.norm(f) == pytest.approx(4 / 3 * y_eff * math.sqrt(R * delta) * delta, rel=1e-3)


def test_bad_meshes_are_rejected_with_the_reason():
    verts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0]], float)
    with pytest.raises(InputError, match="degenerate"):
        TriangleMesh(verts, np.array([[0, 1, 3]]), "wall")
    with pytest.raises(InputError, match="inconsistent normals"):
        TriangleMesh(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float),
                     np.array([[0, 1, 2], [1, 2, 3]]), "wall")


def test_rotating_mesh_drum_matches_rotating_cylinder_and_the_gravity_torque():
    # a 360-sided prism liner rotating about z (facets of 1.7 mm, a third of a particle radius) against
    # the exact cylinder. At steady state the liner torque balances the charge's gravity torque
    # (W x_com): within 2 % for each. The two liners agree within three standard errors of the
    # difference of their mean torques (batch means over 0.25 s; the small charge fluctuates by
    # 2-3 % over 2 s, and which way depends on the rounding of each run).
    n_side, radius, length = 360, 0.1, 0.04
    ang = np.linspace(0, 2 * np.pi, n_side, endpoint=False)
    ring = np.stack([radius * np.cos(ang), radius * np.sin(ang)], 1) / np.cos(np.pi / n_side)
    verts = np.vstack([np.c_[ring, np.zeros(n_side)], np.c_[ring, np.full(n_side, length)]])
    faces = []
    for k in range(n_side):
        a, b = k, (k + 1) % n_side
        faces += [(a, a + n_side, b), (b, a + n_side, b + n_side)]
    from millsim.dem import Rotation
    mesh = TriangleMesh(verts, np.array(faces), "wall", rotation=Rotation(axis=(0, 0, 1), angular_speed=3.0))
    assert np.all(np.einsum("ij,ij->i", mesh.normals[:, :2], mesh.triangles()[:, :2]) < 0)  # facing inwards
    torques = {}
    for name, wall in (("mesh", mesh), ("cylinder", Cylinder(radius, "wall", angular_speed=3.0))):
        mats = steel(e=0.5, mu=0.5, mur=0.05, youngs=1e7)
        sim = make_sim(mats, "hertz", rolling="epsd2", gravity=(0, -9.81, 0), periodic_z=(0.0, length),
                       time_step_fraction=0.2)
        sim.add_wall(wall)
        g = np.arange(-0.08, 0.081, 0.0105)
        xx, yy, zz = np.meshgrid(g, g, np.arange(3) * length / 3, indexing="ij")
        pos = np.stack([xx.ravel(), yy.ravel(), zz.ravel()], 1)
        pos = pos[(np.hypot(pos[:, 0], pos[:, 1]) < 0.088) & (pos[:, 1] < -0.02)]
        pos += np.random.default_rng(5).uniform(-0.0002, 0.0002, pos.shape)  # break the lattice's symmetry
        sim.add_particles(pos, R, "steel")
        sim.run(1.0)
        imp = [sim.wall_angular_impulse[0, 2]]
        com_x = []
        sim.attach(lambda s: com_x.append(np.average(s.state.position[:, 0], weights=s.state.mass)), every=0.005)
        sim.attach(lambda s: imp.append(s.wall_angular_impulse[0, 2]), every=0.25)
        sim.run(2.0)
        # the charge holds the liner back: the torque on it opposes the rotation
        batches = -np.diff(imp) / 0.25
        assert batches.size == 8
        torques[name] = (batches.mean(), batches.std(ddof=1) / np.sqrt(batches.size))
        gravity_torque = sim.state.mass.sum() * 9.81 * np.mean(com_x)
        assert torques[name][0] == pytest.approx(gravity_torque, rel=0.02), name
    (t_mesh, se_mesh), (t_cyl, se_cyl) = torques["mesh"], torques["cylinder"]
    assert t_cyl > 0.1
    assert abs(t_mesh - t_cyl) < 3.0 * math.hypot(se_mesh, se_cyl)
    assert abs(t_mesh - t_cyl) < 0.06 * t_cyl  # and the standard errors are not large either


def test_liner_mesh_from_stl_in_mm(tmp_path):
    import trimesh

    from millsim.geometry import lifter_liner_mesh

    liner = lifter_liner_mesh(0.8, 0.2, 12, 0.04, 0.04, "wall")
    path = tmp_path / "liner.stl"
    trimesh.Trimesh(liner.vertices * 1000.0, liner.faces, process=False).export(path)
    back = TriangleMesh.from_stl(path, "wall", scale=0.001)
    assert len(back.faces) == len(liner.faces) == 1056
    np.testing.assert_allclose(np.sort(back.vertices, axis=0), np.sort(liner.vertices, axis=0), atol=1e-6)


@pytest.mark.parametrize("kwargs, field", [
    (dict(time_step=-1e-5), "time_step"), (dict(time_step_fraction=0.0), "time_step_fraction"),
    (dict(skin=0.0), "skin"), (dict(max_overlap_fraction=-0.1), "max_overlap_fraction"),
    (dict(wall_slots=0), "wall_slots"), (dict(event_buffer_size=0), "event_buffer_size"),
    (dict(periodic_z=(0.1, 0.0)), "periodic_z"), (dict(gravity=(0, 0)), "gravity"),
])
def test_bad_simulation_options_name_the_field(kwargs, field):
    with pytest.raises(InputError, match=field):
        make_sim(steel(), "hertz", **kwargs)


@pytest.mark.parametrize("kwargs, field", [
    (dict(tangential_cap="spring"), "tangential_cap"), (dict(wall_rolling="lab"), "wall_rolling"),
    (dict(damping="rocky"), "damping"),
])
def test_bad_contact_model_options_name_the_field(kwargs, field):
    from millsim.dem import ContactModel

    with pytest.raises(InputError, match=field):
        ContactModel("hertz", **kwargs)


def test_bad_particles_and_materials_name_the_field():
    from millsim.dem import Materials

    with pytest.raises(InputError, match="restitution"):
        Materials().add("a", 1000, 1e8, 0.3).set_pair("a", "a", 1.2, 0.3)
    with pytest.raises(InputError, match="density"):
        Materials().add("a", -1, 1e8, 0.3)
    sim = make_sim(steel(), "hertz")
    with pytest.raises(InputError, match="radius"):
        sim.add_particles([[0, 0, 0]], -0.01, "steel")
    with pytest.raises(InputError, match="not defined"):
        sim.add_particles([[0, 0, 0]], 0.01, "granite")
    sim.add_particles([[0, 0, 0]], 0.01, "steel")
    with pytest.raises(InputError, match="overlapping"):
        sim.add_particles([[0.005, 0, 0]], 0.01, "steel")
    too_long = make_sim(steel(), "hertz", time_step=1.0)
    too_long.add_particles([[0, 0, 0]], 0.01, "steel")
    with pytest.raises(InputError, match="stability bound"):
        too_long.run(steps=1)  # checked before any kernel runs
