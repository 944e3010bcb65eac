"""The points of a sweep: a full grid, a list, or a Latin hypercube over the axes, each with its own seed."""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from millsim._validation import InputError
from millsim.sweep.spec import split_quantity

SEED_FIELD = "run.seed"


@dataclass(frozen=True)
class SweepPoint:
    """One run of a sweep: its number, the fields it varies (``inputs``) and every override it applies."""

    index: int
    inputs: dict
    overrides: dict

    @property
    def label(self):
        """The name of the point's results folder, ``p007``."""
        return f"p{self.index:03d}"


def base_case(spec, root):
    """The sweep's base :class:`~millsim.case.Case`: the embedded one, or the case file named (relative to
    ``root``, the sweep file's folder)."""
    from millsim.case import default_case, load_case

    if spec.sweep.base == "default":
        return default_case()
    path = Path(spec.sweep.base)
    if not path.is_absolute():
        path = Path(root) / path
    if not path.is_file():
        raise InputError(f"sweep.base = {spec.sweep.base!r} is invalid: no case file at {str(path)!r} (give "
                         f"\"default\" or the path of a case file, relative to the sweep file)")
    return load_case(path)


def _grid(axes):
    points = []
    for combo in itertools.product(*(a.values for a in axes)):
        point = {}
        for axis, value in zip(axes, combo):
            point.update(axis.settings(value))
        points.append(point)
    return points


def _latin_hypercube(axes, samples, seed):
    """``samples`` points, one in each of ``samples`` equal slices of every axis (McKay et al. 1979)."""
    from scipy.stats import qmc

    rng = np.random.default_rng(seed)
    try:
        sampler = qmc.LatinHypercube(d=len(axes), rng=rng)
    except TypeError:  # scipy < 1.15 names it seed
        sampler = qmc.LatinHypercube(d=len(axes), seed=rng)
    u = sampler.random(samples)
    points = []
    for row in u:
        point = {}
        for axis, ui in zip(axes, row):
            lo, hi, unit = axis.bounds()
            x = lo * (hi / lo) ** ui if axis.scale == "log" else lo + ui * (hi - lo)
            if axis.integer:
                x = int(round(x))
            point[axis.field] = (f"{x:.6g} {unit}" if not axis.integer else f"{x} {unit}") if unit else x
        points.append(point)
    return points


def point_seeds(root_seed, n):
    """``n`` independent run seeds from one root: numpy's ``SeedSequence(root).spawn(n)``, one 32-bit word each."""
    return [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(root_seed).spawn(n)]


def sweep_points(spec, base=None):
    """The :class:`SweepPoint` list of ``spec``, each checked against the base case (an unknown field or a value
    out of its range is refused before anything runs, naming the point)."""
    design = spec.sweep.design
    if design == "grid":
        varied = _grid(spec.axes)
    elif design == "latin_hypercube":
        varied = _latin_hypercube(spec.axes, spec.sweep.samples, spec.sweep.seed)
    else:
        varied = [dict(p) for p in spec.points]
    seeded = SEED_FIELD in spec.overrides or any(SEED_FIELD in v for v in varied)
    seeds = None if seeded else point_seeds(spec.sweep.seed, len(varied))
    points = []
    for k, inputs in enumerate(varied):
        overrides = {**spec.overrides, **inputs}
        if seeds is not None:
            overrides[SEED_FIELD] = seeds[k]
        points.append(SweepPoint(k, inputs, overrides))
    if base is not None:
        point_cases(base, points)
    return points


def point_cases(base, points):
    """{label: the point's :class:`~millsim.case.Case`}; a point whose overrides the base case refuses is named."""
    cases = {}
    for p in points:
        try:
            cases[p.label] = base.with_overrides(p.overrides)
        except InputError as err:
            given = ", ".join(f"{f} = {v!r}" for f, v in p.inputs.items())
            raise InputError(f"sweep point {p.label} ({given}): {err}") from None
    return cases


def input_columns(points):
    """The varied fields, in order of first appearance."""
    seen = {}
    for p in points:
        for name in p.inputs:
            seen.setdefault(name, None)
    return list(seen)


def input_number(value):
    """The number of an input as the table holds it: ``"65 %Nc"`` -> 65.0 (the unit goes to the table's units)."""
    number, unit = split_quantity(value)
    return (number, unit) if number is not None else (value, "")
