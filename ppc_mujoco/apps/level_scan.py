"""First failures over integer levels, by scanning every level, many draws at once.

A study's knob takes integer levels ``j`` (whole control steps of latency, whole timesteps
of control period, steps of a geometric grid of noise, servo gain or torque limit), ordered
so that a higher level is a harsher departure from the ideal. Breaking is **not monotone**
in the level: a draw that breaks at 33 ms of control period can hold again at 34 ms (the
control period study, draw 0). A bisection, which assumes that a draw holding at a level
holds at every lower one, returns *a* pair of adjacent held and broken levels, not the
lowest broken one, and biases every threshold upward (it did, before this module).

``scan_levels`` evaluates every level from ``lo`` upward, all draws of a level in one
batch, so no break between two holds can be skipped. A draw's **first failure** is the
smallest level that breaks; every level below it held, by construction. A draw stops at its
first failure (the levels above it cost nothing) unless it is one of ``whole_grid``, which
run every level up to ``hi``: those give the curve P(break | level) and whether a draw
holds again above its first failure (``Scan.held_above``).
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Hashable, Sequence
from dataclasses import dataclass, field
from typing import Any, Generic, Optional, TypeVar

__all__ = ["Scan", "scan_levels", "BELOW", "INSIDE", "ABOVE", "HELD", "BROKE"]

D = TypeVar("D", bound=Hashable)

#: Where a draw's first failure lies relative to the levels ``[lo, hi]``: at ``lo`` (below:
#: no level held), inside (above ``lo``), or none (above: every level held).
BELOW, INSIDE, ABOVE = "below", "inside", "above"
#: The letters of ``Scan.outcomes``: a level held, a level broke.
HELD, BROKE = "h", "b"


@dataclass
class Scan(Generic[D]):
    """One draw's scan: ``held[level]`` for every level evaluated (from ``lo`` up, without a
    gap), ``results[level]`` what ``evaluate`` returned for it."""

    draw: D
    lo: int
    hi: int
    held: dict[int, bool] = field(default_factory=dict)
    results: dict[int, Any] = field(default_factory=dict)

    @property
    def first_failure(self) -> Optional[int]:
        """The smallest level that broke; None if every level evaluated held."""
        return next((level for level in sorted(self.held) if not self.held[level]), None)

    @property
    def where(self) -> str:
        first = self.first_failure
        return ABOVE if first is None else BELOW if first == self.lo else INSIDE

    @property
    def broken(self) -> int:
        """The first failure (``hi + 1`` when every level held)."""
        first = self.first_failure
        return self.hi + 1 if first is None else first

    @property
    def last_held(self) -> int:
        """The level below the first failure (every level up to it held; ``lo − 1`` if none)."""
        return self.broken - 1

    @property
    def whole_grid(self) -> bool:
        """Every level ``lo..hi`` evaluated."""
        return len(self.held) == self.hi - self.lo + 1

    @property
    def held_above(self) -> Optional[int]:
        """How many levels above the first failure held again (None unless the whole grid was
        scanned; 0 for a draw that never broke)."""
        if not self.whole_grid:
            return None
        first = self.first_failure
        return 0 if first is None else sum(ok for level, ok in self.held.items() if level > first)

    @property
    def outcomes(self) -> str:
        """The levels from ``lo`` up, one letter each (``HELD``, ``BROKE``)."""
        return "".join(HELD if self.held[level] else BROKE for level in sorted(self.held))

    @property
    def evaluations(self) -> int:
        return len(self.held)


def scan_levels(evaluate: Callable[[list[tuple[D, int]]], list[tuple[bool, Any]]], draws: Sequence[D],
                lo: int, hi: int, *, whole_grid: Collection[D] = ()) -> dict[D, Scan[D]]:
    """Scan every draw over the integer levels ``lo <= hi``, from ``lo`` up.

    ``evaluate(pairs)`` runs each ``(draw, level)`` of a round (one batch: one level, every
    draw still scanning) and returns, in order, ``(held, result)`` for each. A draw stops
    after its first broken level unless it is in ``whole_grid``. Returns ``{draw: Scan}`` in
    the order of ``draws``.
    """
    if not (isinstance(lo, int) and isinstance(hi, int)) or hi < lo:
        raise ValueError(f"expected integer levels lo <= hi, got {lo!r}, {hi!r}")
    if len(set(draws)) != len(draws):
        raise ValueError("draws must be distinct")
    found = {d: Scan(d, lo, hi) for d in draws}
    everything = set(whole_grid)
    for level in range(lo, hi + 1):
        pairs = [(d, level) for d, s in found.items() if d in everything or s.first_failure is None]
        if not pairs:
            break
        outcomes = evaluate(pairs)
        if len(outcomes) != len(pairs):
            raise ValueError(f"evaluate returned {len(outcomes)} outcomes for {len(pairs)} runs")
        for (d, lv), (ok, result) in zip(pairs, outcomes):
            found[d].held[lv] = bool(ok)
            found[d].results[lv] = result
    return found
