"""What a run tells the outside while it goes: progress, phase changes and notes, through observers.

A run calls its observer; the base :class:`RunObserver` does nothing, so library use is quiet.
:class:`PlainTextObserver` writes plain lines (log files, batch queues); the command line adds a
live progress bar for terminals (``millsim.cli``).
"""

from __future__ import annotations

import sys
import time


class RunObserver:
    """Hooks a :class:`~millsim.run.MillRun` calls. Override the ones you need; each does nothing here.

    ``level`` of :meth:`message` is "info" (what the run is doing), "note" (a result needs care: a
    part-revolution, a charge that never settled) or "warning" (something went wrong and the run goes on).
    """

    def started(self, run):
        """The run starts or resumes (its simulation built, before the first step of this call)."""

    def phase_started(self, run, phase):
        """``phase`` (a :class:`~millsim.run.protocol.Phase`) begins."""

    def progress(self, run, steps_per_second):
        """A chunk of steps (about 0.1 s of simulated time) ended."""

    def message(self, level, text):
        """A line for the user."""

    def finished(self, run):
        """The protocol ended (results are ready) or the run stopped where it was asked to."""


class PlainTextObserver(RunObserver):
    """Plain lines to ``stream`` (default stderr): messages as they come, a progress line every ``every_s``
    wall seconds (a live bar means nothing in a log file)."""

    def __init__(self, stream=None, every_s=60.0):
        self.stream = stream
        self.every_s = float(every_s)
        self._last = None

    def _print(self, text):
        print(text, file=self.stream or sys.stderr, flush=True)

    def started(self, run):
        self._last = time.perf_counter()

    def message(self, level, text):
        self._print(text if level == "info" else f"{level}: {text}")

    def progress(self, run, steps_per_second):
        now = time.perf_counter()
        if self._last is not None and now - self._last < self.every_s:
            return
        self._last = now
        sim = run.simulation
        left = (run.end_time - sim.time) / max(steps_per_second * sim.time_step, 1e-12)
        self._print(f"{progress_text(run, steps_per_second)}, of {run.end_time:g} s; about {left / 60:.0f} min left")


def progress_text(run, steps_per_second):
    """"t = 1.20 s, 5,000 steps/s, 12,345 collisions": the state of a run in one line."""
    sim = run.simulation
    return f"t = {sim.time:.2f} s, {steps_per_second:,.0f} steps/s, {len(sim.events):,} collisions"
