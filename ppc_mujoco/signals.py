"""Keeping recordings whole when a run is interrupted.

A run is stopped by SIGINT (``KeyboardInterrupt``) or SIGTERM (which the CLI turns into
one). Python raises it between any two bytecodes, so one arriving while a sink is
writing a block would leave that block half-written, and the engine would write it
again when it finalises. ``deferred_signals()`` holds SIGINT and SIGTERM while a sink
call runs and delivers them, to whatever handler was installed before, as soon as the
call is done.
"""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager
from typing import Iterator

__all__ = ["deferred_signals", "HELD_SIGNALS"]

HELD_SIGNALS = (signal.SIGINT, signal.SIGTERM)


@contextmanager
def deferred_signals(*, deliver: bool = True) -> Iterator[list[int]]:
    """Hold SIGINT and SIGTERM for the duration of the block.

    Yields the list of signal numbers that arrived meanwhile. On exit the previous
    handlers are restored and, if ``deliver``, the first held signal is raised again so
    that its handler runs right after the block (``KeyboardInterrupt`` for SIGINT).
    With ``deliver=False`` held signals are dropped (used while finalising, when the
    run is ending anyway). Outside the main thread (where Python cannot set handlers)
    this does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield []
        return
    held: list[int] = []

    def hold(signum, frame):
        held.append(signum)

    previous = {s: signal.signal(s, hold) for s in HELD_SIGNALS}
    try:
        yield held
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler if handler is not None else signal.SIG_DFL)
        if held and deliver:
            signal.raise_signal(held[0])
