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


def version_differences(recorded: dict[str, str], other: dict[str, str] | None = None) -> list[str]:
    """``["MuJoCo 4.0.1 (recorded) against 4.2.0 (here)", ...]`` for each dependency whose
    recorded version differs from the installed one; with ``other`` (another recording's
    versions), ``["MuJoCo 4.2.0 against 4.0.1", ...]`` against those. Names absent from
    either side are not compared."""
    here = dependency_versions() if other is None else other
    tags = (" (recorded)", " (here)") if other is None else ("", "")
    return [f"{label} {recorded[name]}{tags[0]} against {here[name]}{tags[1]}"
            for name, label in DEPENDENCIES.items() if recorded.get(name) and here.get(name) and recorded[name] != here[name]]
