"""Contact detection: where a sphere touches another sphere or a wall, apart from the force laws.

Each function finds the contact geometry only (overlap, unit normal, contact point); the force laws
(:mod:`millsim.dem.contact`) never see a wall's shape. Sphere-sphere returns the separation; the
wall tests append *candidates* (wall index, normal from the wall to the sphere's centre, contact point,
distance from the centre) to per-thread arrays, which the wall kernel then matches to contact histories.
A new wall type adds its test here, a branch in :func:`wall_candidates` and one in
:func:`near_wall_particles`; a new particle shape adds its own functions beside these.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from millsim.dem.layout import (
    G_AXIS,
    G_MESH,
    G_NORMAL,
    G_ORIGIN,
    G_POINT,
    G_RADIUS,
    K_AXIS,
    K_COS,
    K_ORIGIN,
    K_SHIFT,
    K_SIN,
    M_CELL,
    M_DIMS,
    M_LEVELS,
    M_LO,
    M_OFFSET,
    M_REACH,
    T_A,
    T_B,
    T_C,
    T_EDGE_ACTIVE,
    T_NORMAL,
)
from millsim.dem.registry import WALL_CYLINDER, WALL_MESH, WALL_PLANE

MAX_WALL_CANDIDATES = 16  # wall contacts one sphere can have at once
MAX_CELL_TRIANGLES = 32  # triangles of one mesh cell within reach of one sphere
MAX_LISTED_TRIANGLES = 256  # a sphere's triangle list for one mesh; a longer one is not kept (the grid is searched)
LIST_ROOM = 32  # scratch entries per near particle and mesh for the lists (a chunk that needs more makes them again)
SMOOTH_FACET_COS = math.cos(math.radians(15.0))  # facets whose normals differ by less act as one smooth surface


@njit(cache=True, inline="always")
def nearest_image(dz, lz):
    """The separation dz along a periodic length lz taken to its nearest image, dz - lz round(dz / lz), for
    |dz| < 1.5 lz (positions wrapped into the box at each neighbour build, drifting less than the skin
    since). Two comparisons instead of a division and a floor; the result is the same number."""
    half = 0.5 * lz
    if dz >= half:
        return dz - lz
    if dz < -half:
        return dz + lz
    return dz


@njit(cache=True, parallel=True)
def wrap_into_period(values, column, lo, length):
    """``values[:, column]`` taken into [lo, lo + length) in place: lo + ((x - lo) mod length), the remainder with
    the sign of ``length`` as numpy's ``np.mod`` computes it (fmod, then one length added where the signs
    differ), so that the result is that of ``lo + np.mod(x - lo, length)`` to the last bit."""
    for i in prange(values.shape[0]):
        m = np.fmod(values[i, column] - lo, length)
        if m != 0.0:
            if (length < 0.0) != (m < 0.0):
                m += length
        else:
            m = math.copysign(0.0, length)
        values[i, column] = lo + m


@njit(cache=True, inline="always")
def sphere_sphere(pos, i, j, periodic_z, lz):
    """Separation vector x_i - x_j (nearest periodic image along z) and its squared length."""
    dx = pos[i, 0] - pos[j, 0]
    dy = pos[i, 1] - pos[j, 1]
    dz = pos[i, 2] - pos[j, 2]
    if periodic_z:
        dz = nearest_image(dz, lz)
    return dx, dy, dz, dx * dx + dy * dy + dz * dz


@njit(cache=True, inline="always")
def plane_candidate(px, py, pz, ri, w, g, cand_w, cand_n, cand_p, cand_d, cand_tri, nc):
    """A sphere (centre p, radius ri) against plane ``g`` (point, normal): signed distance d < ri is a contact,
    its point p - d n. Returns the new candidate count."""
    dist = (px - g[G_POINT]) * g[G_NORMAL] + (py - g[G_POINT + 1]) * g[G_NORMAL + 1] + (pz - g[G_POINT + 2]) * g[G_NORMAL + 2]
    if dist < ri and nc < MAX_WALL_CANDIDATES:
        cand_w[nc] = w
        cand_n[nc, 0], cand_n[nc, 1], cand_n[nc, 2] = g[G_NORMAL], g[G_NORMAL + 1], g[G_NORMAL + 2]
        cand_p[nc, 0], cand_p[nc, 1], cand_p[nc, 2] = (px - dist * g[G_NORMAL], py - dist * g[G_NORMAL + 1],
                                                       pz - dist * g[G_NORMAL + 2])
        cand_d[nc] = dist
        cand_tri[nc] = -1
        nc += 1
    return nc


@njit(cache=True, inline="always")
def cylinder_candidate(px, py, pz, ri, w, g, cand_w, cand_n, cand_p, cand_d, cand_tri, nc):
    """A sphere inside cylinder ``g`` (axis point, axis, radius R): at distance rho from the axis it touches the
    shell when R - rho < ri, with the normal pointing to the axis. Returns the new candidate count."""
    qx, qy, qz = px - g[G_ORIGIN], py - g[G_ORIGIN + 1], pz - g[G_ORIGIN + 2]
    a = qx * g[G_AXIS] + qy * g[G_AXIS + 1] + qz * g[G_AXIS + 2]
    rx, ry, rz = qx - a * g[G_AXIS], qy - a * g[G_AXIS + 1], qz - a * g[G_AXIS + 2]
    rho = math.sqrt(rx * rx + ry * ry + rz * rz)
    dist = g[G_RADIUS] - rho
    if dist < ri and rho > 0.0 and nc < MAX_WALL_CANDIDATES:
        cand_w[nc] = w
        cand_n[nc, 0], cand_n[nc, 1], cand_n[nc, 2] = -rx / rho, -ry / rho, -rz / rho
        s = g[G_RADIUS] / rho
        cand_p[nc, 0] = g[G_ORIGIN] + a * g[G_AXIS] + rx * s
        cand_p[nc, 1] = g[G_ORIGIN + 1] + a * g[G_AXIS + 1] + ry * s
        cand_p[nc, 2] = g[G_ORIGIN + 2] + a * g[G_AXIS + 2] + rz * s
        cand_d[nc] = dist
        cand_tri[nc] = -1
        nc += 1
    return nc


@njit(cache=True, inline="always")
def wall_candidates(px, py, pz, ri, walls, wall_kin, cand_w, cand_n, cand_p, cand_d, cand_tri, cand_feat, near_t,
                    near_feat, near_p, near_d2, list_start, list_triangles, listed, q0):
    """Every wall contact of one sphere (``walls``: the model's WallGeometry); returns how many.

    ``list_start``, ``list_triangles``, ``listed``: the sphere's triangle lists of :func:`mesh_triangle_lists`, entry
    q0 + w for wall w (where ``listed`` is 0 the mesh's grid is searched instead).
    """
    nc = 0
    for w in range(walls.type.size):
        t = walls.type[w]
        g = walls.geom[w]
        if t == WALL_PLANE:
            nc = plane_candidate(px, py, pz, ri, w, g, cand_w, cand_n, cand_p, cand_d, cand_tri, nc)
        elif t == WALL_CYLINDER:
            nc = cylinder_candidate(px, py, pz, ri, w, g, cand_w, cand_n, cand_p, cand_d, cand_tri, nc)
        else:
            q = q0 + w
            lo = list_start[q] if listed[q] else -1
            nc = mesh_candidates(px, py, pz, ri, w, int(g[G_MESH]), wall_kin[w], walls.triangles, walls.grid_meta,
                                 walls.grid_start, walls.grid_triangles, list_triangles, lo, list_start[q + 1],
                                 cand_w, cand_n, cand_p, cand_d, cand_tri, cand_feat, nc, near_t, near_feat, near_p,
                                 near_d2)
    return nc


@njit(cache=True, inline="always")
def closest_point_on_triangle(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """Closest point of triangle abc to p and its feature: 0 face, 1-3 edge ab/bc/ca, 4-6 vertex a/b/c.

    Ericson (2005), Real-Time Collision Detection, sec. 5.1.5.
    """
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        return ax, ay, az, 4
    bpx, bpy, bpz = px - bx, py - by, pz - bz
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0.0 and d4 <= d3:
        return bx, by, bz, 5
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        v = d1 / (d1 - d3)
        return ax + v * abx, ay + v * aby, az + v * abz, 1
    cpx, cpy, cpz = px - cx, py - cy, pz - cz
    d5 = abx * cpx + aby * cpy + abz * cpz
    d6 = acx * cpx + acy * cpy + acz * cpz
    if d6 >= 0.0 and d5 <= d6:
        return cx, cy, cz, 6
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        w = d2 / (d2 - d6)
        return ax + w * acx, ay + w * acy, az + w * acz, 3
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return bx + w * (cx - bx), by + w * (cy - by), bz + w * (cz - bz), 2
    denom = 1.0 / (va + vb + vc)
    v = vb * denom
    w = vc * denom
    return ax + abx * v + acx * w, ay + aby * v + acy * w, az + abz * v + acz * w, 0


@njit(cache=True, inline="always")
def rotate_about_axis(x, y, z, ux, uy, uz, c, s):
    """Rodrigues rotation of (x, y, z) about unit axis u by the angle with cos c and sin s."""
    d = ux * x + uy * y + uz * z
    kx = uy * z - uz * y
    ky = uz * x - ux * z
    kz = ux * y - uy * x
    return (x * c + kx * s + ux * d * (1.0 - c), y * c + ky * s + uy * d * (1.0 - c),
            z * c + kz * s + uz * d * (1.0 - c))


@njit(cache=True, inline="always")
def point_on_triangle(mesh_tri, t, px, py, pz, tol):
    q = mesh_tri[t]
    cx, cy, cz, f = closest_point_on_triangle(px, py, pz, q[T_A], q[T_A + 1], q[T_A + 2], q[T_B], q[T_B + 1], q[T_B + 2], q[T_C], q[T_C + 1], q[T_C + 2])
    dx, dy, dz = px - cx, py - cy, pz - cz
    return dx * dx + dy * dy + dz * dz < tol * tol


# called, not inlined (inlined, it made the wall kernel the longest compile by far), and compiled without Numba's
# reference counting: it allocates nothing, and would otherwise count a reference to each array argument per call
@njit(cache=True, _nrt=False)
def mesh_candidates(px, py, pz, ri, w, mesh, kin, mesh_tri, meta, grid_start, grid_tris, list_triangles, list_lo,
                    list_hi, cand_w, cand_n, cand_p, cand_d, cand_tri, cand_feat, nc, near_t, near_feat, near_p, near_d2):
    """Contacts of a sphere with one triangle mesh, without double counting across shared edges and vertices.

    The sphere is taken into the mesh's body frame (rotation by -angle about the kinematic axis, then back by a
    floating mesh's translation) and tests the
    triangles of its own list, ``list_triangles[list_lo:list_hi]`` (:func:`mesh_triangle_lists`), or with
    ``list_lo`` < 0 those of its cell in the finest of the mesh's grids (rows ``mesh``, ``mesh`` + 1, ...) whose
    reach covers its radius. Both are in ascending order and hold every triangle within its radius, so the
    contacts found are the same, in the same order.
    Triangle rows (18 floats): vertices a, b, c, unit normal, then flags of which edges (ab, bc, ca)
    and vertices can be contacted at all (convex or open ones: walls.mesh_feature_activity).
    Candidates are sorted face first, then edge, then vertex; an edge or vertex contact is dropped
    when it is inactive, when its closest point lies on a face in contact (a shared edge or vertex)
    or in the plane of one, so a flat surface split into triangles acts as one plane, a convex edge
    as one contact and a concave corner as its faces.
    """
    ox, oy, oz = kin[K_ORIGIN], kin[K_ORIGIN + 1], kin[K_ORIGIN + 2]
    ux, uy, uz = kin[K_AXIS], kin[K_AXIS + 1], kin[K_AXIS + 2]
    c = kin[K_COS]  # cos and sin of the current angle, set once per step
    s = kin[K_SIN]
    sx, sy, sz = kin[K_SHIFT], kin[K_SHIFT + 1], kin[K_SHIFT + 2]  # a floating mesh's translation (else 0)
    bx, by, bz = rotate_about_axis(px - ox, py - oy, pz - oz, ux, uy, uz, c, -s)
    bx += ox - sx
    by += oy - sy
    bz += oz - sz
    if list_lo >= 0:
        ids, a, b = list_triangles, list_lo, list_hi
    else:
        cell, base = _grid_cell(bx, by, bz, ri, mesh, meta)
        if cell < 0:
            return nc
        ids, a, b = grid_tris, grid_start[base + cell], grid_start[base + cell + 1]
    if a == b:
        return nc
    # closest points of all triangles listed, once
    n_near = 0
    r2 = ri * ri
    for k in range(a, b):
        t = ids[k]
        q = mesh_tri[t]
        # a triangle whose plane is a radius away or more is out of reach (exact, and one dot
        # product instead of the closest-point search: cells sized for the largest body hold many)
        dn = (bx - q[T_A]) * q[T_NORMAL] + (by - q[T_A + 1]) * q[T_NORMAL + 1] + (bz - q[T_A + 2]) * q[T_NORMAL + 2]
        if dn >= ri or dn <= -ri:
            continue
        cpx, cpy, cpz, feat = closest_point_on_triangle(bx, by, bz, q[T_A], q[T_A + 1], q[T_A + 2], q[T_B], q[T_B + 1], q[T_B + 2], q[T_C], q[T_C + 1],
                                                      q[T_C + 2])
        dx, dy, dz = bx - cpx, by - cpy, bz - cpz
        d2 = dx * dx + dy * dy + dz * dz
        if d2 >= r2 or d2 == 0.0:
            continue
        # a sphere behind a face (centre on the back side) is not in contact with it
        if feat == 0 and dx * q[T_NORMAL] + dy * q[T_NORMAL + 1] + dz * q[T_NORMAL + 2] <= 0.0:
            continue
        # flat and concave edges and their vertices are never contacts of their own (faces hold them);
        # a centre right above such an edge (both triangles report it) counts as a face contact
        if feat > 0 and q[T_EDGE_ACTIVE - 1 + feat] == 0.0:
            dn = dx * q[T_NORMAL] + dy * q[T_NORMAL + 1] + dz * q[T_NORMAL + 2]
            if dn <= 0.0 or d2 - dn * dn > (1e-6 * ri) ** 2:
                continue
            feat = 0
        if n_near < MAX_CELL_TRIANGLES:
            near_t[n_near] = t
            near_feat[n_near] = feat
            near_p[n_near, 0], near_p[n_near, 1], near_p[n_near, 2] = cpx, cpy, cpz
            near_d2[n_near] = d2
            n_near += 1
    if n_near == 0:
        return nc
    first = nc
    tol = 1e-9 * ri
    for feature_pass in range(3):  # faces, then edges, then vertices
        for k in range(n_near):
            feat = near_feat[k]
            kind = 0 if feat == 0 else (1 if feat <= 3 else 2)
            if kind != feature_pass:
                continue
            t = near_t[k]
            q = mesh_tri[t]
            cpx, cpy, cpz = near_p[k, 0], near_p[k, 1], near_p[k, 2]
            dx, dy, dz = bx - cpx, by - cpy, bz - cpz
            if kind > 0:
                dup = False
                # against every face in contact, including those merged into a deeper facet below:
                # a merged face still holds its edges, or its neighbours' edges would act twice
                for k2 in range(n_near):
                    if near_feat[k2] != 0:
                        continue
                    tm = near_t[k2]
                    if point_on_triangle(mesh_tri, tm, cpx, cpy, cpz, tol):
                        dup = True  # a shared edge or vertex of a face in contact
                        break
                    qm = mesh_tri[tm]
                    off = (cpx - qm[T_A]) * qm[T_NORMAL] + (cpy - qm[T_A + 1]) * qm[T_NORMAL + 1] + (cpz - qm[T_A + 2]) * qm[T_NORMAL + 2]
                    if abs(off) < tol:
                        dup = True  # an edge or vertex in the plane of a face in contact: same flat surface
                        break
                if not dup:
                    for m in range(first, nc):
                        if cand_feat[m] != 0 and point_on_triangle(mesh_tri, cand_tri[m], cpx, cpy, cpz, tol):
                            dup = True  # a shared edge or vertex of an edge or vertex already in contact
                            break
                if dup:
                    continue
            d = math.sqrt(near_d2[k])
            if kind == 0:
                # faces of a tessellated smooth surface (normals within SMOOTH_FACET_COS) are one
                # contact, the deepest: otherwise a sphere at a shallow concave kink touches both
                # facets with nearly the same overlap and feels twice the force
                merged = False
                for m in range(first, nc):
                    if cand_feat[m] == 0:
                        qm = mesh_tri[cand_tri[m]]
                        if qm[T_NORMAL] * q[T_NORMAL] + qm[T_NORMAL + 1] * q[T_NORMAL + 1] + qm[T_NORMAL + 2] * q[T_NORMAL + 2] > SMOOTH_FACET_COS:
                            merged = True
                            if d < cand_d[m]:
                                store_mesh_candidate(m, w, t, feat, d, dx, dy, dz, cpx + sx, cpy + sy, cpz + sz,
                                                      ox, oy, oz, ux,
                                                      uy, uz, c, s, cand_w, cand_n, cand_p, cand_d, cand_tri,
                                                      cand_feat)
                            break
                if merged:
                    continue
            if nc >= MAX_WALL_CANDIDATES:
                return nc
            store_mesh_candidate(nc, w, t, feat, d, dx, dy, dz, cpx + sx, cpy + sy, cpz + sz, ox, oy, oz, ux, uy, uz,
                                  c, s, cand_w,
                                  cand_n, cand_p, cand_d, cand_tri, cand_feat)
            nc += 1
    return nc


@njit(cache=True, inline="always")
def _grid_cell(bx, by, bz, ri, mesh, meta):
    """The cell of body-frame point b in the finest level of mesh grid ``mesh`` whose reach covers radius ``ri``
    (rows finest first), and that level's offset in the cell starts; cell -1 outside the grid."""
    level = 0
    n_levels = int(meta[mesh, M_LEVELS])
    while level < n_levels - 1 and ri > meta[mesh + level, M_REACH]:
        level += 1
    mesh = mesh + level
    gx = int(math.floor((bx - meta[mesh, M_LO]) / meta[mesh, M_CELL]))
    gy = int(math.floor((by - meta[mesh, M_LO + 1]) / meta[mesh, M_CELL]))
    gz = int(math.floor((bz - meta[mesh, M_LO + 2]) / meta[mesh, M_CELL]))
    nxg, nyg, nzg = int(meta[mesh, M_DIMS]), int(meta[mesh, M_DIMS + 1]), int(meta[mesh, M_DIMS + 2])
    if gx < 0 or gy < 0 or gz < 0 or gx >= nxg or gy >= nyg or gz >= nzg:
        return -1, 0
    return (gz * nyg + gy) * nxg + gx, int(meta[mesh, M_OFFSET])


@njit(cache=True, inline="always")
def store_mesh_candidate(k, w, t, feat, d, dx, dy, dz, cpx, cpy, cpz, ox, oy, oz, ux, uy, uz, c, s, cand_w, cand_n,
                          cand_p, cand_d, cand_tri, cand_feat):
    wnx, wny, wnz = rotate_about_axis(dx / d, dy / d, dz / d, ux, uy, uz, c, s)
    wpx, wpy, wpz = rotate_about_axis(cpx - ox, cpy - oy, cpz - oz, ux, uy, uz, c, s)
    cand_w[k] = w
    cand_n[k, 0], cand_n[k, 1], cand_n[k, 2] = wnx, wny, wnz
    cand_p[k, 0], cand_p[k, 1], cand_p[k, 2] = wpx + ox, wpy + oy, wpz + oz
    cand_d[k] = d
    cand_tri[k] = t
    cand_feat[k] = feat
    return


@njit(cache=True, inline="always")
def _cell_triangle_within(bx, by, bz, reach, cell, base, mesh_tri, grid_start, grid_tris):
    """Whether a triangle listed in one grid cell comes closer than ``reach`` to the body-frame point b."""
    for k in range(grid_start[base + cell], grid_start[base + cell + 1]):
        q = mesh_tri[grid_tris[k]]
        dn = (bx - q[T_A]) * q[T_NORMAL] + (by - q[T_A + 1]) * q[T_NORMAL + 1] + (bz - q[T_A + 2]) * q[T_NORMAL + 2]
        if dn >= reach or dn <= -reach:
            continue
        cpx, cpy, cpz, _ = closest_point_on_triangle(bx, by, bz, q[T_A], q[T_A + 1], q[T_A + 2], q[T_B], q[T_B + 1],
                                                     q[T_B + 2], q[T_C], q[T_C + 1], q[T_C + 2])
        dx, dy, dz = bx - cpx, by - cpy, bz - cpz
        if dx * dx + dy * dy + dz * dz < reach * reach:
            return True
    return False


@njit(cache=True, inline="always")
def list_grid_cell(bx, by, bz, row, meta):
    """The cell of list-grid row ``row`` holding the body-frame point b, or -1 outside the grid (farther than the
    grid's reach from every triangle)."""
    gx = int(math.floor((bx - meta[row, M_LO]) / meta[row, M_CELL]))
    gy = int(math.floor((by - meta[row, M_LO + 1]) / meta[row, M_CELL]))
    gz = int(math.floor((bz - meta[row, M_LO + 2]) / meta[row, M_CELL]))
    nxg, nyg, nzg = int(meta[row, M_DIMS]), int(meta[row, M_DIMS + 1]), int(meta[row, M_DIMS + 2])
    if gx < 0 or gy < 0 or gz < 0 or gx >= nxg or gy >= nyg or gz >= nzg:
        return -1
    return (gz * nyg + gy) * nxg + gx


@njit(cache=True)
def mesh_within_reach(px, py, pz, reach, mesh, kin, mesh_tri, meta, grid_start, grid_tris, list_grid=False):
    """Whether some triangle of a mesh, at its current angle, comes closer than ``reach`` to the point p.

    Scans the grid cells that the ball of radius ``reach`` about p overlaps, its own cell first: a triangle
    is listed in every cell it passes through, so the cell holding its closest point to p is among them. With
    ``list_grid`` (allowed while ``reach`` is within the mesh's list grid's, the largest body's radius plus the
    skin it was built for) only p's cell of the list grid, which lists every triangle within that reach of any of
    its points: the same answer from one cell of a few triangles.
    """
    ox, oy, oz = kin[K_ORIGIN], kin[K_ORIGIN + 1], kin[K_ORIGIN + 2]
    bx, by, bz = rotate_about_axis(px - ox, py - oy, pz - oz, kin[K_AXIS], kin[K_AXIS + 1], kin[K_AXIS + 2],
                                   kin[K_COS], -kin[K_SIN])
    bx += ox - kin[K_SHIFT]
    by += oy - kin[K_SHIFT + 1]
    bz += oz - kin[K_SHIFT + 2]
    if list_grid:
        row = mesh + int(meta[mesh, M_LEVELS])  # the list grid, after the size levels
        cell = list_grid_cell(bx, by, bz, row, meta)
        return cell >= 0 and _cell_triangle_within(bx, by, bz, reach, cell, int(meta[row, M_OFFSET]), mesh_tri,
                                                   grid_start, grid_tris)
    mesh = mesh + int(meta[mesh, M_LEVELS]) - 1  # the coarsest level: its cells list every triangle too
    h = meta[mesh, M_CELL]
    lx, ly, lz = meta[mesh, M_LO], meta[mesh, M_LO + 1], meta[mesh, M_LO + 2]
    nxg, nyg, nzg = int(meta[mesh, M_DIMS]), int(meta[mesh, M_DIMS + 1]), int(meta[mesh, M_DIMS + 2])
    base = int(meta[mesh, M_OFFSET])
    # the cells the ball's bounding box covers, clipped to the grid (which holds every triangle)
    x0, x1 = max(math.floor((bx - reach - lx) / h), 0), min(math.floor((bx + reach - lx) / h), nxg - 1)
    y0, y1 = max(math.floor((by - reach - ly) / h), 0), min(math.floor((by + reach - ly) / h), nyg - 1)
    z0, z1 = max(math.floor((bz - reach - lz) / h), 0), min(math.floor((bz + reach - lz) / h), nzg - 1)
    if x0 > x1 or y0 > y1 or z0 > z1:
        return False
    gx, gy, gz = math.floor((bx - lx) / h), math.floor((by - ly) / h), math.floor((bz - lz) / h)
    own = -1
    if 0 <= gx < nxg and 0 <= gy < nyg and 0 <= gz < nzg:
        own = (gz * nyg + gy) * nxg + gx
        if _cell_triangle_within(bx, by, bz, reach, own, base, mesh_tri, grid_start, grid_tris):
            return True
    r2 = reach * reach
    for cz in range(z0, z1 + 1):
        ez = max(lz + cz * h - bz, 0.0, bz - (lz + (cz + 1) * h))
        for cy in range(y0, y1 + 1):
            ey = max(ly + cy * h - by, 0.0, by - (ly + (cy + 1) * h))
            for cx in range(x0, x1 + 1):
                ex = max(lx + cx * h - bx, 0.0, bx - (lx + (cx + 1) * h))
                cell = (cz * nyg + cy) * nxg + cx
                # a cell whose box the ball does not reach holds no point within reach
                if cell == own or ex * ex + ey * ey + ez * ez >= r2:
                    continue
                if _cell_triangle_within(bx, by, bz, reach, cell, base, mesh_tri, grid_start, grid_tris):
                    return True
    return False


@njit(cache=True, parallel=True)
def near_wall_particles(pos, radius, reach, walls, wall_kin, list_grid=False):
    """Indices (ascending) of the particles within ``reach`` of touching some wall, the walls where they are now.

    Plane: signed distance < r + reach; cylinder (inside): R - rho < r + reach; mesh: the distance rho from
    its rotation axis within [rho_in - r - reach, rho_out + r + reach] (``walls.radial_extent`` rows: rho_in,
    rho_out), and then some triangle closer than r + reach (:func:`mesh_within_reach`). A plane or cylinder
    does not move; a mesh turns, so the list holds while a particle moves less than reach / 2 and the mesh
    turns less than reach / (2 rho_out): the step loop rebuilds when either is exceeded. ``list_grid``: the meshes'
    list grids cover ``reach`` (:func:`mesh_within_reach`).
    """
    n = pos.shape[0]
    keep = np.zeros(n, np.bool_)
    wall_type = walls.type
    wall_geom = walls.geom
    wall_rho = walls.radial_extent
    for i in prange(n):
        px, py, pz = pos[i, 0], pos[i, 1], pos[i, 2]
        r = radius[i] + reach
        for w in range(wall_type.size):
            g = wall_geom[w]
            if wall_type[w] == WALL_PLANE:
                if (px - g[G_POINT]) * g[G_NORMAL] + (py - g[G_POINT + 1]) * g[G_NORMAL + 1] + (pz - g[G_POINT + 2]) * g[G_NORMAL + 2] < r:
                    keep[i] = True
                    break
            elif wall_type[w] == WALL_CYLINDER:
                qx, qy, qz = px - g[G_ORIGIN], py - g[G_ORIGIN + 1], pz - g[G_ORIGIN + 2]
                a = qx * g[G_AXIS] + qy * g[G_AXIS + 1] + qz * g[G_AXIS + 2]
                rx, ry, rz = qx - a * g[G_AXIS], qy - a * g[G_AXIS + 1], qz - a * g[G_AXIS + 2]
                if g[G_RADIUS] - math.sqrt(rx * rx + ry * ry + rz * rz) < r:
                    keep[i] = True
                    break
            else:
                k = wall_kin[w]
                qx, qy, qz = px - k[K_ORIGIN], py - k[K_ORIGIN + 1], pz - k[K_ORIGIN + 2]
                a = qx * k[K_AXIS] + qy * k[K_AXIS + 1] + qz * k[K_AXIS + 2]
                rx, ry, rz = qx - a * k[K_AXIS], qy - a * k[K_AXIS + 1], qz - a * k[K_AXIS + 2]
                rho = math.sqrt(rx * rx + ry * ry + rz * rz)
                # a floating mesh's translation moves its surface off its radial extent by at most its length
                shift = math.sqrt(k[K_SHIFT] ** 2 + k[K_SHIFT + 1] ** 2 + k[K_SHIFT + 2] ** 2)
                if rho > wall_rho[w, 0] - shift - r and rho < wall_rho[w, 1] + shift + r and mesh_within_reach(
                        px, py, pz, r, int(g[G_MESH]), k, walls.triangles, walls.grid_meta, walls.grid_start,
                        walls.grid_triangles, list_grid):
                    keep[i] = True
                    break
    return np.flatnonzero(keep)


@njit(cache=True, inline="always")
def _list_cell_triangles(bx, by, bz, reach, row, meta, grid_start, grid_tris, mesh_tri, out, n, cap):
    """Append to ``out[n:]`` the triangles of list-grid row ``row`` within ``reach`` of body-frame point b (the
    cell holding b lists all of them: the row's reach covers ``reach``), ascending; returns the new count, or
    cap + 1 when more than ``cap`` would be held."""
    cell = list_grid_cell(bx, by, bz, row, meta)
    if cell < 0:
        return n
    base = int(meta[row, M_OFFSET])
    for k in range(grid_start[base + cell], grid_start[base + cell + 1]):
        t = grid_tris[k]
        q = mesh_tri[t]
        dn = (bx - q[T_A]) * q[T_NORMAL] + (by - q[T_A + 1]) * q[T_NORMAL + 1] + (bz - q[T_A + 2]) * q[T_NORMAL + 2]
        if dn >= reach or dn <= -reach:
            continue
        cpx, cpy, cpz, _ = closest_point_on_triangle(bx, by, bz, q[T_A], q[T_A + 1], q[T_A + 2], q[T_B], q[T_B + 1],
                                                     q[T_B + 2], q[T_C], q[T_C + 1], q[T_C + 2])
        dx, dy, dz = bx - cpx, by - cpy, bz - cpz
        if dx * dx + dy * dy + dz * dz < reach * reach:
            if n >= cap:
                return cap + 1
            out[n] = t
            n += 1
    return n


@njit(cache=True)
def _particle_mesh_list(px, py, pz, reach, skin, mesh, kin, walls, periodic_z, zlo, lz, out, cap):
    """The triangles of one mesh within ``reach`` of a sphere's centre p, ascending and without repeats, into
    ``out``; returns how many, or cap + 1 when more than ``cap``. With periodic z, a centre within ``skin`` of an
    end also collects those of its image across that end (where the step may wrap it before the next rebuild)."""
    ox, oy, oz = kin[K_ORIGIN], kin[K_ORIGIN + 1], kin[K_ORIGIN + 2]
    row = mesh + int(walls.grid_meta[mesh, M_LEVELS])  # the list grid, after the size levels
    n = 0
    n_images = 1
    if periodic_z and (pz - zlo < skin or zlo + lz - pz < skin):
        n_images = 2
    for image in range(n_images):
        qz = pz
        if image == 1:
            qz = pz + lz if pz - zlo < skin else pz - lz
        bx, by, bz = rotate_about_axis(px - ox, py - oy, qz - oz, kin[K_AXIS], kin[K_AXIS + 1], kin[K_AXIS + 2],
                                       kin[K_COS], -kin[K_SIN])
        n0 = n
        n = _list_cell_triangles(bx + ox - kin[K_SHIFT], by + oy - kin[K_SHIFT + 1], bz + oz - kin[K_SHIFT + 2],
                                 reach, row, walls.grid_meta, walls.grid_start,
                                 walls.grid_triangles, walls.triangles, out, n, cap)
        if n > cap:
            return n
        if image == 1:
            # merge the image's ascending run into the first, dropping repeats
            m = n0
            for k in range(n0, n):
                t = out[k]
                pos = m
                while pos > 0 and out[pos - 1] > t:
                    pos -= 1
                if pos > 0 and out[pos - 1] == t:
                    continue
                for j in range(m, pos, -1):
                    out[j] = out[j - 1]
                out[pos] = t
                m += 1
            n = m
    return n


@njit(cache=True, inline="always")
def _near_particle_list(pos, radius, skin, i, w, walls, wall_kin, periodic_z, zlo, lz, buf):
    """Particle i's list for mesh w into ``buf`` (:func:`_particle_mesh_list`), its centre wrapped into the periodic
    box as the wall kernel wraps it; returns the count (MAX_LISTED_TRIANGLES + 1: too long)."""
    pz = pos[i, 2]
    if periodic_z:
        pz = zlo + (pz - zlo) - lz * math.floor((pz - zlo) / lz)
    return _particle_mesh_list(pos[i, 0], pos[i, 1], pz, radius[i] + skin, skin, int(walls.geom[w, G_MESH]),
                               wall_kin[w], walls, periodic_z, zlo, lz, buf, MAX_LISTED_TRIANGLES)


@njit(cache=True, parallel=True)
def mesh_triangle_lists(pos, radius, skin, near, walls, wall_kin, periodic_z, zlo, lz, enabled=True,
                        room_per_list=LIST_ROOM):
    """Each near particle's triangles of each mesh within its radius plus ``skin``, the meshes where they are now.

    Entry q = k n_walls + w (particle ``near[k]``, wall w): ``triangles[start[q]:start[q + 1]]``, ascending. They
    hold every triangle the particle can touch until the next rebuild (it moves less than skin / 2, the mesh turns
    less than skin / 2 at its rim: the step loop's rebuild tests), so the wall kernel tests these few instead of
    a whole grid cell. ``listed[q]`` is 0 for a plane or cylinder and where a list would exceed
    MAX_LISTED_TRIANGLES (the wall kernel then searches the grid), and everywhere unless ``enabled``.
    ``room_per_list``: scratch entries per particle and mesh in the one pass that makes the lists (a chunk of
    particles whose lists need more makes them again). Returns (start, triangles, listed).
    """
    n_walls = walls.type.size
    nq = near.size * n_walls
    counts = np.zeros(nq, np.int64)
    listed = np.zeros(nq, np.int8)
    n_chunks = min(near.size, 64) if enabled else 0
    n_meshes = 0
    for w in range(n_walls):
        if walls.type[w] == WALL_MESH:
            n_meshes += 1
    # each chunk keeps its lists, in entry order, in a stretch of scratch with room_per_list per particle and mesh
    # (and one whole list besides); only a chunk whose lists outgrow it makes them a second time
    room = n_meshes * room_per_list
    extra = MAX_LISTED_TRIANGLES + 1 if room > 0 else 0
    scratch = np.empty(near.size * room + n_chunks * extra, np.int64)
    kept = np.zeros(n_chunks, np.int64)  # scratch entries of the chunk, -1 where they did not fit
    for c in prange(n_chunks):
        buf = np.empty(MAX_LISTED_TRIANGLES + 1, np.int64)
        k_lo = c * near.size // n_chunks
        s_lo = k_lo * room + c * extra
        s_hi = (c + 1) * near.size // n_chunks * room + (c + 1) * extra
        fill = s_lo
        for k in range(k_lo, (c + 1) * near.size // n_chunks):
            for w in range(n_walls):
                if walls.type[w] != WALL_MESH:
                    continue
                m = _near_particle_list(pos, radius, skin, near[k], w, walls, wall_kin, periodic_z, zlo, lz, buf)
                if m <= MAX_LISTED_TRIANGLES:
                    counts[k * n_walls + w] = m
                    listed[k * n_walls + w] = 1
                    if fill >= 0 and fill + m <= s_hi:
                        for j in range(m):
                            scratch[fill + j] = buf[j]
                        fill += m
                    else:
                        fill = -1
        kept[c] = fill - s_lo if fill >= 0 else -1
    start = np.zeros(nq + 1, np.int64)
    for q in range(nq):
        start[q + 1] = start[q] + counts[q]
    triangles = np.empty(start[nq], np.int64)
    for c in prange(n_chunks):
        k_lo = c * near.size // n_chunks
        k_hi = (c + 1) * near.size // n_chunks
        if kept[c] >= 0:
            s_lo = k_lo * room + c * extra
            t_lo = start[k_lo * n_walls]
            for j in range(kept[c]):
                triangles[t_lo + j] = scratch[s_lo + j]
            continue
        buf = np.empty(MAX_LISTED_TRIANGLES + 1, np.int64)
        for k in range(k_lo, k_hi):
            for w in range(n_walls):
                q = k * n_walls + w
                if not listed[q]:
                    continue
                m = _near_particle_list(pos, radius, skin, near[k], w, walls, wall_kin, periodic_z, zlo, lz, buf)
                for j in range(m):
                    triangles[start[q] + j] = buf[j]
    return start, triangles, listed
