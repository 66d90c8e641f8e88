"""Integer bisection of thresholds, every draw at once (``apps.bisection``): the exact
adjacent pair for every threshold in the bracket, censoring at both ends, the fewest
evaluations, no level twice, every round one batch; and the levels the old float
bisection skipped (7 between 6 and 8) are reached."""

from __future__ import annotations

import math

import pytest

from ppc_mujoco.apps.bisection import ABOVE, BELOW, INSIDE, bisect_levels
from ppc_mujoco.apps.study_data import median_interval, quantiles


def recording(threshold_of):
    """An ``evaluate`` that holds below each draw's threshold, counting its calls."""
    calls: list[list[tuple[int, int]]] = []

    def evaluate(pairs):
        calls.append(list(pairs))
        return [(level < threshold_of[d], f"run {d}@{level}") for d, level in pairs]

    return evaluate, calls


@pytest.mark.parametrize("lo,hi", [(1, 2), (1, 64), (0, 40), (3, 17), (5, 8)])
def test_every_threshold_in_the_bracket_is_found_exactly(lo, hi):
    thresholds = dict(enumerate(range(lo - 2, hi + 3)))  # below, inside and above the bracket
    evaluate, calls = recording(thresholds)
    found = bisect_levels(evaluate, list(thresholds), lo, hi)
    assert list(found) == list(thresholds)
    for d, t in thresholds.items():
        th = found[d]
        if t <= lo:
            assert (th.where, th.held, th.broken) == (BELOW, lo - 1, lo)
        elif t > hi:
            assert (th.where, th.held, th.broken) == (ABOVE, hi, hi + 1)
        else:  # the first broken level is the threshold, the last held the one below it
            assert (th.where, th.held, th.broken) == (INSIDE, t - 1, t), (t, th)
        # every level at most once, and no more than both ends plus ceil(log2) middles
        levels = [level for call in calls for dd, level in call if dd == d]
        assert len(levels) == len(set(levels)) == th.evaluations
        assert th.evaluations <= 2 + math.ceil(math.log2(hi - lo))
        assert th.results[th.held if th.where != BELOW else lo] == f"run {d}@{th.held if th.where != BELOW else lo}"
    # rounds: the ends of every draw in the first batch, then one middle per unresolved draw per batch
    assert len(calls[0]) == 2 * len(thresholds)
    for call in calls[1:]:
        assert len({d for d, _ in call}) == len(call)
    assert len(calls) <= 1 + math.ceil(math.log2(hi - lo))


def test_the_level_between_two_tried_levels_is_tried():
    """Between a held 6 and a broken 8 the old bisection (Python's round of 7.0 +- 0.5) gave
    up; on integers 7 is evaluated and decides."""
    for t in (7, 8):
        evaluate, calls = recording({0: t})
        th = bisect_levels(evaluate, [0], 6, 8)[0]
        assert [level for call in calls for _, level in call] == [6, 8, 7]
        assert (th.held, th.broken) == (t - 1, t)


def test_bad_brackets_and_draws_are_refused():
    evaluate, _ = recording({0: 3})
    for lo, hi in ((3, 3), (4, 2), (1.0, 4)):
        with pytest.raises(ValueError):
            bisect_levels(evaluate, [0], lo, hi)
    with pytest.raises(ValueError):
        bisect_levels(evaluate, [0, 0], 1, 4)


@pytest.mark.parametrize("n", [11, 200, 1000])
def test_the_median_interval_of_thresholds_covers_the_median_95_percent_of_the_time(n):
    """The interval ``[v(j), v(k)]`` of ``median_interval`` holds the population median when
    between j and k − 1 of the n draws fall below it: binomial(n, 1/2), exactly."""
    values = [float(v) for v in range(n)]
    lo, hi = median_interval(values)
    j, k = int(lo) + 1, int(hi) + 1  # 1-based ranks of the interval's ends
    coverage = sum(math.comb(n, i) for i in range(j, k)) / 2**n
    assert 0.95 <= coverage < 0.99 and lo <= quantiles(values)[1] <= hi
    assert median_interval([*values, math.nan]) == (lo, hi)  # NaN (no threshold) is dropped
    assert median_interval([math.inf] * n)[1] == math.inf  # held beyond the range counts as above it
