"""The bracketed 1-D search of a calibration: the coefficient whose virtual test gives the measured value."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from millsim._validation import InputError


class TargetOutOfRange(InputError):
    """The measured value lies outside what the coefficient's range gives; the message says which end."""


@dataclass
class SearchResult:
    """The coefficient found, the final bracket (low, high) whose outputs enclose the target, and every run."""

    coefficient: float
    bracket: tuple
    target: float
    tolerance: float
    runs: list = field(default_factory=list)  # (coefficient, output) in the order run
    rounds: int = 0

    @property
    def n_runs(self):
        return len(self.runs)


def bracketed_search(evaluate, low, high, target, tolerance, per_round=2, name="coefficient", output="output",
                     max_rounds=40):
    """The coefficient in [low, high] at which a monotone output crosses ``target``, to within ``tolerance``.

    ``evaluate(xs)`` returns the outputs at several coefficients at once (run in parallel). Both ends are run
    first; a target outside their outputs is refused naming the end it lies beyond. Each round then runs
    ``per_round`` coefficients evenly inside the bracket and keeps the sub-interval whose outputs enclose the
    target (a (per_round + 1)-section), until the bracket is narrower than ``tolerance``; the coefficient is
    then interpolated linearly between the bracket's ends. Outputs that are not monotone over the points run
    are refused (the test does not depend on the coefficient alone)."""
    if not high > low:
        raise InputError(f"the range [{low}, {high}] of {name} is empty")
    runs = []

    def run(xs):
        ys = [float(y) for y in evaluate(list(xs))]
        runs.extend(zip(map(float, xs), ys))
        return ys

    y_lo, y_hi = run([low, high])
    increasing = y_hi > y_lo
    if y_hi == y_lo:
        raise InputError(f"the {output} is {y_lo:g} at both ends of {name} ({low:g} and {high:g}): it does not "
                         f"depend on {name} over this range")
    lo_end, hi_end = (min(y_lo, y_hi), max(y_lo, y_hi))
    if not lo_end <= target <= hi_end:
        beyond_high = (target > hi_end) == increasing
        end, at = ("high", high) if beyond_high else ("low", low)
        raise TargetOutOfRange(f"the measured {output} {target:g} lies beyond what {name} in [{low:g}, {high:g}] "
                               f"gives ({y_lo:g} at {low:g}, {y_hi:g} at {high:g}): it is past the {end} end "
                               f"({name} = {at:g}); widen the range there")
    a, b, ya, yb = low, high, y_lo, y_hi
    rounds = 0
    while b - a > tolerance and rounds < max_rounds:
        xs = list(np.linspace(a, b, per_round + 2)[1:-1])
        ys = run(xs)
        pts = [(a, ya), *zip(xs, ys), (b, yb)]
        values = np.array([y for _, y in pts])
        steps = np.diff(values) if increasing else -np.diff(values)
        if np.any(steps < -1e-12 * max(1.0, abs(target))):
            raise InputError(f"the {output} is not monotone in {name} over [{a:g}, {b:g}]: "
                             + ", ".join(f"{x:.4g} -> {y:.4g}" for x, y in pts))
        for (x0, y0), (x1, y1) in zip(pts[:-1], pts[1:]):
            if min(y0, y1) <= target <= max(y0, y1):
                a, ya, b, yb = x0, y0, x1, y1
                break
        rounds += 1
    coefficient = a if yb == ya else a + (target - ya) * (b - a) / (yb - ya)
    return SearchResult(float(coefficient), (float(a), float(b)), float(target), float(tolerance), runs, rounds)
