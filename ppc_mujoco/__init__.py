"""ppc-mujoco: kinematic (joint-velocity) controllers with a physics engine in the loop.

The Python API (``ppc_mujoco.api``; the command line is ``ppc-mujoco``):

* ``run(scenario, overrides=..., engine=..., out=...) -> Result``: a scenario (a file, or a
  shipped one by name: ``"paper"``) run once; ``Result`` holds one array per step field
  (``res.t``, ``res.e_true``, ...), the events, the metrics, ``to_pandas()`` / ``to_polars()``.
* ``sweep(sweep_file, out=...) -> SweepRows``: many variations on the batched engine.
* ``load_scenario(scenario, overrides=..., engine=...) -> Scenario``: validated, not run.
* ``read_recording(path) -> Recording``: an MCAP recording back as columns.

The names are loaded on first use (PEP 562), so that ``import ppc_mujoco`` (and the command
line's entry point, ``ppc_mujoco.entry``) imports nothing heavy: NumPy, numba, MuJoCo and
Rerun come with the first name that needs them.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from .errors import ModelError, PpcError, RecordingError, ScenarioError, ViewerError
from .version import __version__

if TYPE_CHECKING:
    from .api import Result, SweepRows, load_scenario, read_recording, run, sweep
    from .simulation.results import Event, Metrics
    from .sinks.mcap import Recording
    from .spec.scenario import Scenario

#: Each lazily loaded name, and the module (relative to this package) that defines it.
_LAZY = {
    "run": "api", "sweep": "api", "load_scenario": "api", "read_recording": "api", "Result": "api", "SweepRows": "api",
    "Event": "simulation.results", "Metrics": "simulation.results", "Recording": "sinks.mcap", "Scenario": "spec.scenario",
}

__all__ = [
    "run", "sweep", "load_scenario", "read_recording", "Result", "SweepRows", "Scenario", "Recording", "Event",
    "Metrics", "PpcError", "ScenarioError", "ModelError", "RecordingError", "ViewerError", "__version__",
]


def __getattr__(name: str) -> Any:
    """The API's names, imported from their module on first use."""
    try:
        module = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})
