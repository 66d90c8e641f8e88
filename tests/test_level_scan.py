"""First failures by scanning every level, every draw at once (``apps.level_scan``): the
smallest broken level even where a draw holds again above it (which a bisection misses),
censoring at both ends, every level of a round in one batch, a draw stopping at its first
failure unless it is scanned on the whole grid; and the statistics of the thresholds."""

from __future__ import annotations

import math

import pytest

from ppc_mujoco.apps.level_scan import ABOVE, BELOW, INSIDE, scan_levels
from ppc_mujoco.apps.study_data import break_curve, median_interval, quantiles


def recording(broken_at):
    """An ``evaluate`` that breaks at the levels ``broken_at[d]`` of each draw, counting its calls."""
    calls: list[list[tuple[int, int]]] = []

    def evaluate(pairs):
        calls.append(list(pairs))
        return [(level not in broken_at[d], f"run {d}@{level}") for d, level in pairs]

    return evaluate, calls


def bisected(broken: set[int], lo: int, hi: int) -> int:
    """The first broken level of the integer bisection the studies used before (both ends,
    then the middle of the bracket): the level a bisection reports as the threshold."""
    if lo in broken:
        return lo
    if hi not in broken:
        return hi + 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if mid in broken else (mid, hi)
    return hi


def test_a_break_below_a_hold_is_the_first_failure_which_bisection_misses():
    """Draw 0 of the control period study (kinematic engine): it breaks at 33 ms, holds again
    at 34, 35, 37 and 39-41 ms, and breaks from 42 ms on; the bisection over 1..64 ms tried
    1, 64, 32, 48, 40, 44, 42, 41 and reported 42."""
    broken = {33, 36, 38, *range(42, 65)}
    assert bisected(broken, 1, 64) == 42
    evaluate, _ = recording({0: broken})
    scan = scan_levels(evaluate, [0], 1, 64, whole_grid=[0])[0]
    assert (scan.where, scan.broken, scan.last_held) == (INSIDE, 33, 32)
    assert scan.held_above == 6 and scan.whole_grid and scan.evaluations == 64
    assert scan.outcomes == "h" * 32 + "bhhbhbhhh" + "b" * 23


@pytest.mark.parametrize("lo,hi", [(1, 1), (1, 2), (1, 64), (0, 40), (3, 17)])
def test_every_first_failure_is_found_and_a_draw_stops_there(lo, hi):
    firsts = dict(enumerate(range(lo - 2, hi + 3)))  # below, inside and above the levels
    broken_at = {d: {max(t, lo), *range(max(t, lo) + 2, hi + 1)} for d, t in firsts.items()}  # holds again just above it
    evaluate, calls = recording(broken_at)
    found = scan_levels(evaluate, list(firsts), lo, hi)
    assert list(found) == list(firsts)
    for d, t in firsts.items():
        s = found[d]
        if t <= lo:
            assert (s.where, s.broken, s.last_held) == (BELOW, lo, lo - 1)
        elif t > hi:
            assert (s.where, s.broken, s.last_held, s.held_above) == (ABOVE, hi + 1, hi, 0)
        else:
            assert (s.where, s.broken, s.last_held) == (INSIDE, t, t - 1)
        # from lo up without a gap, to the first failure and not beyond
        assert sorted(s.held) == list(range(lo, min(max(t, lo), hi) + 1))
        assert s.results[lo] == f"run {d}@{lo}"
        if t <= hi and s.evaluations < hi - lo + 1:
            assert s.held_above is None  # not scanned above its first failure: unknown
    for level, call in enumerate(calls, start=lo):  # one round a level, every draw of it in one batch
        assert {lv for _, lv in call} == {level} and len({d for d, _ in call}) == len(call)


def test_whole_grid_draws_run_every_level_and_give_the_break_curve():
    broken_at = {0: {3, 6, 7, 8}, 1: {5, 6, 7, 8}, 2: {2}}
    evaluate, _ = recording(broken_at)
    found = scan_levels(evaluate, [0, 1, 2], 1, 8, whole_grid=[0, 1])
    assert [found[d].evaluations for d in (0, 1, 2)] == [8, 8, 2]
    assert (found[0].held_above, found[1].held_above, found[2].held_above) == (2, 0, None)
    rows = [{"outcomes": found[d].outcomes, "held_above": math.nan if found[d].held_above is None else found[d].held_above}
            for d in (0, 1, 2)]
    curve = break_curve(rows, 1)  # draw 2 (stopped at its first failure) is not in the curve
    assert [(j, b, n) for j, b, n, _ in curve] == [(1, 0, 2), (2, 0, 2), (3, 1, 2), (4, 0, 2), (5, 1, 2), (6, 2, 2),
                                                  (7, 2, 2), (8, 2, 2)]
    assert curve[0][3][0] == 0.0 and 0.0 < curve[2][3][0] < 0.5 < curve[2][3][1] < 1.0


def test_bad_levels_and_draws_are_refused():
    evaluate, _ = recording({0: {3}})
    for lo, hi in ((4, 2), (1.0, 4)):
        with pytest.raises(ValueError):
            scan_levels(evaluate, [0], lo, hi)
    with pytest.raises(ValueError):
        scan_levels(evaluate, [0, 0], 1, 4)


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
