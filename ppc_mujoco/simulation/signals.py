"""Ending a run cleanly on SIGINT (Ctrl-C) or SIGTERM.

While a run goes, ``interruptions()`` replaces the handlers of both signals by one that
only notes the signal; the engine looks at the note between blocks of steps, so a signal
never lands inside a sink's write or between a block's steps and its recording: the run
ends after the block it arrived in, every step of it recorded, with an ``interrupted``
event. Outside the main thread (where Python cannot set handlers) signals are left alone.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, Optional

__all__ = ["Interruption", "interruptions", "HELD_SIGNALS"]

HELD_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interruption:
    """The first SIGINT or SIGTERM received (``signum``), or None."""

    def __init__(self) -> None:
        self.signum: Optional[int] = None

    def __bool__(self) -> bool:
        return self.signum is not None

    def note(self, signum: int, frame: Any = None) -> None:
        if self.signum is None:
            self.signum = signum


@contextmanager
def interruptions() -> Iterator[Interruption]:
    """Note SIGINT and SIGTERM instead of acting on them, for the duration of the block."""
    flag = Interruption()
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return
    previous = {s: signal.signal(s, flag.note) for s in HELD_SIGNALS}
    try:
        yield flag
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler if handler is not None else signal.SIG_DFL)
