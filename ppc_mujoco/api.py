"""The Python API: what ``ppc-mujoco run`` and ``sweep`` do, as functions that return arrays.

    import ppc_mujoco as ppc

    res = ppc.run("paper")                                   # a shipped scenario, by name
    res = ppc.run("scenarios/paper.yaml", overrides={"controller.k": [2, 2]}, engine="kinematic")
    res.e_true.shape            # (20000, 2): one row per control step, as in the MCAP file
    res.metrics.max_ratio       # max_t e_i / bound_i per axis; res.events; res.status
    df = res.to_pandas()        # one column per component: t, q_shoulder, e_x, phi_hat_L1, ...

    rows = ppc.sweep("phi_hat0", overrides={"n": 50})       # a shipped sweep (or a file)
    rec = ppc.read_recording("recordings/paper.mcap")        # an MCAP file back as columns

A run is the engine's ``simulate`` (the one compiled loop of every run, sweep and study);
with ``out=DIR`` it also writes ``DIR/NAME.mcap`` and ``DIR/NAME.rrd`` as ``ppc-mujoco run``
does. Nothing is written unless ``out`` is given.
"""

from __future__ import annotations

import copy
import signal
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Optional

import numpy as np
import yaml

from .apps.notices import compile_notice
from .apps.sweep import Sweep, SweepResult, load_sweep, run_sweep
from .errors import ScenarioError
from .reading import read_text
from .simulation.engine import simulate
from .simulation.prepare import ResolvedScenario
from .simulation.record import STEP_FIELDS, STEP_NAMES
from .simulation.results import Event, Metrics, RunResult
from .sinks.mcap import read_recording
from .sinks.outputs import run_sinks
from .spec import shipped
from .spec.scenario import Scenario, ScenarioKeys, parse_scenario
from .spec.scenario import load_scenario as _load_file
from .spec.validation import parse_yaml
from .spec.variants import blame_overrides, set_key

__all__ = ["run", "sweep", "load_scenario", "read_recording", "Result", "SweepRows", "columns_frame"]

_AXES = "xyz"


def load_scenario(scenario: str | Path | Scenario | ResolvedScenario, overrides: Optional[Mapping[str, Any]] = None, *,
                  engine: Optional[str] = None) -> Scenario:
    """A validated scenario: a file path, the name of a shipped one (``paper``, ``funnel``, ...;
    ``./scenarios/NAME.yaml`` first), a ``Scenario`` (returned as it is without overrides), or
    a run's ``Result.scenario`` (the scenario it was resolved from).

    ``overrides``: dotted keys of the scenario file and their new values
    (``{"controller.k": [2, 2], "duration": 5.0, "physics.kv": [400, 120]}``; ``None`` removes a
    key), validated like the file: a bad override is reported as the override's, e.g.
    ``paper.yaml, overrides: controller.Gama: unknown key; ... (the override 'controller.Gama' ...)``. ``engine``: ``mujoco`` or
    ``kinematic`` instead of the file's.
    """
    if isinstance(scenario, ResolvedScenario):
        scenario = _asked(scenario)
    if isinstance(scenario, Scenario):
        base = scenario
        if overrides:
            text = base.source_text
            path = base.source_path or Path("<scenario>")
            base = _with_overrides(parse_yaml(text, path=path) if text else {}, overrides, path)
            if "engine" not in overrides:  # the engine chosen in memory (with_engine) is not the text's
                base = base.with_engine(scenario.engine)
    else:
        path = shipped.find(scenario)
        base = _load_file(path) if not overrides else _with_overrides(_document(path), overrides, path)
    return base.with_engine(engine) if engine else base


def _asked(resolved: ResolvedScenario) -> Scenario:
    """The scenario ``resolved`` was resolved from (``Result.scenario`` given back to ``run``):
    its text read again for what the model fills in (timestep, q0, ``start + offset``
    points, sensing), every other key as ``resolved`` has it (engine, outputs, ...)."""
    path = resolved.source_path or Path("<scenario>")
    if not resolved.source_text:
        raise ScenarioError("a resolved scenario without its text cannot be run again: give its file", path=str(path))
    asked = parse_scenario(parse_yaml(resolved.source_text, path=path), path=path, text=resolved.source_text)
    return replace(asked, **resolved.key_values())


def _document(path: Path) -> dict:
    try:
        data = parse_yaml(read_text(path), path=path)
    except FileNotFoundError:
        raise ScenarioError("no such file", path=str(path)) from None
    except OSError as exc:
        raise ScenarioError(f"cannot read: {exc.strerror or exc}", path=str(path)) from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"cannot read: not UTF-8 text ({exc.reason} at byte {exc.start})", path=str(path)) from None
    if not isinstance(data, dict):
        raise ScenarioError("a scenario must be a mapping of keys", path=str(path))
    return data


def _with_overrides(doc: dict, overrides: Mapping[str, Any], path: Path) -> Scenario:
    doc = copy.deepcopy(doc)
    for key, value in overrides.items():
        set_key(doc, key, value)
    text = yaml.safe_dump(doc, sort_keys=False)
    try:
        return parse_scenario(yaml.safe_load(text), path=path, text=text)
    except ScenarioError as exc:
        raise blame_overrides(exc, overrides, path) from None


def _component_names(field: str, size: str, scenario: ScenarioKeys, param_names: Sequence[str], width: int) -> list[str]:
    if size == "1":
        return [field]
    labels: Sequence[str]
    if size == "n":
        labels = scenario.joints
    elif size == "m":
        labels = [_AXES[a] for a in scenario.task_axes]
    else:
        labels = param_names
    if len(labels) != width:
        labels = [str(i + 1) for i in range(width)]
    return [f"{field}_{label}" for label in labels]


def columns_frame(steps: Mapping[str, np.ndarray], names: Mapping[str, list[str]]) -> dict[str, np.ndarray]:
    """Flat ``{column: (N,)}`` from step fields ``(N,)`` / ``(N, w)`` and each field's component names."""
    out: dict[str, np.ndarray] = {}
    for field, values in steps.items():
        cols = names.get(field) or ([field] if values.ndim == 1 else [f"{field}_{i + 1}" for i in range(values.shape[1])])
        if values.ndim == 1:
            out[cols[0]] = values
        else:
            for i, col in enumerate(cols):
                out[col] = values[:, i]
    return out


@dataclass(frozen=True)
class Result:
    """A run, as arrays.

    Every field of the step record (``ppc_mujoco.simulation.record.STEP_FIELDS``, the MCAP contract) is
    an attribute, one row per control step: ``t (N,)`` [s], ``q, qdot, u, tau_servo, tau_acting, q_true (N, n)``,
    ``x, x_d, xdot_d, e, delta, kappa, x_true, e_true (N, m)``, ``phi_hat (N, p)``,
    ``lyapunov (N,)``; ``steps`` holds them by name.

    Attributes:
      scenario: what was run (the ``ResolvedScenario``: the model's timestep, start, ...
        filled in); status: ``completed``, ``stopped`` or ``interrupted``;
        message: why it ended; events: what happened (bound crossed, ...), in order;
        metrics: the run's figures (``Metrics``: max |e|, margins, effort, ...);
        files: the MCAP and ``.rrd`` written (with ``out``); run: the engine's ``RunResult``.
    """

    scenario: ResolvedScenario
    status: str
    message: str
    events: tuple[Event, ...]
    metrics: Metrics
    steps: Mapping[str, np.ndarray]
    files: tuple[Path, ...]
    run: RunResult

    def __getattr__(self, name: str) -> np.ndarray:
        steps = self.__dict__.get("steps", {})
        if name in steps:
            return steps[name]
        raise AttributeError(f"Result has no attribute {name!r} (step fields: {', '.join(STEP_NAMES)})")

    @property
    def success(self) -> bool:
        """The run completed every step the scenario asked for."""
        return self.status == "completed"

    @property
    def param_names(self) -> tuple[str, ...]:
        return tuple(self.run.setup.param_names)

    @property
    def phi_true(self) -> np.ndarray:
        """``(p,)`` the true values of the estimated parameters (from the model) [m]."""
        return np.asarray(self.run.setup.phi_true, dtype=float)

    def column_names(self) -> dict[str, list[str]]:
        """Per step field, its columns in ``to_pandas``/``to_polars``: ``q_shoulder``, ``e_x``, ``phi_hat_L1``."""
        sizes = {f.name: f.size for f in STEP_FIELDS}
        return {f: _component_names(f, sizes[f], self.scenario, self.param_names, 1 if v.ndim == 1 else v.shape[1])
                for f, v in self.steps.items()}

    def columns(self) -> dict[str, np.ndarray]:
        """One ``(N,)`` array per component, named as in ``column_names``."""
        return columns_frame(self.steps, self.column_names())

    def to_pandas(self):
        """The steps as a ``pandas.DataFrame`` (one row per control step, indexed by ``t``)."""
        import pandas as pd  # noqa: PLC0415 (optional: pandas is not a dependency of the package)

        return pd.DataFrame(self.columns()).set_index("t", drop=False)

    def to_polars(self):
        """The steps as a ``polars.DataFrame``."""
        import polars as pl  # noqa: PLC0415 (optional: polars is not a dependency of the package)

        return pl.DataFrame(self.columns())

    def __repr__(self) -> str:
        return (f"Result({self.scenario.name!r}, {self.status}, {self.metrics.steps} steps, {len(self.events)} events, "
                f"max e/bound {np.round(self.metrics.max_ratio, 3).tolist()})")


def run(scenario: str | Path | Scenario | ResolvedScenario, overrides: Optional[Mapping[str, Any]] = None, *, engine: Optional[str] = None,
        out: Optional[str | Path] = None, mcap: bool = True, rrd: bool = True, live: Sequence[str] = ()) -> Result:
    """Run a scenario and return its steps, events and metrics.

    Args:
      scenario: a scenario file, the name of a shipped one, a ``Scenario``, or an earlier
        run's ``Result.scenario`` (run again as it was asked).
      overrides: dotted scenario keys and values (see ``load_scenario``).
      engine: ``mujoco`` or ``kinematic`` instead of the scenario's.
      out: a folder to write ``NAME.mcap`` and ``NAME.rrd`` into (``mcap``/``rrd`` pick which);
        None (default): nothing is written.
      live: gRPC URLs of Rerun viewers to stream the run to as it goes
        (``rerun+http://127.0.0.1:9876/proxy``).

    Raises ``ScenarioError`` for a bad scenario or override (one line per problem, naming the
    file and the key). A run that leaves its bounds or stops on a fault is not an error: see
    ``Result.status`` and ``Result.events``. Ctrl-C (SIGINT) ends the run after the block it
    arrived in, finishes its files, then raises ``KeyboardInterrupt`` (SIGTERM: the signal is
    delivered again, to the handler the caller had).
    """
    sc = load_scenario(scenario, overrides, engine=engine)
    sinks, files = run_sinks(Path(out) if out is not None else None, sc.name, mcap=mcap, rrd=rrd, live=live)
    result = simulate(sc, sinks=sinks, keep_log=True, compiling=compile_notice())
    _pass_on_signal(result.signum)
    log = result.kept_log()
    return Result(scenario=result.scenario, status=result.status, message=result.message, events=tuple(result.events),
                  metrics=result.metrics, steps=log.columns(), files=tuple(files), run=result)


def _pass_on_signal(signum: Optional[int]) -> None:
    """A run or sweep that a signal ended (its files finished) passes the signal on to the
    caller: raised again, with the handlers the caller had (SIGINT: ``KeyboardInterrupt``)."""
    if signum is None:
        return
    if signum == signal.SIGINT and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        raise KeyboardInterrupt
    signal.raise_signal(signum)


@dataclass(frozen=True)
class SweepRows:
    """A sweep's rows (one dict per finished run: its varied values, status and figures, as in
    the CSV), their ``aggregate`` (violation rate with its Wilson interval, ratio quantiles),
    the CSV written (``path``; None when no ``out`` was given) and the engine's ``result``."""

    sweep: Sweep
    rows: list[dict]
    aggregate: dict
    path: Optional[Path]
    result: SweepResult

    def __repr__(self) -> str:  # the dataclass's would print every row
        agg = self.aggregate
        lo, hi = agg.get("ci", (float("nan"), float("nan")))
        where = f", {str(self.path)!r}" if self.path is not None else ""
        return (f"SweepRows({self.sweep.name!r}, {len(self.rows)} of {self.sweep.n_runs} runs, bound left in "
                f"{agg.get('violations', 0)} (rate {agg.get('rate', float('nan')):.3f}, 95 % CI [{lo:.3f}, {hi:.3f}]){where})")

    def to_pandas(self):
        import pandas as pd  # noqa: PLC0415 (optional dependency)

        return pd.DataFrame(self.rows)

    def to_polars(self):
        import polars as pl  # noqa: PLC0415 (optional dependency)

        return pl.DataFrame(self.rows)


def sweep(sweep_file: str | Path, *, out: Optional[str | Path] = None, threads: int = 0, batch: Optional[int] = None,
          record: Optional[str] = None) -> SweepRows:
    """Run a sweep file (or a shipped sweep by name: ``phi_hat0``, ``kv_period``) on the
    batched engine. ``out``: folder for ``NAME.csv`` (and the MCAP of the runs ``record``
    names: ``worst``, ``worst:K``, ``I,J``); None: the rows are only returned. Ctrl-C ends the
    sweep after the runs in flight, keeps the rows written so far (``--resume`` them with the
    command line), then raises ``KeyboardInterrupt``."""
    sw = load_sweep(shipped.find(sweep_file, "sweep"))
    if out is None:
        with tempfile.TemporaryDirectory(prefix="ppc-sweep-") as tmp:
            res = run_sweep(sw, rows_path=Path(tmp) / f"{sw.name}.csv", out=Path(tmp), threads=threads, batch=batch,
                            record=None)
        _pass_on_signal(res.signum)
        return SweepRows(sw, res.rows, res.aggregate, None, res)
    folder = Path(out)
    res = run_sweep(sw, rows_path=folder / f"{sw.name}.csv", out=folder, threads=threads, batch=batch, record=record)
    _pass_on_signal(res.signum)
    return SweepRows(sw, res.rows, res.aggregate, res.rows_path, res)
