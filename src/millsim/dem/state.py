"""Particle state as a structure of arrays: one row per particle, never a Python object per particle."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

BALL = 0
ROCK = 1
KINDS = {"ball": BALL, "rock": ROCK}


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
    kind: np.ndarray  # (N,) BALL or ROCK
    component: np.ndarray  # (N,) ore type / component id
    fracture_energy: np.ndarray  # (N,) J/kg, for breakage (nan if unused)
    damage: np.ndarray  # (N,) accumulated damage D in [0, 1]
    fixed: np.ndarray  # (N,) bool: not integrated
    particle_id: np.ndarray  # (N,) int64

    @classmethod
    def empty(cls):
        return cls(_empty((0, 3)), _empty((0, 3)), _empty((0, 3)), _empty((0, 3)), _empty((0, 3)), _empty(0),
                   _empty(0), _empty(0), _empty(0, np.int64), _empty(0, np.int8), _empty(0, np.int32), _empty(0),
                   _empty(0), _empty(0, np.bool_), _empty(0, np.int64))

    def __len__(self):
        return self.radius.size

    def append(self, other: "ParticleState"):
        for f in fields(self):
            setattr(self, f.name, np.concatenate([getattr(self, f.name), getattr(other, f.name)]))

    def take(self, index):
        """Keep the rows ``index`` in that order (reordering or removal)."""
        for f in fields(self):
            setattr(self, f.name, np.ascontiguousarray(getattr(self, f.name)[index]))

    def nbytes(self):
        return sum(getattr(self, f.name).nbytes for f in fields(self))
