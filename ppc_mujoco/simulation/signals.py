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
    """The first SIGINT or SIGTERM received (``signum``), or None; ``previous``: the handlers
    that ``interruptions`` replaced (by signal)."""

    def __init__(self) -> None:
        self.signum: Optional[int] = None
        self.previous: dict[int, Any] = {}

    def __bool__(self) -> bool:
        return self.signum is not None

    def note(self, signum: int, frame: Any = None) -> None:
        if self.signum is None:
            self.signum = signum

    @contextmanager
    def acting(self) -> Iterator[None]:
        """For the block, the signals act as they did before ``interruptions`` (Ctrl-C raises
        ``KeyboardInterrupt``): for work that holds no step and no file, such as compiling the
        loop, which a noted signal could only end once it is done. A signal noted before the
        block acts at once."""
        if not self.previous:
            yield
            return
        for s, handler in self.previous.items():
            signal.signal(s, handler if handler is not None else signal.SIG_DFL)
        try:
            if self.signum is not None:
                signal.raise_signal(self.signum)
            yield
        finally:
            for s in self.previous:
                signal.signal(s, self.note)


@contextmanager
def interruptions() -> Iterator[Interruption]:
    """Note SIGINT and SIGTERM instead of acting on them, for the duration of the block
    (a signal the process ignores stays ignored)."""
    flag = Interruption()
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return
    flag.previous = {s: signal.signal(s, flag.note) for s in HELD_SIGNALS if signal.getsignal(s) is not signal.SIG_IGN}
    try:
        yield flag
    finally:
        for s, handler in flag.previous.items():
            signal.signal(s, handler if handler is not None else signal.SIG_DFL)
