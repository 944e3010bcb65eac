"""Collect spectra and mixing measures from a running Simulation, without keeping its events in memory.

:class:`SpectraRecorder` subscribes to the simulation's collision events and bins them as they
arrive (:class:`~millsim.spectra.spectra.SpectraAccumulator`); at ``samples_per_batch`` samples per
batch it records the charge hold-up, the mixing measures and the wall work; optionally it streams
every collision record and charge snapshot to an HDF5 file (:mod:`millsim.spectra.store`) from which
:func:`~millsim.spectra.store.spectra_from_store` recomputes everything with other classes or bins.
"""

from __future__ import annotations

import math

import numpy as np

from millsim._validation import InputError, require_positive, require_range
from millsim.bodies import BALL, ROCK
from millsim.spectra.batcher import MixingSampler, SpectraBatcher, default_size_classes, work_on_charge
from millsim.spectra.classes import COLLISION_ENERGY_BINS, SPECIFIC_ENERGY_BINS
from millsim.spectra.mixing import unsuccessful_collisions
from millsim.spectra.records import make_records
from millsim.spectra.spectra import SpectraAccumulator


class SpectraRecorder:
    """Bins a simulation's collisions into spectra from now on, one batch per ``batch_duration`` (s).

    Make it after the warm-up (steady state), run a whole number of batches (revolutions), then call
    :meth:`finish` for the spectra Dataset. ``wall_roles`` says which walls are liner (shell,
    lifters) and which are end walls; ``energy_split`` is "stiffness" (moduli of the materials, or
    ``split_moduli`` {material: (Y Pa, nu)} to use real moduli where the DEM softened them) or "mass".
    ``store`` is a path for an HDF5 file of every record and snapshot (written atomically at finish).
    ``mill_radius`` turns on the mixing measures; ``capture_check_every`` (s) turns on the count of
    unsuccessful ball-ball collisions (see :func:`~millsim.spectra.mixing.unsuccessful_collisions`).
    """

    def __init__(self, sim, batch_duration, *, size_classes=None, wall_roles=None, energy_split="stiffness",
                 split_moduli=None, collision_bins=COLLISION_ENERGY_BINS, specific_bins=SPECIFIC_ENERGY_BINS,
                 samples_per_batch=10, n_components=None, store=None, mill_radius=None, axis_origin=(0.0, 0.0),
                 capture_check_every=None, gap_fraction=0.5, attrs=None):
        if not batch_duration > 0:
            raise InputError(f"batch_duration = {batch_duration!r} is invalid: it must be > 0 (s)")
        if int(samples_per_batch) != samples_per_batch or samples_per_batch < 1:
            raise InputError(f"samples_per_batch = {samples_per_batch!r} is invalid: it must be a whole number >= 1")
        if not (gap_fraction >= 0 and math.isfinite(gap_fraction)):
            raise InputError(f"gap_fraction = {gap_fraction!r} is invalid: it must be >= 0 and finite (of a rock radius)")
        if len(sim.state) == 0:
            raise InputError("the simulation has no particles: add the charge before starting the recorder")
        sim.run(steps=0)  # set up the engine (time step, walls) if it is not yet
        self.sim = sim
        st = sim.state
        self.size_classes = size_classes or default_size_classes(2.0 * st.radius)
        self.size_classes.index(2.0 * st.radius, "a particle in the mill")
        n_walls = len(sim.walls)
        wall_roles = list(wall_roles) if wall_roles is not None else ["liner"] * n_walls
        if len(wall_roles) != n_walls:
            raise InputError(f"wall_roles has {len(wall_roles)} entries; the simulation has {n_walls} walls")
        names = list(sim.materials.materials)
        youngs = np.array([sim.materials.materials[m].youngs_modulus for m in names])
        poisson = np.array([sim.materials.materials[m].poisson_ratio for m in names])
        for name, (y, nu) in (split_moduli or {}).items():
            k = sim.materials.index(name)
            require_positive(f"split_moduli[{name!r}] Young's modulus", y)
            require_range(f"split_moduli[{name!r}] Poisson ratio", nu, -1.0, 0.5, low_open=True, high_open=True)
            youngs[k], poisson[k] = y, nu
        self.n_components = int(n_components or (int(st.component.max()) + 1))
        self.accumulator = SpectraAccumulator(self.size_classes, self.n_components, energy_split, youngs, poisson,
                                              collision_bins, specific_bins, wall_roles)
        self.mixing = MixingSampler(mill_radius, self.size_classes, axis_origin) if mill_radius is not None else None
        self.batcher = SpectraBatcher(self.accumulator, samples_per_batch, self._mark(), self.mixing)
        self.batch_duration = float(batch_duration)
        self.samples_per_batch = int(samples_per_batch)
        self.gap_fraction = float(gap_fraction)
        self.attrs = dict(attrs or {})
        self._wall_materials = np.array([sim.materials.index(w.material) for w in sim.walls], np.int64)
        self._pending_ball_ball = []
        self._unsuccessful = []  # per batch: (ball-ball collisions checked, unsuccessful)
        self._bb = [0, 0]
        self._store = None
        if store is not None:
            from millsim.spectra.store import SpectraStore

            self._store = SpectraStore(store, sim, self.batch_duration, self.samples_per_batch, names, youngs,
                                       poisson, wall_roles, self._wall_materials, self.attrs)
        self._t_start = float(sim.time)
        self._start_step = sim.step
        self._finished = False
        self._listener = sim.events.subscribe(self._on_events)
        self._logger = sim.attach(self._on_sample, every=self.batch_duration / self.samples_per_batch)
        self._capture_logger = None
        if capture_check_every is not None:
            if not capture_check_every > 0:
                raise InputError(f"capture_check_every = {capture_check_every!r} is invalid: it must be > 0 (s)")
            self._capture_logger = sim.attach(self._check_captures, every=capture_check_every)

    def _mark(self):
        sim = self.sim
        return (sim.time, work_on_charge(sim), sim.kinetic_energy() + sim.potential_energy())

    def _on_events(self, rows):
        rec = make_records(rows, self.sim.state, self._wall_materials)
        self.batcher.add_records(rec)
        if self._store is not None:
            self._store.add_records(rec)
        if self._capture_logger is not None:
            bb = (rec["kind_i"] == BALL) & (rec["kind_j"] == BALL)
            if np.any(bb):
                self._pending_ball_ball.append(rec[bb][["i", "j"]])

    def _check_captures(self, sim):
        if not self._pending_ball_ball:
            return
        ids = np.concatenate(self._pending_ball_ball)
        self._pending_ball_ball = []
        st = sim.state
        lookup = np.full(int(st.particle_id.max()) + 1, -1, np.int64)
        lookup[st.particle_id] = np.arange(len(st))
        i = lookup[ids["i"].astype(np.int64)]
        j = lookup[ids["j"].astype(np.int64)]
        rocks = st.particle_type == ROCK
        unsuccessful = unsuccessful_collisions(np.c_[st.position[i], st.radius[i]], np.c_[st.position[j], st.radius[j]],
                                               st.position[rocks], st.radius[rocks], self.gap_fraction, sim.periodic_z)
        self._bb[0] += unsuccessful.size
        self._bb[1] += int(unsuccessful.sum())

    def _on_sample(self, sim):
        if self._finished:
            return
        st = sim.state
        if self._store is not None:
            self._store.add_sample(sim)
        closing = self.batcher.closes_next
        if closing and self._capture_logger is not None:
            self._check_captures(sim)
        if self.batcher.add_sample(2.0 * st.radius, st.mass, st.particle_type, st.component, st.position, self._mark):
            self._unsuccessful.append(tuple(self._bb))
            self._bb = [0, 0]

    def steps_for_batches(self, n_batches):
        """Steps to run from now until ``n_batches`` whole batches have closed in all."""
        interval = max(1, int(round(self.batch_duration / self.samples_per_batch / self.sim.time_step)))
        target = self._start_step + n_batches * self.samples_per_batch * interval
        return max(0, target - self.sim.step)

    @property
    def n_batches(self):
        return len(self.accumulator.batches)

    def finish(self):
        """Stop recording; returns the spectra of the whole batches as an xarray Dataset.

        A batch still open (part of a revolution) is dropped: spectra use whole batches only.
        """
        import millsim

        self._finished = True
        self.sim.detach(self._logger)
        if self._capture_logger is not None:
            self.sim.detach(self._capture_logger)
        self.sim.events.unsubscribe(self._listener)
        attrs = dict(millsim_version=millsim.__version__, batch_duration_s=self.batch_duration,
                     samples_per_batch=self.samples_per_batch, time_step_s=self.sim.time_step,
                     started_at_s=self._t_start, **self.attrs)
        ds = self.batcher.result(attrs)
        if self._capture_logger is not None:
            checked = np.array([u[0] for u in self._unsuccessful], float)
            bad = np.array([u[1] for u in self._unsuccessful], float)
            with np.errstate(invalid="ignore"):
                share = bad / checked
            ds["unsuccessful_share"] = (("batch",), share, dict(long_name="share of ball-ball collisions with no rock "
                                                                "caught between the balls"))
            ds.attrs["unsuccessful_share"] = float(bad.sum() / checked.sum()) if checked.sum() else float("nan")
        if self._store is not None:
            self._store.close()
        return ds
