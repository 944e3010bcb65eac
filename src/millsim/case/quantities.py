"""Quantities with explicit units in case files ("300 mm", "7800 kg/m3", "75 %Nc", "18.5 rpm"), read with pint."""

from __future__ import annotations

import functools
import re

from millsim._validation import InputError

# "m3", "mm2", "s-1" as engineers write them -> "m**3", ...: pint wants an explicit power
_POWER = re.compile(r"(?<=[A-Za-z])(-?\d+)(?![\d.])")


@functools.cache
def _registry():
    import pint

    return pint.UnitRegistry()


def parse_quantity(field, value, unit):
    """``value`` (a string with a unit, e.g. "300 mm") in SI ``unit`` (e.g. "m") as a float.

    A bare number is refused for a dimensional quantity: a case file states its units.
    """
    if isinstance(value, bool) or not isinstance(value, (str, int, float)):
        raise InputError(f"{field} = {value!r} is invalid: give a number with a unit, e.g. \"1 {unit}\"")
    if not isinstance(value, str):
        raise InputError(f"{field} = {value!r} has no unit: write it with one, e.g. \"{value} {unit}\"")
    import pint

    ureg = _registry()
    text = value.strip()
    number, _, units = text.partition(" ")
    try:
        quantity = ureg.Quantity(float(number), _POWER.sub(r"**\1", units.strip())) if units.strip() else None
    except (ValueError, pint.errors.PintError):
        quantity = None
    if quantity is None:
        raise InputError(f"{field} = {value!r} is invalid: write a number, a space and a unit, e.g. \"1 {unit}\"")
    try:
        return float(quantity.to(_POWER.sub(r"**\1", unit)).magnitude)
    except pint.errors.DimensionalityError:
        raise InputError(f"{field} = {value!r} has the wrong dimension: it must convert to {unit}") from None


_WRITTEN_AS = {"m": ("mm", 1e3), "Pa": ("MPa", 1e-6)}  # as engineers write sizes and moduli


def format_quantity(value, unit):
    """An SI float as a case-file string, e.g. 0.3, "m" -> "300 mm" (round-trips through parse_quantity)."""
    shown, factor = _WRITTEN_AS.get(unit, (unit, 1.0))
    for digits in (12, 15, 16, 17):  # the shortest text that reads back as the same float
        text = f"{value * factor:.{digits}g} {shown}"
        if parse_quantity("value", text, unit) == value:
            break
    return text


def parse_speed(field, value):
    """Mill speed: ("fraction", 0.75) from "75 %Nc" (or "75 %"), ("rpm", 18.5) from "18.5 rpm"."""
    if isinstance(value, str):
        text = value.strip().lower().replace(" ", "")
        for suffix in ("%nc", "%"):
            if text.endswith(suffix):
                try:
                    return "fraction", float(text[: -len(suffix)]) / 100.0
                except ValueError:
                    break
        if text.endswith("rpm"):
            try:
                return "rpm", float(text[:-3])
            except ValueError:
                pass
    raise InputError(f"{field} = {value!r} is invalid: write the speed as a percentage of critical (\"75 %Nc\") "
                     f"or in revolutions per minute (\"18.5 rpm\")")
