"""The package's version, and the versions of what decides a run's bits (a module of its
own, at the bottom of the layers, so that any module may name them without importing the
package's root, which imports the Python API)."""

from __future__ import annotations

import functools
from importlib import metadata

__version__ = "0.1.0"

#: The dependencies whose versions decide the bits of a run: MuJoCo steps it, numba compiles
#: the loop (and LLVM with it), NumPy draws the noise and evaluates the paths.
DEPENDENCIES = {"mujoco": "MuJoCo", "numba": "numba", "numpy": "NumPy"}


@functools.lru_cache(maxsize=1)
def dependency_versions() -> dict[str, str]:
    """``{"mujoco": "4.2.0", "numba": ..., "numpy": ...}`` as installed (read from the
    packages' metadata: nothing is imported)."""
    out = {}
    for name in DEPENDENCIES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "unknown"
    return out


def version_differences(recorded: dict[str, str]) -> list[str]:
    """``["MuJoCo 4.0.1 (recorded) against 4.2.0 (here)", ...]`` for each dependency whose
    recorded version (``recorded[name]``; names absent from it are not compared) differs from
    the installed one."""
    here = dependency_versions()
    return [f"{label} {recorded[name]} (recorded) against {here[name]} (here)"
            for name, label in DEPENDENCIES.items() if recorded.get(name) and recorded[name] != here[name]]
