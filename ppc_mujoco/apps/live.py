"""Live runs paced to the wall clock: ``run --realtime [FACTOR]``.

A run steps as fast as it can (the paper's 20 s in well under a second), which is right for
files and wrong for a live view. ``Pacer`` is the run's progress callback (called in the
engine's thread after each block of steps): it sleeps until the wall clock has caught up with
the simulated time, ``FACTOR`` simulated seconds a second, so that the blocks reach the live
sinks (Rerun's ``--serve-web``/``--spawn``/``--connect``, Foxglove's ``--foxglove``) at that
pace. It never sleeps longer than one block takes at that pace, so a signal still ends the run
after the block, as without it.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Optional

__all__ = ["Pacer", "both"]


class Pacer:
    """Progress callback pacing a run at ``factor`` × real time: ``pacer(steps)`` after each
    block of ``steps`` control steps of ``period`` seconds (the block already handed to the
    sinks) sleeps until the next block is due: block k + 1 goes out ``k`` blocks' time after
    the first. The clock starts at the first call (after the first block, so that start-up
    and the first compilation do not count)."""

    def __init__(self, period: float, factor: float = 1.0, *, clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep):
        if not factor > 0:
            raise ValueError(f"realtime factor must be > 0, got {factor!r}")
        self.period, self.factor = period, factor
        self.clock, self.sleep = clock, sleep
        self.start: Optional[float] = None
        self.steps = 0

    def __call__(self, steps: int) -> None:
        now = self.clock()
        if self.start is None:
            self.start = now
        self.steps += steps
        due = self.start + self.steps * self.period / self.factor
        if due > now:
            self.sleep(due - now)


def both(*calls: Optional[Callable[[int], None]]) -> Optional[Callable[[int], None]]:
    """One progress callback calling each of ``calls`` that is not None (None if none is)."""
    present = [c for c in calls if c is not None]
    if not present:
        return None

    def call(steps: int) -> None:
        for c in present:
            c(steps)

    return call
