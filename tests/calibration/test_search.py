"""The bracketed search: a coefficient planted in a synthetic measurement is found within the tolerance; a
target out of range names the end it lies beyond; outputs that are not monotone are refused."""

import math

import pytest

from millsim._validation import InputError
from millsim.calibration import TargetOutOfRange, bracketed_search, rebound_distance_frictionless


def rebound(e):
    return rebound_distance_frictionless(0.1, math.radians(45), e, 0.145, 0.0055)


@pytest.mark.parametrize("planted, per_round", [(0.623, 2), (0.703, 3), (0.31, 1)])
def test_a_planted_coefficient_is_found_within_the_tolerance(planted, per_round):
    calls = []

    def evaluate(xs):
        calls.append(len(xs))
        return [rebound(x) for x in xs]

    found = bracketed_search(evaluate, 0.3, 0.95, rebound(planted), 0.002, per_round=per_round)
    assert found.coefficient == pytest.approx(planted, abs=0.002)
    assert found.bracket[0] <= planted <= found.bracket[1] and found.bracket[1] - found.bracket[0] <= 0.002
    # both ends first, then per_round at a time until the bracket of 0.65 is 0.002 wide
    rounds = math.ceil(math.log(0.65 / 0.002) / math.log(per_round + 1))
    assert calls == [2] + [per_round] * rounds and found.n_runs == 2 + per_round * rounds


def test_a_target_out_of_range_names_the_end_it_lies_beyond():
    evaluate = lambda xs: [rebound(x) for x in xs]  # noqa: E731
    with pytest.raises(TargetOutOfRange, match=r"past the high end \(coefficient = 0.8\)"):
        bracketed_search(evaluate, 0.3, 0.8, rebound(0.9), 0.01)
    with pytest.raises(TargetOutOfRange, match=r"past the low end \(coefficient = 0.5\)"):
        bracketed_search(evaluate, 0.5, 0.8, rebound(0.4), 0.01)
    # a decreasing output: the ends swap
    with pytest.raises(TargetOutOfRange, match="past the high end"):
        bracketed_search(lambda xs: [-rebound(x) for x in xs], 0.3, 0.8, -rebound(0.9), 0.01)


def test_outputs_that_are_not_monotone_are_refused():
    with pytest.raises(InputError, match="not monotone"):
        bracketed_search(lambda xs: [math.sin(8 * x) for x in xs], 0.0, 1.0, 0.5, 0.001, per_round=3)
    with pytest.raises(InputError, match="does not depend on"):
        bracketed_search(lambda xs: [1.0 for _ in xs], 0.0, 1.0, 1.0, 0.01)
