"""Sweep files: a base case, axes over any case field, the design that combines them, and where to run.

A sweep file is TOML::

    [sweep]
    base = "default"            # the embedded case, or a case file (relative to this file)
    design = "grid"             # "grid": every combination; "points": the [[points]] tables;
                                # "latin_hypercube": `samples` points over [low, high] of each axis
    seed = 2026                 # root of the points' seeds (numpy SeedSequence.spawn)

    [[axes]]
    field = "operation.speed"
    values = ["65 %Nc", "80 %Nc"]

    [overrides]                 # the same for every point
    "run.simulated" = "2 s"

    [cluster]                   # optional: a LocalCluster here unless a scheduler is named
    workers = 2
    threads_per_worker = 1
    # scheduler = "tcp://head-node:8786"

Fields are named as in :meth:`~millsim.case.Case.with_overrides` (``"contacts.0.friction"``), values are
written as in a case file (``"65 %Nc"``, ``"300 mm"``, ``0.3``).
"""

from __future__ import annotations

import re
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from millsim._toml import read_toml, validation_message
from millsim._validation import InputError

_NUMBER_AND_UNIT = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*$")


def split_quantity(value):
    """``"65 %Nc"`` -> (65.0, "%Nc"); a number -> (number, ""); text with no leading number -> (None, text)."""
    if isinstance(value, bool):
        return None, str(value)
    if isinstance(value, (int, float)):
        return float(value), ""
    if isinstance(value, str):
        m = _NUMBER_AND_UNIT.match(value)
        if m:
            return float(m.group(1)), m.group(2)
    return None, str(value)


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Axis(_Section):
    """One case field varied: ``values`` (grid), or ``low`` and ``high`` (Latin hypercube). Fields that move
    together (a fill of balls and ore in a fixed ratio) are one axis: ``fields`` and a list of values for each."""

    field: str | None = Field(None, description="dotted case field, e.g. \"operation.speed\"")
    fields: list[str] | None = Field(None, description="grid: fields that move together; each value a list")
    values: list[Any] | None = Field(None, description="grid: the values, written as in a case file")
    low: float | str | None = Field(None, description="latin_hypercube: lower end, e.g. \"65 %Nc\"")
    high: float | str | None = Field(None, description="latin_hypercube: upper end, in the unit of low")
    scale: Literal["linear", "log"] = Field("linear", description="latin_hypercube: sampled evenly in x or log x")
    integer: bool = Field(False, description="latin_hypercube: round to whole numbers (lifter count, seed)")

    @model_validator(mode="after")
    def _check(self):
        if (self.field is None) == (self.fields is None):
            raise ValueError("an axis names one field = \"...\" or several fields = [...] that move together")
        for name in self.names:
            if not name or name.strip() != name:
                raise ValueError(f"field = {name!r} is invalid: name a case field, e.g. \"operation.speed\"")
        if self.values is not None and len(self.values) == 0:
            raise ValueError(f"axis {self.label!r} has no values: give at least one")
        if self.fields is not None:
            if self.low is not None:
                raise ValueError(f"axis {self.label!r}: fields that move together take values, not low and high")
            for v in self.values or []:
                if not isinstance(v, list) or len(v) != len(self.fields):
                    raise ValueError(f"axis {self.label!r}: each value is a list of {len(self.fields)} (one for "
                                     f"each of fields), got {v!r}")
        if (self.low is None) != (self.high is None):
            raise ValueError(f"axis {self.label!r}: give both low and high, or neither")
        if self.low is not None:
            lo, unit_lo = split_quantity(self.low)
            hi, unit_hi = split_quantity(self.high)
            if lo is None or hi is None:
                raise ValueError(f"axis {self.field!r}: low = {self.low!r} and high = {self.high!r} must be numbers "
                                 f"with an optional unit, e.g. \"65 %Nc\"")
            if unit_lo != unit_hi:
                raise ValueError(f"axis {self.field!r}: low is in {unit_lo!r} but high in {unit_hi!r}: use one unit")
            if not hi > lo:
                raise ValueError(f"axis {self.field!r}: high = {self.high!r} must exceed low = {self.low!r}")
            if self.scale == "log" and lo <= 0:
                raise ValueError(f"axis {self.field!r}: a log scale needs low > 0 (got {self.low!r})")
        return self

    @property
    def names(self):
        """The fields this axis sets."""
        return [self.field] if self.field is not None else list(self.fields)

    @property
    def label(self):
        return self.field if self.field is not None else " + ".join(self.fields)

    def settings(self, value):
        """{field: value} for one value of the axis."""
        return {self.field: value} if self.field is not None else dict(zip(self.fields, value))

    def bounds(self):
        """(low, high, unit) of a Latin-hypercube axis."""
        lo, unit = split_quantity(self.low)
        hi, _ = split_quantity(self.high)
        return lo, hi, unit


class Cluster(_Section):
    """Where the points run: a LocalCluster of ``workers`` x ``threads_per_worker`` Numba threads, or a scheduler."""

    workers: int | None = Field(None, ge=1, description="local worker processes; none: min(points, cores)")
    threads_per_worker: int | None = Field(None, ge=1, description="Numba threads in each worker; none: "
                                                                   "cores // workers")
    scheduler: str | None = Field(None, description="address of a running Dask scheduler, e.g. \"tcp://host:8786\"")


class SweepSettings(_Section):
    base: str = Field("default", description="\"default\" (the embedded case) or a case file path")
    design: Literal["grid", "points", "latin_hypercube"] = "grid"
    seed: int = Field(2026, ge=0, description="root of every point's run.seed (numpy SeedSequence.spawn)")
    samples: int | None = Field(None, ge=1, description="latin_hypercube: number of points")
    name: str | None = Field(None, description="a title for the table and the figures")


class SweepSpec(_Section):
    """A whole sweep file (see the module's docstring)."""

    sweep: SweepSettings = Field(default_factory=SweepSettings)
    axes: list[Axis] = Field(default_factory=list)
    points: list[dict[str, Any]] = Field(default_factory=list)
    overrides: dict[str, Any] = Field(default_factory=dict)
    cluster: Cluster = Field(default_factory=Cluster)

    @model_validator(mode="after")
    def _check(self):
        design = self.sweep.design
        fields = [name for a in self.axes for name in a.names]
        if len(set(fields)) != len(fields):
            raise ValueError(f"an axis field appears twice: {fields}")
        if design == "points":
            if not self.points:
                raise ValueError("design = \"points\" needs [[points]] tables of dotted fields and values")
            if self.axes:
                raise ValueError("design = \"points\" takes [[points]], not [[axes]]")
            for k, point in enumerate(self.points):
                if not point:
                    raise ValueError(f"points.{k} is empty: give at least one field")
        else:
            if self.points:
                raise ValueError(f"[[points]] belong to design = \"points\", not {design!r}")
            if not self.axes:
                raise ValueError(f"design = {design!r} needs at least one [[axes]] table")
        for axis in self.axes:
            if design == "grid" and axis.values is None:
                raise ValueError(f"axis {axis.label!r}: a grid needs values = [...]")
            if design == "latin_hypercube" and axis.low is None:
                raise ValueError(f"axis {axis.label!r}: a Latin hypercube needs low and high")
        if design == "latin_hypercube" and self.sweep.samples is None:
            raise ValueError("design = \"latin_hypercube\" needs sweep.samples, the number of points")
        return self


def load_sweep(source):
    """A :class:`SweepSpec` and the folder its relative paths start from, from a sweep file path or TOML text."""
    data, origin, root = read_toml(source, "sweep")
    try:
        return SweepSpec.model_validate(data), root
    except ValidationError as err:
        raise InputError(validation_message(origin, err)) from None
