"""Collision events: one record per contact from first touch to separation.

Columns (all float64): i and j (particle ids; j = -1 - wall index for a wall), t_start and t_end (s),
e_normal, e_tangential, e_rolling (dissipated energies by channel, J), e_loading (work of the
loading phase, J), v_impact (normal approach speed at first touch, m/s), delta_max (largest
overlap, m), m_eff (reduced mass, kg; the particle's mass for a wall), x, y, z (the contact point at
separation, lab frame, z inside the periodic box, m).
"""

from __future__ import annotations

import numpy as np

from millsim.dem.layout import N_EV

EVENT_COLUMNS = ("i", "j", "t_start", "t_end", "e_normal", "e_tangential", "e_rolling", "e_loading", "v_impact",
                 "delta_max", "m_eff", "x", "y", "z")
assert len(EVENT_COLUMNS) == N_EV


class CollisionEvents:
    """Growing store of collision events; loggers read what arrived since they last looked."""

    def __init__(self, keep=True):
        self.keep = keep
        self._chunks = []
        self.count = 0
        self.totals = np.zeros(3)  # summed e_normal, e_tangential, e_rolling of all events (J)
        self._listeners = []

    def append(self, rows):
        self.count += rows.shape[0]
        self.totals += rows[:, 4:7].sum(axis=0)
        for listener in self._listeners:
            listener(rows)
        if self.keep:
            self._chunks.append(rows)

    def subscribe(self, listener):
        """``listener(rows)`` is called with every new block of events (for streaming or binning)."""
        self._listeners.append(listener)
        return listener

    def unsubscribe(self, listener):
        self._listeners.remove(listener)

    def to_array(self):
        if not self._chunks:
            return np.zeros((0, N_EV))
        if len(self._chunks) > 1:
            self._chunks = [np.vstack(self._chunks)]
        return self._chunks[0]

    def __getitem__(self, column):
        return self.to_array()[:, EVENT_COLUMNS.index(column)]

    def __len__(self):
        return self.count

    @property
    def dissipated_energy(self):
        """Total energy dissipated in all events so far (J)."""
        return float(self.totals.sum())
