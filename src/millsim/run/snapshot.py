"""Portable snapshots of a mill run: the particles, the walls' angles and speeds and the time, in HDF5.

Unlike a checkpoint (a pickle of the whole run, for one millsim version), a snapshot is plain arrays
that any HDF5 reader opens (h5py, h5dump, ParaView's HDF5 reader). Datasets, one row per particle:
``position`` (N, 3) m, ``velocity`` (N, 3) m/s, ``angular_velocity`` (N, 3) rad/s, ``radius`` (N,) m,
``mass`` (N,) kg, ``material`` (N,) names, ``kind`` (N,) "ball" or "rock", ``particle_id`` (N,), the
user columns under ``columns/NAME`` (N,); per wall: ``wall_angle`` rad and ``wall_angular_speed`` rad/s. Attributes: ``time_s``, ``case``,
``geometry_hash`` (of the [mill] and [liner] sections, which a run continued from the snapshot must
share), ``millsim_version``, ``format``.
"""

from __future__ import annotations

import hashlib
import json

import numpy as np

from millsim._validation import InputError
from millsim.io.atomic import atomic_path

FORMAT = 1


def geometry_hash(case):
    """A hash of the case's mill and liner (what the bodies' positions are relative to)."""
    data = json.dumps([case.mill.model_dump(mode="json"), case.liner.model_dump(mode="json")], sort_keys=True)
    return hashlib.sha256(data.encode()).hexdigest()[:16]


def write_snapshot(path, run):
    """Write the state of ``run`` (a :class:`~millsim.run.MillRun`) to ``path`` atomically."""
    import h5py

    import millsim
    from millsim.bodies import BODY_NAMES

    sim = run.simulation
    st = sim.state
    names = np.array(list(sim.materials.materials), dtype=object)
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        for name in ("position", "velocity", "angular_velocity", "radius", "mass", "particle_id"):
            f.create_dataset(name, data=getattr(st, name))
        f.create_dataset("material", data=names[st.material].astype("S"))
        for name, values in st.columns.items():
            f.create_dataset(f"columns/{name}", data=values)
        f.create_dataset("kind", data=np.array([BODY_NAMES[int(k)] for k in st.particle_type], dtype="S"))
        f.create_dataset("wall_angle", data=np.array([sim.wall_angle(w) for w in range(len(sim.walls))]))
        f.create_dataset("wall_angular_speed", data=np.array([sim.wall_rotation(w)[1] for w in range(len(sim.walls))]))
        f.attrs.update(time_s=float(sim.time), case=run.case.name, geometry_hash=geometry_hash(run.case),
                       millsim_version=millsim.__version__, format=FORMAT)
    return path


def read_snapshot(path, case):
    """The arrays of a snapshot as a dict (materials and kinds as str arrays); refused clearly if it is not a
    millsim snapshot or was taken of another mill or liner than ``case``'s."""
    import h5py

    try:
        f = h5py.File(path, "r")
    except (OSError, ValueError) as err:
        raise InputError(f"{str(path)!r} is not a readable snapshot ({err})") from None
    with f:
        if f.attrs.get("format") != FORMAT or "position" not in f:
            raise InputError(f"{str(path)!r} is not a millsim snapshot (format {FORMAT})")
        if f.attrs["geometry_hash"] != geometry_hash(case):
            raise InputError(f"{str(path)!r} is a snapshot of case {f.attrs['case']!r}, whose [mill] or [liner] "
                             f"differs from those of {case.name!r}: a snapshot continues only in the same mill")
        data = {k: f[k][()] for k in f if k != "columns"}
        data["columns"] = {k: v[()] for k, v in f["columns"].items()} if "columns" in f else {}
        data["time"] = float(f.attrs["time_s"])
    data["material"] = data["material"].astype(str)
    data["kind"] = data["kind"].astype(str)
    unknown = sorted(set(data["material"]) - set(case.materials))
    if unknown:
        raise InputError(f"{str(path)!r} holds bodies of material {unknown[0]!r}, which case {case.name!r} does not "
                         f"define; valid: {sorted(case.materials)}")
    return data
