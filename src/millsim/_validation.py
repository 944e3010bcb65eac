"""Small helpers that turn bad input into clear errors naming the field, the value and the valid range."""

from __future__ import annotations

import math

import numpy as np


class InputError(ValueError):
    """Invalid user input: the message names the field, the value and what would be valid."""


def _as_array(value):
    return np.asarray(value, dtype=float)


def require_positive(name: str, value, *, allow_inf: bool = False):
    """Raise InputError unless every element of ``value`` is finite (or +inf when allowed) and > 0."""
    arr = _as_array(value)
    bad = ~(arr > 0) | np.isnan(arr)
    if not allow_inf:
        bad |= np.isinf(arr)
    if np.any(bad):
        shown = arr[bad].ravel()[0] if arr.ndim else float(arr)
        raise InputError(f"{name} = {shown!r} is invalid: it must be > 0{'' if allow_inf else ' and finite'}")
    return value


def require_nonnegative(name: str, value):
    arr = _as_array(value)
    bad = ~(arr >= 0) | ~np.isfinite(arr)
    if np.any(bad):
        shown = arr[bad].ravel()[0] if arr.ndim else float(arr)
        raise InputError(f"{name} = {shown!r} is invalid: it must be >= 0 and finite")
    return value


def require_range(name: str, value, low: float, high: float, *, low_open: bool = False, high_open: bool = False):
    """Raise InputError unless low <= value <= high (ends open where asked)."""
    arr = _as_array(value)
    ok_low = arr > low if low_open else arr >= low
    ok_high = arr < high if high_open else arr <= high
    bad = ~(ok_low & ok_high) | np.isnan(arr)
    if np.any(bad):
        shown = arr[bad].ravel()[0] if arr.ndim else float(arr)
        lb = "(" if low_open else "["
        hb = ")" if high_open else "]"
        hi = "inf" if math.isinf(high) else f"{high:g}"
        raise InputError(f"{name} = {shown!r} is invalid: it must lie in {lb}{low:g}, {hi}{hb}")
    return value
