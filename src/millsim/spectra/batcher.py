"""Batches of collision spectra: the one place where records and charge samples are grouped into batches.

A batch is ``samples_per_batch`` samples of the charge (hold-up, mixing) and the collision records that
ended up to the last of them; it closes with the time, the walls' work on the charge and the change of
the charge's mechanical energy since the previous close. :class:`SpectraBatcher` does this for the live
run (:class:`~millsim.spectra.recorder.SpectraRecorder`) and for ``millsim spectra`` reading a record
store (:func:`~millsim.spectra.store.spectra_from_store`), so that both give the same numbers by
construction.
"""

from __future__ import annotations

import math

import numpy as np

from millsim._validation import InputError
from millsim.spectra.classes import SizeClasses
from millsim.spectra.mixing import radial_distribution, section_rsd
from millsim.spectra.spectra import KINDS


def work_on_charge(sim):
    """Work the walls have done on the particles so far, J (minus the walls' own torque . Omega work)."""
    return -float(sim.wall_work.sum())


def default_size_classes(diameters):
    """The sqrt(2) series anchored at 1 mm that spans ``diameters`` (m)."""
    d = np.asarray(diameters, float)
    lo = math.floor(math.log(d.min() / 1e-3, math.sqrt(2.0)) + 1e-9)
    hi = math.floor(math.log(d.max() / 1e-3, math.sqrt(2.0)) + 1e-9) + 1
    return SizeClasses(tuple(1e-3 * math.sqrt(2.0) ** np.arange(lo, hi + 1)))


class MixingSampler:
    """Per batch: section RSD of each kind (Rodriguez et al. 2018 eq. 1) and the radial distribution of each size class."""

    def __init__(self, mill_radius, size_classes, axis_origin=(0.0, 0.0), n_cells=20, n_bands=20):
        if not mill_radius > 0:
            raise InputError(f"mill_radius = {mill_radius!r} is invalid: it must be > 0 (m)")
        self.mill_radius = float(mill_radius)
        self.size_classes = size_classes
        self.axis_origin = np.asarray(axis_origin, float)
        self.n_cells = int(n_cells)
        self.n_bands = int(n_bands)
        self.batches = []
        self._open()

    def _open(self):
        self._rsd = [[] for _ in KINDS]
        self._radial = np.zeros((len(KINDS), self.size_classes.n, self.n_bands))
        self._n = 0

    def sample(self, position, diameter, kind):
        x = position[:, 0] - self.axis_origin[0]
        y = position[:, 1] - self.axis_origin[1]
        k = self.size_classes.index(diameter, "a particle in the mill")
        for kk in range(len(KINDS)):
            sel = kind == kk
            if np.count_nonzero(sel) >= 2:
                self._rsd[kk].append(section_rsd(x[sel], y[sel], self.mill_radius, self.n_cells))
                frac, _ = radial_distribution(x[sel], y[sel], self.mill_radius, k[sel], self.size_classes.n,
                                              self.n_bands)
                self._radial[kk] += np.nan_to_num(frac)
        self._n += 1

    def close_batch(self):
        rsd = np.array([np.nanmean(r) if r else np.nan for r in self._rsd])
        self.batches.append(dict(rsd=rsd, radial=self._radial / max(self._n, 1)))
        self._open()

    def to_dataset_vars(self):
        radial = np.stack([b["radial"] for b in self.batches]).mean(axis=0)
        return dict(
            section_rsd=(("batch", "kind"), np.stack([b["rsd"] for b in self.batches]),
                         dict(long_name="relative standard deviation of counts over the section grid (Rodriguez et al. 2018 eq. 1)")),
            radial_fraction=(("kind", "size_class", "radial_band"), radial,
                             dict(long_name="fraction of the class's particles in each band of r/R")),
        ), dict(radial_band=(np.arange(self.n_bands) + 0.5) / self.n_bands)


class SpectraBatcher:
    """Feeds an accumulator (and a mixing sampler) records and samples and closes a batch every
    ``samples_per_batch`` samples. ``start`` is the mark (time s, work on the charge J, mechanical energy J)
    the first batch is measured from."""

    def __init__(self, accumulator, samples_per_batch, start, mixing=None):
        self.accumulator, self.mixing = accumulator, mixing
        self.samples_per_batch = int(samples_per_batch)
        self.mark = tuple(float(x) for x in start)
        self.n_in_batch = 0
        accumulator.open_batch()

    @property
    def closes_next(self):
        """Whether the next sample closes a batch."""
        return self.n_in_batch + 1 == self.samples_per_batch

    def add_records(self, records):
        self.accumulator.add(records)

    def add_sample(self, diameter, mass, kind, component, position, mark):
        """One sample of the charge; ``mark`` (time, work on the charge, mechanical energy), or a callable giving
        it, is read only when the sample closes a batch. Returns True when it did."""
        self.accumulator.add_holdup(diameter, mass, kind, component)
        if self.mixing is not None:
            self.mixing.sample(position, diameter, kind)
        self.n_in_batch += 1
        if self.n_in_batch < self.samples_per_batch:
            return False
        end = tuple(float(x) for x in (mark() if callable(mark) else mark))
        t0, w0, e0 = self.mark
        self.accumulator.close_batch(end[0] - t0, end[1] - w0, end[2] - e0)
        if self.mixing is not None:
            self.mixing.close_batch()
        self.accumulator.open_batch()
        self.mark = end
        self.n_in_batch = 0
        return True

    def result(self, attrs):
        """The spectra Dataset of the whole batches (with the mixing measures when sampled)."""
        ds = self.accumulator.result(attrs)
        if self.mixing is not None:
            data, coords = self.mixing.to_dataset_vars()
            ds = ds.assign_coords(coords).assign(data)
        return ds
