"""The ``ppc-mujoco`` command's entry point (the console script, and ``python -m ppc_mujoco``).

This module imports only the standard library, so that it can take over SIGINT and SIGTERM
before anything heavy is imported: NumPy, numba's LLVM, MuJoCo's and Rerun's libraries take
about a second to load, and a signal in that second ends the command like any other, with
``ppc-mujoco: interrupted`` and exit code 130 (SIGTERM: 143), never a traceback. The command
line itself (``ppc_mujoco.cli``) is imported once the handlers are in place.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys

__all__ = ["entry", "out_of_memory"]

EXIT_BAD_INPUT, EXIT_RUN_FAILED, EXIT_SIGINT, EXIT_SIGTERM = 2, 3, 130, 143

_SIGNALLED: list[int] = []


def _interrupt(signum, frame):
    """SIGINT or SIGTERM outside a run (which notes them itself, ``simulation.signals``): the
    command ends as on Ctrl-C. Both are then ignored, so that a second one cannot land in the
    code that reports the first."""
    _SIGNALLED.append(signum)
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, signal.SIG_IGN)
    raise KeyboardInterrupt


def out_of_memory(exc: BaseException) -> str | None:
    """The one line for a failure of the machine's memory or address space (``MemoryError``,
    MuJoCo's ``Could not allocate memory``, a shared library that cannot be mapped), or None
    for any other exception."""
    text = " ".join(str(exc).split())
    if isinstance(exc, MemoryError):
        what = "Python could not allocate memory" + (f" ({text})" if text else "")
    elif type(exc).__name__ == "FatalError" and "alloc" in text.lower():
        what = f"MuJoCo: {text}"
    elif isinstance(exc, ImportError) and ("failed to map segment" in text or "cannot allocate memory" in text.lower()):
        what = f"a library could not be loaded ({text})"
    else:
        return None
    return (f"ppc-mujoco: error: out of memory: {what}; the memory or address space this process may use "
            "(ulimit -v, a container's limit) is too small for it")


def entry() -> None:
    """The ``ppc-mujoco`` command: ``ppc_mujoco.cli.main()``, then exit without the
    interpreter's teardown.

    The handlers are installed first, then the command line is imported (importing it is what
    loads the heavy libraries), then ``main`` runs.

    Every file has been closed and every thread joined when ``main`` returns, so tearing the
    interpreter down (numba's LLVM, Rerun's and MuJoCo's libraries) only costs time: about
    0.3 s measured after a run, a quarter of a short run's wall time."""
    # The command never renders with MuJoCo: without this, importing mujoco loads GLFW
    # (0.1 s here) for a GL context nothing uses. A value the user set is kept.
    os.environ.setdefault("MUJOCO_GL", "disable")
    try:
        for s in (signal.SIGINT, signal.SIGTERM):
            if signal.getsignal(s) is not signal.SIG_IGN:  # one the caller ignores (a job started with '&') stays ignored
                signal.signal(s, _interrupt)
        try:
            from .cli import main  # noqa: PLC0415 -- after the handlers: this import loads the heavy libraries

            code = main()
        except SystemExit as exc:  # argparse: --help, --version, a bad option
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else EXIT_BAD_INPUT)
            if exc.code is not None and not isinstance(exc.code, int):
                print(exc.code, file=sys.stderr)
    except BaseException as exc:
        # The interrupt itself, or what became of it: raised inside a C extension's import
        # (MuJoCo's), it comes out as "ImportError: initialization failed".
        line = None if isinstance(exc, KeyboardInterrupt) or _SIGNALLED else out_of_memory(exc)
        if line is not None:
            with contextlib.suppress(OSError):
                print(line, file=sys.stderr)
            code = EXIT_RUN_FAILED
        elif not (isinstance(exc, KeyboardInterrupt) or _SIGNALLED):
            raise
        else:
            with contextlib.suppress(OSError):
                print("ppc-mujoco: interrupted", file=sys.stderr)
            code = EXIT_SIGTERM if signal.SIGTERM in _SIGNALLED else EXIT_SIGINT
    for s in (signal.SIGINT, signal.SIGTERM):  # from here on, only the exit is left
        signal.signal(s, signal.SIG_IGN)
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError):
            stream.flush()
    os._exit(code)
