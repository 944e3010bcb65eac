"""Particle state as a structure of arrays: one row per particle, never a Python object per particle."""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

def _empty(shape, dtype=float):
    return np.zeros(shape, dtype=dtype)


@dataclass
class ParticleState:
    """Per-particle arrays (SI units). ``particle_id`` is persistent across reordering and removal."""

    position: np.ndarray  # (N, 3) m
    velocity: np.ndarray  # (N, 3) m/s
    angular_velocity: np.ndarray  # (N, 3) rad/s
    force: np.ndarray  # (N, 3) N, of the last step
    torque: np.ndarray  # (N, 3) N m
    radius: np.ndarray  # (N,) m
    mass: np.ndarray  # (N,) kg
    inertia: np.ndarray  # (N,) kg m2 (solid sphere 2/5 m R^2)
    material: np.ndarray  # (N,) material index
    particle_type: np.ndarray  # (N,) int8 type number; the layers above name the types (millsim.bodies)
    component: np.ndarray  # (N,) int32 group number, for the layers above (an ore type)
    fixed: np.ndarray  # (N,) bool: not integrated
    particle_id: np.ndarray  # (N,) int64
    # user columns: name -> (N,) array that the engine carries along (reordering, removal, checkpoints) and never
    # reads; the layers above keep their per-particle quantities here (a rock's fracture energy, its damage)
    columns: dict = field(default_factory=dict)

    @classmethod
    def empty(cls):
        return cls(_empty((0, 3)), _empty((0, 3)), _empty((0, 3)), _empty((0, 3)), _empty((0, 3)), _empty(0),
                   _empty(0), _empty(0), _empty(0, np.int64), _empty(0, np.int8), _empty(0, np.int32),
                   _empty(0, np.bool_), _empty(0, np.int64))

    def __len__(self):
        return self.radius.size

    def _arrays(self):
        return [f.name for f in fields(self) if f.name != "columns"]

    def append(self, other: "ParticleState"):
        """Append the rows of ``other``; a user column that one side lacks is NaN (or 0 for integers) there."""
        n_self, n_other = len(self), len(other)
        for name in self._arrays():
            setattr(self, name, np.concatenate([getattr(self, name), getattr(other, name)]))
        for name in set(self.columns) | set(other.columns):
            mine = self.columns.get(name)
            theirs = other.columns.get(name)
            like = mine if mine is not None else theirs
            blank = np.nan if like.dtype.kind == "f" else 0
            mine = mine if mine is not None else np.full(n_self, blank, like.dtype)
            theirs = theirs if theirs is not None else np.full(n_other, blank, like.dtype)
            self.columns[name] = np.concatenate([mine, theirs.astype(like.dtype)])

    def take(self, index):
        """Keep the rows ``index`` in that order (reordering or removal)."""
        for name in self._arrays():
            setattr(self, name, np.ascontiguousarray(getattr(self, name)[index]))
        for name, values in self.columns.items():
            self.columns[name] = np.ascontiguousarray(values[index])

    def nbytes(self):
        return sum(getattr(self, name).nbytes for name in self._arrays()) + sum(
            v.nbytes for v in self.columns.values())
