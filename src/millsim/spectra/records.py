"""Collision records: the engine's event rows with what the spectra need of both bodies at that moment.

The engine names bodies by persistent particle id (and walls by -1 - index); a record adds, read
from the particle state when the event arrives, each body's kind, diameter, mass, material and
component, so that records stay meaningful after particles break, leave or are replaced, and a
results file of records can be analysed again without the simulation.
"""

from __future__ import annotations

import numpy as np

from millsim.dem.events import EVENT_COLUMNS

RECORD_DTYPE = np.dtype(
    [(name, "f8") for name in EVENT_COLUMNS]
    + [("kind_i", "i1"), ("kind_j", "i1"), ("wall", "i4"), ("material_i", "i4"), ("material_j", "i4"),
       ("component_i", "i4"), ("component_j", "i4"), ("diameter_i", "f8"), ("diameter_j", "f8"), ("mass_i", "f8"),
       ("mass_j", "f8")]
)
"""One collision: EVENT_COLUMNS (SI), then body kinds (0 ball, 1 rock; kind_j = -1 for a wall), the wall
index (-1 for a pair), materials (material_j of a wall is the wall's), components (-1 for a wall),
diameters (m; nan for a wall) and masses (kg; inf for a wall)."""


def make_records(rows, state, wall_materials):
    """Records of engine event ``rows`` (N_EV columns) against the current ``state`` (ParticleState).

    ``wall_materials[w]`` is the material index of wall w. Every particle id must be present in the
    state: events are collected before particles are removed.
    """
    rows = np.asarray(rows, float)
    out = np.zeros(rows.shape[0], RECORD_DTYPE)
    for k, name in enumerate(EVENT_COLUMNS):
        out[name] = rows[:, k]
    if rows.shape[0] == 0:
        return out
    ids = state.particle_id
    lookup = np.full(int(ids.max()) + 1 if ids.size else 1, -1, np.int64)
    lookup[ids] = np.arange(ids.size)
    id_i = rows[:, 0].astype(np.int64)
    id_j = rows[:, 1].astype(np.int64)
    is_wall = id_j < 0
    if np.any(id_i >= lookup.size) or np.any(id_j >= lookup.size):
        raise RuntimeError("a collision event names a particle that is no longer in the simulation")
    ii = lookup[id_i]
    jj = np.where(is_wall, 0, lookup[np.where(is_wall, 0, id_j)])
    if np.any(ii < 0) or np.any(jj[~is_wall] < 0):
        raise RuntimeError("a collision event names a particle that is no longer in the simulation")
    wall = np.where(is_wall, -1 - id_j, -1)
    wall_mat = np.asarray(wall_materials, np.int64)
    out["kind_i"] = state.particle_type[ii]
    out["kind_j"] = np.where(is_wall, -1, state.particle_type[jj])
    out["wall"] = wall
    out["material_i"] = state.material[ii]
    out["material_j"] = np.where(is_wall, wall_mat[np.maximum(wall, 0)] if wall_mat.size else -1, state.material[jj])
    out["component_i"] = state.component[ii]
    out["component_j"] = np.where(is_wall, -1, state.component[jj])
    out["diameter_i"] = 2.0 * state.radius[ii]
    out["diameter_j"] = np.where(is_wall, np.nan, 2.0 * state.radius[jj])
    out["mass_i"] = state.mass[ii]
    out["mass_j"] = np.where(is_wall, np.inf, state.mass[jj])
    return out


def synthetic_records(n, **columns):
    """Records built column by column (tests, examples); unnamed columns are 0, wall = -1 unless given."""
    out = np.zeros(n, RECORD_DTYPE)
    out["wall"] = -1
    for name, value in columns.items():
        out[name] = value
    return out
