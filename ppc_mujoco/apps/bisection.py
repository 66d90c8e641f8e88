"""Thresholds over integer levels, many draws at once.

A study's knob takes integer levels ``j`` (whole control steps of latency, whole timesteps
of control period, steps of a geometric grid of noise, servo gain or torque limit), ordered
so that a higher level is a harsher departure from the ideal. For each draw (a start, a
seed) the threshold is the pair ``(last held, first broken)`` of adjacent levels.

``bisect_levels`` finds it for every draw together: it evaluates both ends of the bracket
for all draws in one batch, then, round after round, each unresolved draw at the middle
of its own bracket, ``mid = (lo + hi) // 2`` on integers (no rounding of a float: the
earlier studies rounded 7.5 to 8 and 6.5 to 6 and never tried 7), all draws of a round in
one batch, until ``hi − lo = 1``. A draw whose lowest level already breaks is censored
below, one whose highest level still holds censored above. Each draw needs
``2 + ceil(log2(hi − lo))`` evaluations at most, and no level is evaluated twice.

The bisection assumes that a draw which holds at a level holds at every lower one; where
that fails it still returns adjacent levels, one held and one broken, but possibly not the
lowest broken level (studies can check a draw on its whole grid).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

__all__ = ["Threshold", "bisect_levels", "BELOW", "INSIDE", "ABOVE"]

D = TypeVar("D", bound=Hashable)

#: Where a draw's threshold lies relative to the bracket ``[lo, hi]``.
BELOW, INSIDE, ABOVE = "below", "inside", "above"


@dataclass
class Threshold(Generic[D]):
    """One draw's threshold: ``held`` the last level that held and ``broken`` the first that
    broke (``held + 1 == broken`` when ``where == INSIDE``; for ``BELOW`` ``broken = lo`` and
    ``held = lo − 1``; for ``ABOVE`` ``held = hi`` and ``broken = hi + 1``), ``results`` the
    outcome of each level evaluated (``level -> whatever evaluate returned``)."""

    draw: D
    held: int
    broken: int
    where: str
    results: dict[int, Any] = field(default_factory=dict)

    @property
    def evaluations(self) -> int:
        return len(self.results)


def bisect_levels(evaluate: Callable[[list[tuple[D, int]]], list[tuple[bool, Any]]], draws: Sequence[D],
                  lo: int, hi: int) -> dict[D, Threshold[D]]:
    """Thresholds of every draw over the integer levels ``lo < hi``.

    ``evaluate(pairs)`` runs each ``(draw, level)`` of a round (one batch) and returns, in
    order, ``(held, result)`` for each; ``result`` is kept in ``Threshold.results``.
    Returns ``{draw: Threshold}`` in the order of ``draws``.
    """
    if not (isinstance(lo, int) and isinstance(hi, int)) or hi <= lo:
        raise ValueError(f"expected integer levels lo < hi, got {lo!r}, {hi!r}")
    if len(set(draws)) != len(draws):
        raise ValueError("draws must be distinct")
    found = {d: Threshold(d, lo, hi, INSIDE) for d in draws}
    held: dict[tuple[D, int], bool] = {}

    def run(pairs: list[tuple[D, int]]) -> None:
        outcomes = evaluate(pairs)
        if len(outcomes) != len(pairs):
            raise ValueError(f"evaluate returned {len(outcomes)} outcomes for {len(pairs)} runs")
        for (d, level), (ok, result) in zip(pairs, outcomes):
            held[d, level] = bool(ok)
            found[d].results[level] = result

    run([(d, level) for d in draws for level in (lo, hi)])
    bracket: dict[D, tuple[int, int]] = {}
    for d, th in found.items():
        if not held[d, lo]:
            th.held, th.broken, th.where = lo - 1, lo, BELOW
        elif held[d, hi]:
            th.held, th.broken, th.where = hi, hi + 1, ABOVE
        else:
            bracket[d] = (lo, hi)
    while True:
        middle = [(d, (a + b) // 2) for d, (a, b) in bracket.items() if b - a > 1]
        if not middle:
            break
        run(middle)
        for d, mid in middle:
            a, b = bracket[d]
            bracket[d] = (mid, b) if held[d, mid] else (a, mid)
    for d, (a, b) in bracket.items():
        found[d].held, found[d].broken = a, b
    return found
