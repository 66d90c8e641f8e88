"""Compilation of the package's numerical code with numba.

Every compiled function of the package is decorated with ``njit`` from here: numba's
``njit`` with ``cache=True`` (a second process loads the machine code instead of
compiling again), ``nogil=True`` (a compiled call releases the GIL, so the sinks can
encode in another thread and sweeps run one call per core) and NumPy's error model
(division by zero gives inf/NaN, as in NumPy, instead of raising).

The cache's location (a directory per state of the compiled sources) and its file I/O are
``ppc_mujoco.compile_cache``'s; this module only decorates.

``NUMBA_DISABLE_JIT=1`` runs every function as the plain Python it is written in (for a
debugger).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numba
from numba.core import config as numba_config

from ..compile_cache import package_cache_dir

__all__ = ["njit"]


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
    numba_config.CACHE_DIR = package_cache_dir() if cache_dir is None else cache_dir  # type: ignore[attr-defined]
    try:
        return numba.njit(cache=True, nogil=True, error_model="numpy", inline="always" if inline else "never", **options)(fn)
    finally:
        numba_config.CACHE_DIR = previous  # type: ignore[attr-defined]

