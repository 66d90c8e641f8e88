"""What a user is told while the control loop compiles (the first run after an install or an
edit of the compiled sources: tens of seconds, against about a second for a later run that
loads the machine code from the cache).

``compile_notice(stream, bar)`` gives the ``compiling`` callable of ``simulation.engine``:
one line on ``stream`` when compiling starts and, on a terminal, a line that counts the
seconds (the run's progress bar itself, if it has one, says "compiling" meanwhile and starts
its clock afresh when the steps begin).
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any, Optional, TextIO

__all__ = ["COMPILE_ESTIMATE", "compile_notice", "compile_line"]

#: What the first compilation of the loop takes, as measured with ``python -m benchmarks.run
#: startup`` (30 s on a quiet 2-core machine, 40-80 s under load).
COMPILE_ESTIMATE = "about 30 s, longer on a busy machine"


def compile_line(expected: bool) -> str:
    """The one line said when the loop starts compiling."""
    if expected:
        return (f"ppc-mujoco: compiling the control loop once for this kind of scenario ({COMPILE_ESTIMATE}); "
                "later runs load it from the cache in under a second")
    return (f"ppc-mujoco: the cached control loop does not fit this machine or these versions: compiling it again "
            f"({COMPILE_ESTIMATE})")


def compile_notice(stream: Optional[TextIO] = None, bar: Any = None) -> Callable[[bool], contextlib.AbstractContextManager]:
    """The ``compiling`` callable: say ``compile_line`` on ``stream`` (stderr by default); on a
    terminal, count the seconds (in ``bar``, a tqdm bar, if given)."""

    @contextlib.contextmanager
    def compiling(expected: bool) -> Iterator[None]:
        out = stream if stream is not None else sys.stderr
        tty = bool(getattr(out, "isatty", lambda: False)())
        start = time.perf_counter()
        done = threading.Event()
        if bar is not None:
            description = bar.desc
            bar.write(compile_line(expected), file=out)
            bar.set_description_str("compiling the loop", refresh=True)
        else:
            print(compile_line(expected), file=out, flush=True)

        def tick() -> None:
            while not done.wait(1.0):
                seconds = time.perf_counter() - start
                if bar is not None:
                    bar.set_description_str(f"compiling the loop ({seconds:.0f} s)", refresh=True)
                else:
                    print(f"\r  compiling: {seconds:.0f} s", end="", file=out, flush=True)

        ticker = threading.Thread(target=tick, name="ppc-mujoco compile clock", daemon=True) if tty or bar is not None else None
        if ticker is not None:
            ticker.start()
        try:
            yield
        finally:
            done.set()
            if ticker is not None:
                ticker.join()
            seconds = time.perf_counter() - start
            if bar is not None:
                bar.set_description_str(description, refresh=False)
                bar.reset()  # its clock starts with the steps
            elif tty:
                print(f"\r  compiled in {seconds:.1f} s", file=out, flush=True)

    return compiling
