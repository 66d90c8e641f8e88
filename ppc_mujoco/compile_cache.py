"""Where numba's compiled code of the package is cached: the one place of the cache's file I/O.

numba invalidates a cached function when *its own* file changes, not when a function it
calls in another file does; a cache directory of its own for each state of the sources
makes every edit of the compiled code take effect: the directory is named by a digest of
the compiled layers' source files (``maths/``, ``kernels/``, ``simulation/``) and numba's
version. It lives under ``$PPC_MUJOCO_CACHE_DIR``, else ``$XDG_CACHE_HOME/ppc-mujoco``,
else ``~/.cache/ppc-mujoco``; ``compiled_cache_dir(extra)`` gives the directory for code
that also depends on other files (a third-party controller's module).

numba's cache has no lock: two processes that need the same compiled code at once (two runs
started together on an empty cache, the workers of a sweep or of the test suite) would both
compile it. ``compile_lock`` makes the second wait for the first and then load its result.

This module sits below every layer (with ``errors``, ``reals``, ``version`` and
``reading``) so that ``maths.jit`` can decorate with it while ``maths`` itself reads and
writes no file.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Optional

import filelock
import numba

__all__ = ["COMPILED_FOLDERS", "source_digest", "compiled_cache_dir", "package_cache_dir", "compile_lock"]

#: The package's folders whose modules hold compiled code (their sources key the cache).
COMPILED_FOLDERS = ("maths", "kernels", "simulation")

_PACKAGE = Path(__file__).resolve().parent


def source_digest(extra: Iterable[str | Path] = ()) -> str:
    """sha256 (16 hex digits) of numba's version and the compiled sources (plus ``extra`` files)."""
    h = hashlib.sha256(numba.__version__.encode())
    files = [f for folder in COMPILED_FOLDERS for f in sorted((_PACKAGE / folder).rglob("*.py"))]
    for f in [*files, *(Path(p) for p in extra)]:
        h.update(str(f.name).encode())
        try:
            h.update(f.read_bytes())
        except OSError:
            h.update(b"<unreadable>")
    return h.hexdigest()[:16]


def _cache_root() -> Path:
    explicit = os.environ.get("PPC_MUJOCO_CACHE_DIR")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "ppc-mujoco"


def compiled_cache_dir(extra: Iterable[str | Path] = ()) -> str:
    """The cache directory for code built from the package's sources and ``extra`` files,
    created if needed; ``""`` (numba's default, next to the sources) if it cannot be."""
    path = _cache_root() / f"numba-{source_digest(extra)}"
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return ""
    return str(path) if os.access(path, os.W_OK) else ""


@functools.cache
def package_cache_dir() -> str:
    """``compiled_cache_dir()`` of the package's own sources, found once per process (at the
    first decoration of a compiled function)."""
    return compiled_cache_dir()


@contextlib.contextmanager
def compile_lock(cache_dir: str, key: str,
                 waiting: Optional[Callable[[], contextlib.AbstractContextManager]] = None) -> Iterator[None]:
    """Hold, for the block, the lock of one compilation (``key``: what is compiled, e.g. a
    function and its argument types) in ``cache_dir``: a process that enters it while another
    holds it waits (inside ``waiting()``, to say so) until that one has compiled and cached
    the code, then loads it from the cache instead of compiling it too. The lock is the
    operating system's (``filelock``): a process that dies while holding it releases it.
    No lock without a cache directory (``""``: numba's default place)."""
    if not cache_dir:
        yield
        return
    name = hashlib.sha256(key.encode()).hexdigest()[:16]
    lock = filelock.FileLock(Path(cache_dir) / f"compiling-{name}.lock")
    held = True
    try:
        try:
            lock.acquire(timeout=0)
        except filelock.Timeout:  # another process compiles it
            with waiting() if waiting is not None else contextlib.nullcontext():
                lock.acquire()
    except OSError:  # a cache directory that cannot hold the lock file: compile without it
        held = False
    try:
        yield
    finally:
        if held:
            lock.release()
