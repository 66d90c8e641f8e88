"""Compilation of the package's numerical code with numba.

Every compiled function of the package is decorated with ``njit`` from here: numba's
``njit`` with ``cache=True`` (a second process loads the machine code instead of
compiling again), ``nogil=True`` (a compiled call releases the GIL, so the sinks can
encode in another thread and sweeps run one call per core) and NumPy's error model
(division by zero gives inf/NaN, as in NumPy, instead of raising).

numba invalidates a cached function when *its own* file changes, not when a function it
calls in another file does; a cache directory of its own for each state of the sources
makes every edit of the compiled code take effect: the directory is named by a digest of
the compiled layers' source files (``maths/``, ``kernels/``, ``simulation/``) and numba's
version. It lives under ``$PPC_MUJOCO_CACHE_DIR``, else ``$XDG_CACHE_HOME/ppc-mujoco``,
else ``~/.cache/ppc-mujoco``; ``compiled_cache_dir(extra)`` gives the directory for code
that also depends on other files (a third-party controller's module).

``NUMBA_DISABLE_JIT=1`` runs every function as the plain Python it is written in (for a
debugger).
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numba
from numba.core import config as numba_config

__all__ = ["njit", "compiled_cache_dir", "source_digest"]

#: The package's folders whose modules hold compiled code (their sources key the cache).
COMPILED_FOLDERS = ("maths", "kernels", "simulation")

_PACKAGE = Path(__file__).resolve().parent.parent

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


_CACHE_DIR = compiled_cache_dir()


def njit(fn: Callable[..., Any] | None = None, *, inline: bool = False, allocates: bool = False,
         cache_dir: str | None = None) -> Any:
    """``numba.njit(cache=True, nogil=True, error_model="numpy")``, cached in the
    package's cache directory (or ``cache_dir``). numba picks a function's cache location
    when it is decorated, so the setting is made for the decoration only and numba's own
    default is left alone for other code in the process.

    Compiled code here works on arrays it is given and allocates nothing, so numba's
    reference counting of arrays is switched off (``_nrt=False``): with it, every array
    passed, viewed or taken from a named tuple in the step's code is counted up and down
    with atomic operations, which measured 3-4 µs per control step, twice MuJoCo's step.
    ``allocates=True`` keeps it for the few functions that create arrays (scratch, results
    for Python callers). ``inline=True`` inlines the function into its compiled callers.
    """
    if fn is None:
        return lambda f: njit(f, inline=inline, allocates=allocates, cache_dir=cache_dir)
    # ``_nrt`` is numba's target option for reference counting; it is not in njit's typed signature.
    options: dict[str, Any] = {"_nrt": allocates}
    # numba's config module sets its settings from the environment at import: mypy cannot see them.
    previous = numba_config.CACHE_DIR  # type: ignore[attr-defined]
    numba_config.CACHE_DIR = _CACHE_DIR if cache_dir is None else cache_dir  # type: ignore[attr-defined]
    try:
        return numba.njit(cache=True, nogil=True, error_model="numpy", inline="always" if inline else "never", **options)(fn)
    finally:
        numba_config.CACHE_DIR = previous  # type: ignore[attr-defined]

