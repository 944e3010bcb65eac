"""Collision records and charge snapshots streamed to HDF5, and spectra recomputed from them.

Layout of ``events.h5`` (h5py): dataset ``records`` (RECORD_DTYPE, one row per collision, in arrival
order); ``samples`` (one row per sample: time s, records so far, work of the walls on the charge so far J, mechanical
energy J); snapshots as flat arrays ``snap_kind``, ``snap_component``, ``snap_diameter`` (m),
``snap_mass`` (kg), ``snap_position`` (m, float32) with ``snap_offset`` (rows of sample k are
offset[k]:offset[k+1]); attributes: materials, moduli, wall roles, batch length, version, case.
The file is written as ``NAME.partial`` and renamed when complete.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from millsim._validation import InputError
from millsim.spectra.batcher import MixingSampler, SpectraBatcher, default_size_classes, work_on_charge
from millsim.spectra.classes import COLLISION_ENERGY_BINS, SPECIFIC_ENERGY_BINS
from millsim.spectra.records import RECORD_DTYPE
from millsim.spectra.spectra import SpectraAccumulator

SAMPLE_DTYPE = np.dtype([("time", "f8"), ("records_end", "i8"), ("work_on_charge", "f8"), ("mechanical_energy", "f8")])
_CHUNK_ROWS = 8192
_FLUSH_ROWS = 200_000  # records kept in memory before they are written (a few tens of MB at most)


def _appendable(f, name, dtype, shape_tail=()):
    return f.create_dataset(name, shape=(0, *shape_tail), maxshape=(None, *shape_tail), dtype=dtype,
                            chunks=(_CHUNK_ROWS, *shape_tail), compression="lzf")


def _append(ds, rows):
    n = ds.shape[0]
    ds.resize(n + rows.shape[0], axis=0)
    ds[n:] = rows


class SpectraStore:
    """Writer of an events.h5 file (see the module docstring); used by SpectraRecorder."""

    def __init__(self, path, sim, batch_duration, samples_per_batch, material_names, youngs, poisson, wall_roles,
                 wall_materials, attrs):
        import h5py

        import millsim

        self.path = Path(path)
        self.tmp = self.path.with_name(self.path.name + ".partial")
        self.f = h5py.File(self.tmp, "w")
        f = self.f
        f.attrs.update(dict(millsim_version=millsim.__version__, batch_duration_s=batch_duration,
                            samples_per_batch=samples_per_batch, material_names=json.dumps(list(material_names)),
                            youngs_modulus=np.asarray(youngs), poisson_ratio=np.asarray(poisson),
                            wall_roles=json.dumps(list(wall_roles)), wall_materials=np.asarray(wall_materials),
                            time_step_s=sim.time_step, started_at_s=sim.time, attrs=json.dumps(attrs, default=str)))
        self.records = _appendable(f, "records", RECORD_DTYPE)
        self.samples = _appendable(f, "samples", SAMPLE_DTYPE)
        self.snap_kind = _appendable(f, "snap_kind", "i1")
        self.snap_component = _appendable(f, "snap_component", "i4")
        self.snap_diameter = _appendable(f, "snap_diameter", "f8")
        self.snap_mass = _appendable(f, "snap_mass", "f8")
        self.snap_position = _appendable(f, "snap_position", "f4", (3,))
        self.snap_offset = [0]
        self._start = np.zeros(1, SAMPLE_DTYPE)
        self._start[0] = (sim.time, 0, work_on_charge(sim), sim.kinetic_energy() + sim.potential_energy())
        f.create_dataset("start", data=self._start)
        self.n_records = 0
        self._pending = []
        self._n_pending = 0

    _DATASETS = ("records", "samples", "snap_kind", "snap_component", "snap_diameter", "snap_mass", "snap_position")

    def __getstate__(self):
        """For a checkpoint: everything is written to the .partial file, which keeps what it holds now."""
        self._flush()
        self.f.flush()
        state = {k: v for k, v in self.__dict__.items() if k not in ("f",) + self._DATASETS}
        state["rows"] = {name: getattr(self, name).shape[0] for name in self._DATASETS}
        return state

    def __setstate__(self, state):
        """Resume: reopen the .partial file and drop what was written after the checkpoint."""
        import h5py

        rows = state.pop("rows")
        self.__dict__.update(state)
        if not self.tmp.exists():
            raise InputError(f"{self.tmp} is missing: the collision records of this run cannot be continued")
        self.f = h5py.File(self.tmp, "r+")
        for name, n in rows.items():
            ds = self.f[name]
            if ds.shape[0] < n:
                raise InputError(f"{self.tmp} holds fewer {name} rows ({ds.shape[0]}) than its checkpoint ({n})")
            ds.resize(n, axis=0)
            setattr(self, name, ds)

    def add_records(self, records):
        if records.size:
            self._pending.append(records)
            self._n_pending += records.size
            self.n_records += records.size
            if self._n_pending >= _FLUSH_ROWS:
                self._flush()

    def _flush(self):
        if self._pending:
            _append(self.records, np.concatenate(self._pending))
            self._pending = []
            self._n_pending = 0

    def add_sample(self, sim):
        st = sim.state
        row = np.zeros(1, SAMPLE_DTYPE)
        row[0] = (sim.time, self.n_records, work_on_charge(sim), sim.kinetic_energy() + sim.potential_energy())
        _append(self.samples, row)
        _append(self.snap_kind, st.particle_type.astype(np.int8))
        _append(self.snap_component, st.component.astype(np.int32))
        _append(self.snap_diameter, 2.0 * st.radius)
        _append(self.snap_mass, st.mass)
        _append(self.snap_position, st.position.astype(np.float32))
        self.snap_offset.append(self.snap_offset[-1] + len(st))

    def close(self):
        self._flush()
        self.f.create_dataset("snap_offset", data=np.asarray(self.snap_offset, np.int64))
        self.f.close()
        os.replace(self.tmp, self.path)


def spectra_from_store(path, size_classes=None, energy_split="stiffness", collision_bins=COLLISION_ENERGY_BINS,
                       specific_bins=SPECIFIC_ENERGY_BINS, n_components=None, mill_radius=None, axis_origin=(0.0, 0.0)):
    """Recompute the spectra (and mixing measures, given ``mill_radius``) from an events.h5 file.

    Batches are rebuilt from the stored samples exactly as the recorder made them, so the same
    classes and bins give the same numbers as the recorder did during the run.
    """
    import h5py

    path = Path(path)
    if not path.exists():
        raise InputError(f"{path} does not exist: collision records are written by a run with --record-events "
                         "(SpectraRecorder(store=...))")
    with h5py.File(path, "r") as f:
        a = dict(f.attrs)
        samples = f["samples"][:]
        start = f["start"][0]
        offset = f["snap_offset"][:]
        diam = f["snap_diameter"][:]
        kind = f["snap_kind"][:]
        comp = f["snap_component"][:]
        mass = f["snap_mass"][:]
        pos = f["snap_position"][:]
        records = f["records"]
        if records.shape[0] == 0:
            raise InputError(f"{path} holds no collision events: the run recorded none (was the recorder started "
                             "before the end of the run?)")
        per_batch = int(a["samples_per_batch"])
        size_classes = size_classes or default_size_classes(diam)
        acc = SpectraAccumulator(size_classes, int(n_components or comp.max() + 1), energy_split,
                                 a["youngs_modulus"], a["poisson_ratio"], collision_bins, specific_bins,
                                 json.loads(a["wall_roles"]))
        mixing = MixingSampler(mill_radius, size_classes, axis_origin) if mill_radius is not None else None
        batcher = SpectraBatcher(acc, per_batch, (start["time"], start["work_on_charge"], start["mechanical_energy"]),
                                 mixing)
        first = 0
        for k, s in enumerate(samples):
            batcher.add_records(records[first:s["records_end"]])
            first = s["records_end"]
            sl = slice(offset[k], offset[k + 1])
            batcher.add_sample(diam[sl], mass[sl], kind[sl], comp[sl], pos[sl].astype(float),
                               (s["time"], s["work_on_charge"], s["mechanical_energy"]))
    attrs = json.loads(a["attrs"])
    attrs.update(millsim_version=str(a["millsim_version"]), batch_duration_s=float(a["batch_duration_s"]),
                 samples_per_batch=per_batch, time_step_s=float(a["time_step_s"]),
                 started_at_s=float(a["started_at_s"]), source=str(path))
    return batcher.result(attrs)
