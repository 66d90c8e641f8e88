"""ppc-mujoco: kinematic (joint-velocity) controllers with a physics engine in the loop.

The Python API (``ppc_mujoco.api``; the command line is ``ppc-mujoco``):

* ``run(scenario, overrides=..., engine=..., out=...) -> Result``: a scenario (a file, or a
  shipped one by name: ``"paper"``) run once; ``Result`` holds one array per step field
  (``res.t``, ``res.e_true``, ...), the events, the metrics, ``to_pandas()`` / ``to_polars()``.
* ``sweep(sweep_file, out=...) -> SweepRows``: many variations on the batched engine.
* ``load_scenario(scenario, overrides=..., engine=...) -> Scenario``: validated, not run.
* ``read_recording(path) -> Recording``: an MCAP recording back as columns.

Note: ``ppc_mujoco.run`` is the function; the engine's subpackage is imported by its full
name (``import ppc_mujoco.run.engine`` or ``from ppc_mujoco.run.engine import simulate``).
"""

from .api import Result, SweepRows, load_scenario, read_recording, run, sweep
from .errors import ModelError, PpcError, RecordingError, ScenarioError, ViewerError
from .run.results import Event, Metrics
from .sinks.mcap import Recording
from .spec.scenario import Scenario
from .version import __version__

__all__ = [
    "run", "sweep", "load_scenario", "read_recording", "Result", "SweepRows", "Scenario", "Recording", "Event",
    "Metrics", "PpcError", "ScenarioError", "ModelError", "RecordingError", "ViewerError", "__version__",
]
