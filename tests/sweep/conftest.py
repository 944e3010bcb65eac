"""What the sweep tests share: one Numba thread for the reference runs, and a run's summary less what varies."""

import json

import numba
import pytest


@pytest.fixture
def one_thread():
    """The points run on one Numba thread each: the references here must too (the sum of the per-thread force
    buffers is taken in thread order, so the last digits depend on the thread count)."""
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)


def summary_numbers(folder):
    """A results folder's summary.json without its wall time and case-file path (which differ between runs)."""
    summary = json.loads((folder / "summary.json").read_text())
    for key in ("wall_s", "case_file"):
        summary.pop(key)
    return summary
