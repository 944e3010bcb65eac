"""Liner profiles (shell plus lifter bars) and their triangle meshes, for a drum rotating about z."""

from __future__ import annotations

import math

import numpy as np

from millsim._validation import InputError
from millsim.dem.walls import Rotation, TriangleMesh


def lifter_liner_profile(diameter, n_lifters, lifter_height, lifter_width, n_arc=8, base_width=None):
    """Closed counter-clockwise polygon (x, y) of a shell with lifter bars, m.

    The shell has the inside diameter ``diameter``; each lifter is a bar of radial height
    ``lifter_height``, tangential width ``lifter_width`` at its top and ``base_width`` where it stands
    on the shell (None: the same, a rectangular bar; wider: a trapezoidal one), centred at angles
    2 pi k / n_lifters; ``n_arc`` chords span the shell between two lifters.
    """
    radius = 0.5 * diameter
    if not diameter > 0:
        raise InputError(f"diameter = {diameter!r} is invalid: it must be > 0 (m)")
    if not 0 <= lifter_height < 0.25 * diameter:
        raise InputError(f"lifter_height = {lifter_height!r} is invalid: it must lie in [0, D/4 = {0.25 * diameter:g}) m")
    if n_lifters < 0:
        raise InputError("n_lifters must be >= 0")
    if n_lifters == 0 or lifter_height == 0:
        n = max(n_arc * max(n_lifters, 12), 24)
        a = 2 * math.pi * np.arange(n) / n
        return radius * np.stack([np.cos(a), np.sin(a)], 1)
    base = lifter_width if base_width is None else base_width
    if base < lifter_width or base >= diameter:
        raise InputError(f"base_width = {base!r} is invalid: it must lie in [top width {lifter_width:g}, D) m")
    half_angle = math.asin(0.5 * base / radius)
    if 2 * half_angle * n_lifters >= 2 * math.pi:
        raise InputError(f"lifter width = {base!r} m is invalid: {n_lifters} lifters of that width do not fit")
    s_base = math.sqrt(radius**2 - (0.5 * base) ** 2)
    pts = []
    for k in range(n_lifters):
        th = 2 * math.pi * k / n_lifters
        er = np.array([math.cos(th), math.sin(th)])
        et = np.array([-math.sin(th), math.cos(th)])
        w, wb = 0.5 * lifter_width, 0.5 * base
        pts += [s_base * er - wb * et, (radius - lifter_height) * er - w * et, (radius - lifter_height) * er + w * et,
                s_base * er + wb * et]
        a0 = th + half_angle
        a1 = th + 2 * math.pi / n_lifters - half_angle
        for j in range(1, n_arc):
            a = a0 + (a1 - a0) * j / n_arc
            pts.append(radius * np.array([math.cos(a), math.sin(a)]))
    return np.array(pts)


def wave_liner_profile(diameter, n_waves, wave_height, n_per_wave=16):
    """Closed counter-clockwise polygon (x, y) of a wave liner, m: r(theta) = D/2 - (h/2)(1 - cos(n theta)).

    ``n_waves`` crests of height ``wave_height`` above the troughs, which lie on the inside-liner
    diameter ``diameter``; ``n_per_wave`` chords per wave.
    """
    if not diameter > 0:
        raise InputError(f"diameter = {diameter!r} is invalid: it must be > 0 (m)")
    if not 0 <= wave_height < 0.25 * diameter:
        raise InputError(f"wave_height = {wave_height!r} is invalid: it must lie in [0, D/4 = {0.25 * diameter:g}) m")
    if n_waves < 1:
        raise InputError(f"n_waves = {n_waves!r} is invalid: it must be >= 1")
    a = 2 * math.pi * np.arange(n_waves * n_per_wave) / (n_waves * n_per_wave)
    r = 0.5 * diameter - 0.5 * wave_height * (1.0 - np.cos(n_waves * a))
    return np.stack([r * np.cos(a), r * np.sin(a)], 1)


def profile_mesh(profile, length, material, angular_speed=0.0, n_z=4, z0=0.0, name="liner"):
    """Triangle mesh of a closed counter-clockwise profile (x, y) extruded from z0 to z0 + length, normals
    facing the axis; it turns about the z axis through the origin at ``angular_speed`` (rad/s,
    counter-clockwise seen from +z positive)."""
    if not length > 0:
        raise InputError(f"length = {length!r} is invalid: it must be > 0 (m)")
    n = len(profile)
    zs = z0 + np.linspace(0.0, length, n_z + 1)
    verts = np.vstack([np.c_[profile, np.full(n, z)] for z in zs])
    k, i = np.meshgrid(np.arange(n_z), np.arange(n), indexing="ij")
    a0 = (k * n + i).ravel()
    b0 = (k * n + (i + 1) % n).ravel()
    a1, b1 = a0 + n, b0 + n
    # the polygon runs counter-clockwise, so (a0, a1, b1) faces the inside
    faces = np.stack([np.c_[a0, b1, b0], np.c_[a0, a1, b1]], 1).reshape(-1, 3)
    mesh = TriangleMesh(verts, faces, material, rotation=Rotation((0, 0, 0), (0, 0, 1), angular_speed), name=name)
    # facing the charge: the normal of shell facets points towards the axis
    centre_dir = -mesh.triangles()[:, :2] / np.linalg.norm(mesh.triangles()[:, :2], axis=1)[:, None]
    if np.mean(np.einsum("ij,ij->i", mesh.normals[:, :2], centre_dir)) < 0:
        mesh = TriangleMesh(verts, faces[:, ::-1], material, rotation=mesh.rotation, name=name)
    return mesh


def lifter_liner_mesh(diameter, length, n_lifters, lifter_height, lifter_width, material, angular_speed=0.0,
                      n_arc=8, n_z=4, z0=0.0, base_width=None):
    """Triangle mesh of :func:`lifter_liner_profile` extruded from z0 to z0 + length (:func:`profile_mesh`)."""
    prof = lifter_liner_profile(diameter, n_lifters, lifter_height, lifter_width, n_arc, base_width)
    return profile_mesh(prof, length, material, angular_speed, n_z, z0)


def cone_end_mesh(shell_diameter, trunnion_diameter, cone_length, z_shell, toward, material, angular_speed=0.0,
                  n_theta=96, n_rings=None):
    """Triangle mesh of a conical mill head, normals facing the charge, closed at the trunnion by a disc.

    The cone runs from the shell (diameter ``shell_diameter`` at z = ``z_shell``) to the trunnion
    (``trunnion_diameter``) at z_shell + toward * cone_length, ``toward`` = -1 for the feed end
    (below z_shell), +1 for the discharge end. The trunnion opening is closed by a flat disc (the
    charge does not reach it; feed and discharge through it are not modelled).
    """
    if not 0 <= trunnion_diameter < shell_diameter:
        raise InputError(f"trunnion_diameter = {trunnion_diameter!r} is invalid: it must lie in [0, "
                         f"{shell_diameter:g}) m")
    if not cone_length > 0:
        raise InputError(f"cone_length = {cone_length!r} is invalid: it must be > 0 (m)")
    rs, rt = shell_diameter / 2, trunnion_diameter / 2
    n_rings = n_rings or max(2, int(math.ceil((rs - rt) / (2 * math.pi * rs / n_theta))))
    a = 2 * math.pi * np.arange(n_theta) / n_theta
    ring_r = np.linspace(rs, rt, n_rings + 1)
    ring_z = z_shell + toward * np.linspace(0.0, cone_length, n_rings + 1)
    verts = [np.c_[r * np.cos(a), r * np.sin(a), np.full(n_theta, z)] for r, z in zip(ring_r, ring_z)]
    faces = []
    for k in range(n_rings):
        for i in range(n_theta):
            a0, b0 = k * n_theta + i, k * n_theta + (i + 1) % n_theta
            faces += [(a0, b0 + n_theta, b0), (a0, a0 + n_theta, b0 + n_theta)]
    centre = len(verts) * n_theta
    verts.append(np.array([[0.0, 0.0, ring_z[-1]]]))
    last = n_rings * n_theta
    faces += [(last + i, centre, last + (i + 1) % n_theta) for i in range(n_theta)]
    verts, faces = np.vstack(verts), np.array(faces)
    mesh = TriangleMesh(verts, faces, material, rotation=Rotation((0, 0, 0), (0, 0, 1), angular_speed),
                        name="cone end")
    # facing the charge: the normals point into the mill (towards the belly, -toward along z)
    if np.mean(mesh.normals[:, 2] * -toward) < 0:
        mesh = TriangleMesh(verts, faces[:, ::-1], material, rotation=mesh.rotation, name="cone end")
    return mesh
