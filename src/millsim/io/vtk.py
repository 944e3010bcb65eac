"""ParaView frames: particles and mesh walls as VTK files (pyevtk), one ``.pvd`` time series each.

Attach a :class:`VTKFrameWriter` to a Simulation as a logger; open ``particles.pvd`` and
``walls.pvd`` in ParaView (particles as points with a ``radius`` array: use the Glyph filter with
scale by ``radius``, factor 2, for spheres).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from millsim._validation import InputError


def _rotate(points, origin, axis, angle):
    """Rodrigues rotation of (n, 3) points by ``angle`` (rad) about ``axis`` through ``origin``."""
    k = np.asarray(axis, float)
    p = np.asarray(points, float) - origin
    c, s = math.cos(angle), math.sin(angle)
    return p * c + np.cross(k, p) * s + np.outer(p @ k, k) * (1 - c) + origin


class VTKFrameWriter:
    """Logger writing particles (``.vtu`` points) and every triangle-mesh wall (``.vtu`` triangles) per call.

    Point data of particles: radius (m), velocity (m/s, vector), speed (m/s), kind (0 ball, 1 rock),
    component, particle id and every numeric user column (the fracture energy and damage of breakage). Walls are written in their current rotated position. Both ``.pvd``
    indexes are rewritten after every frame, so a run that stops keeps a readable series.
    """

    def __init__(self, folder, max_frames=10_000):
        try:
            import pyevtk  # noqa: F401
        except ImportError as err:  # pragma: no cover - a declared dependency
            raise InputError("VTK output needs pyevtk (pip install pyevtk)") from err
        if int(max_frames) != max_frames or max_frames < 1:
            raise InputError(f"max_frames = {max_frames!r} is invalid: it must be a whole number >= 1")
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.max_frames = int(max_frames)
        self.frames = []  # (time, particle file, wall file or None)

    def __call__(self, sim):
        from pyevtk.hl import pointsToVTK, unstructuredGridToVTK
        from pyevtk.vtk import VtkTriangle

        k = len(self.frames)
        if k >= self.max_frames:
            return
        st = sim.state
        pos = np.ascontiguousarray(st.position)
        if sim.periodic_z is not None:
            zlo, zhi = sim.periodic_z
            pos[:, 2] = zlo + np.mod(pos[:, 2] - zlo, zhi - zlo)
        vel = st.velocity
        data = dict(radius=np.ascontiguousarray(st.radius), speed=np.linalg.norm(vel, axis=1),
                    velocity=tuple(np.ascontiguousarray(vel[:, a]) for a in range(3)),
                    kind=st.particle_type.astype(np.float64), component=st.component.astype(np.float64),
                    particle_id=st.particle_id.astype(np.float64))
        for name, values in st.columns.items():  # the layers' per-particle quantities (fracture energy, damage)
            if values.dtype.kind in "fiub" and name not in data:
                data[name] = np.ascontiguousarray(values, dtype=np.float64)
        stem = f"particles_{k:05d}"
        pointsToVTK(str(self.folder / stem), np.ascontiguousarray(pos[:, 0]), np.ascontiguousarray(pos[:, 1]),
                    np.ascontiguousarray(pos[:, 2]), data=data)
        wall_file = None
        tris = []
        for w, wall in enumerate(sim.walls):
            if hasattr(wall, "faces"):
                rot = wall.rotation
                verts = _rotate(wall.vertices, rot.origin, rot.axis, sim.wall_angle(w))
                tris.append(verts[wall.faces].reshape(-1, 3))
        if tris:
            pts = np.vstack(tris)
            n_tri = pts.shape[0] // 3
            wall_file = f"walls_{k:05d}"
            unstructuredGridToVTK(str(self.folder / wall_file), np.ascontiguousarray(pts[:, 0]),
                                  np.ascontiguousarray(pts[:, 1]), np.ascontiguousarray(pts[:, 2]),
                                  connectivity=np.arange(3 * n_tri, dtype=np.int64),
                                  offsets=3 * np.arange(1, n_tri + 1, dtype=np.int64),
                                  cell_types=np.full(n_tri, VtkTriangle.tid, np.uint8))
        self.frames.append((float(sim.time), stem + ".vtu", None if wall_file is None else wall_file + ".vtu"))
        self._write_index()

    def _write_index(self):
        from pyevtk.vtk import VtkGroup

        for name, col in (("particles", 1), ("walls", 2)):
            entries = [(t, f[col]) for f in self.frames for t in [f[0]] if f[col] is not None]
            if not entries:
                continue
            group = VtkGroup(str(self.folder / (name + ".partial")))
            for t, fname in entries:
                group.addFile(filepath=str(self.folder / fname), sim_time=t)  # stored relative to the .pvd
            group.save()
            (self.folder / (name + ".partial.pvd")).replace(self.folder / (name + ".pvd"))
