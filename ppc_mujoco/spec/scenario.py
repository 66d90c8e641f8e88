"""Scenario files: YAML parsed once, at the edge, into frozen validated objects.

Unknown keys are errors everywhere. Every problem is reported as a ``ScenarioError``
naming the file and the key path (``controller.Gamma[1]``). Nothing deeper in the
package checks types again.
"""

from __future__ import annotations

import hashlib
import importlib.util
import math
import re
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Annotated, Any, Literal, Optional, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, Strict, ValidationError, field_validator, model_validator

from ..errors import RegistryError, ScenarioError
from ..kernels import Controller, ControllerParams, Dims, get_controller_class, registered_controllers
from ..reading import read_text
from ..reals import MAX_COUNT, MAX_SUBSTEPS, NonNegativeReal, PositiveReal, Real
from .file_kind import refuse_other_kind
from .model_keys import DEFAULT_SITE, HOLD_ALL, EndEffector, EndEffectorFile, ServoFile, parse_hold, parse_start_offset
from .physics import PhysicsFile
from .sensing import SensingFile, SensingSpec, resolve_sensing
from .shipped import ARMS_EXTRA, extra_packages
from .trajectories import Trajectory, get_trajectory_class, registered_trajectories
from .validation import NAME_PATTERN, Problem, parse_yaml, problems_from, show, string_key_problems, suggest

__all__ = ["Scenario", "ScenarioKeys", "control_steps", "PerformanceBounds", "load_scenario", "loads_scenario", "parse_scenario",
           "ScenarioFile", "ENGINES"]

ENGINES = ("mujoco", "kinematic")
AXES = {"x": 0, "y": 1, "z": 2}


class _Strict(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class NamedBlock(BaseModel):
    """``{name: ..., <parameters>}``: the parameters are validated by the named class."""

    model_config = ConfigDict(frozen=True, extra="allow")
    name: str


@dataclass(frozen=True, eq=False)
class PerformanceBounds:
    """``−lower_i ρ_i(t) < e_i < ρ_i(t)`` with ``ρ_i(t) = (ρ0_i − ρ∞_i) e^(−l_i t) + ρ∞_i``
    for each task axis; the paper's ``|e_i| < Δ_i`` is ``ρ0 = ρ∞ = Δ``, ``l = 0``,
    ``lower = 1``. Evaluated per step by ``ppc_mujoco.maths.bounds`` (the loop logs the upper
    bound as ``delta``).

    Attributes:
      rho0, rho_inf: ``(m,)`` bound at t = 0 and as t → ∞ [m], both > 0.
      rate: ``(m,)`` decay rate ``l`` [1/s], ≥ 0.
      lower: ``(m,)`` the factor ``δ`` of the lower bound (1: symmetric).
    """

    rho0: np.ndarray
    rho_inf: np.ndarray
    rate: np.ndarray
    lower: np.ndarray

    @classmethod
    def constant(cls, delta, lower=None) -> PerformanceBounds:
        """The paper's ``|e_i| < Δ_i`` (or ``−δ_i Δ_i < e_i < Δ_i``)."""
        delta = np.asarray(delta, dtype=float)
        low = np.ones_like(delta) if lower is None else np.asarray(lower, dtype=float)
        return cls(delta, delta.copy(), np.zeros_like(delta), low)

    @property
    def size(self) -> int:
        return len(self.rho0)

    @property
    def time_varying(self) -> bool:
        return bool(np.any((self.rho0 != self.rho_inf) & (self.rate > 0)))

    @property
    def symmetric(self) -> bool:
        return bool(np.all(self.lower == 1.0))

    def describe(self) -> str:
        def v(a):
            return "[" + ", ".join(f"{x:g}" for x in a) + "]"

        if not self.time_varying:
            text = f"|e_i| < Delta = {v(self.rho0)} m" if self.symmetric else f"-{v(self.lower)} Delta < e < Delta = {v(self.rho0)} m"
        else:
            text = (f"rho(t) = (rho0 - rho_inf) exp(-l t) + rho_inf, rho0 = {v(self.rho0)}, rho_inf = {v(self.rho_inf)} m, "
                    f"l = {v(self.rate)} 1/s")
            if not self.symmetric:
                text += f", lower = -{v(self.lower)} rho"
        return text


class BoundsFile(_Strict):
    """Either ``Delta`` (constant) or the performance function ``rho0, rho_inf, l``
    (``ρ(t) = (ρ0 − ρ∞) e^(−l t) + ρ∞``); ``lower`` makes them asymmetric:
    ``−lower_i ρ_i < e_i < ρ_i``."""

    Delta: Optional[list[PositiveReal]] = Field(None, min_length=1, description="performance bounds Δ_i [m]: |e_i| < Δ_i")
    rho0: Optional[list[PositiveReal]] = Field(None, min_length=1, description="bound at t = 0 [m]")
    rho_inf: Optional[list[PositiveReal]] = Field(None, min_length=1, description="bound as t -> infinity [m]")
    l: Optional[list[NonNegativeReal]] = Field(None, min_length=1, description="decay rate of the bound [1/s]")  # noqa: E741
    lower: Optional[list[PositiveReal]] = Field(None, min_length=1, description="lower bound factor δ_i: -δ_i ρ_i < e_i (default 1)")

    @model_validator(mode="after")
    def _positive(self):
        funnel = [k for k in ("rho0", "rho_inf", "l") if getattr(self, k) is not None]
        if self.Delta is not None and funnel:
            raise ValueError(f"give either Delta or rho0/rho_inf/l, not both (got Delta and {', '.join(funnel)})")
        if self.Delta is None and len(funnel) != 3:
            missing = [k for k in ("rho0", "rho_inf", "l") if getattr(self, k) is None]
            raise ValueError("needs Delta, or all of rho0, rho_inf and l" + (f" (missing {', '.join(missing)})" if funnel else ""))
        keys = ["Delta"] if self.Delta is not None else ["rho0", "rho_inf"]
        for key in keys + ["lower"] * (self.lower is not None):
            for i, d in enumerate(getattr(self, key)):
                if not d > 0:
                    raise ValueError(f"{key}[{i}] must be positive, got {d}")
        if self.l is not None:
            for i, d in enumerate(self.l):
                if not d >= 0:
                    raise ValueError(f"l[{i}] must be >= 0, got {d}")
        sizes = {k: len(getattr(self, k)) for k in ("Delta", "rho0", "rho_inf", "l", "lower") if getattr(self, k) is not None}
        if len(set(sizes.values())) > 1:
            raise ValueError("bounds lists differ in length: " + ", ".join(f"{k} has {v}" for k, v in sizes.items()))
        if self.rho0 is not None and self.rho_inf is not None:
            for i, (a, b) in enumerate(zip(self.rho0, self.rho_inf)):
                if a < b:
                    raise ValueError(f"rho0[{i}] = {a} is below rho_inf[{i}] = {b}: the funnel must not widen")
        return self

    @property
    def size(self) -> int:
        return len(self.performance().rho0)

    def performance(self) -> PerformanceBounds:
        if self.Delta is not None:
            return PerformanceBounds.constant(self.Delta, self.lower)
        assert self.rho0 is not None and self.rho_inf is not None and self.l is not None  # checked by _positive
        lower = np.ones(len(self.rho0)) if self.lower is None else np.asarray(self.lower, dtype=float)
        return PerformanceBounds(
            np.asarray(self.rho0, dtype=float), np.asarray(self.rho_inf, dtype=float), np.asarray(self.l, dtype=float), lower
        )


class OutputFile(_Strict):
    """Where a run's recordings go and how much of the run they hold: every N-th control step
    (every), or one step per period seconds (period); the summary, the metrics and the events
    still cover every step."""

    dir: str = Field("runs", description="directory for <name>.mcap and <name>.rrd (relative to the working directory; "
                     "runs/ is git-ignored, committed references change only through `ppc-mujoco golden update`)")
    mcap: bool = True
    rrd: bool = True
    every: Optional[Annotated[int, Strict(), Field(ge=1, le=MAX_COUNT)]] = Field(
        None, description="record every N-th control step (t = 0, N T, 2 N T, ...) to the MCAP and the .rrd; "
                          "the summary, metrics and events still cover every step (default 1: every step)")
    period: Optional[PositiveReal] = Field(
        None, description="or: record one step every PERIOD seconds, a whole multiple of control_period")

    @field_validator("dir")
    @classmethod
    def _dir_path(cls, value):
        return path_text(value)

    @model_validator(mode="after")
    def _one_rate(self):
        if self.every is not None and self.period is not None:
            raise ValueError(f"give either every or period, not both (got every {self.every} and period {self.period:g} s)")
        return self


class ScenarioFile(_Strict):
    """The schema of a scenario YAML file."""

    name: Optional[str] = Field(None, pattern=NAME_PATTERN, description="defaults to the file's stem; names the outputs")
    description: str = ""
    model: str = Field(..., description="MJCF file, relative to the scenario file (or package:NAME/path inside an installed package)")
    site: Optional[str] = Field(None, description=f"end-effector site whose position is x (default {DEFAULT_SITE!r}; "
                                                  "or end_effector:)")
    end_effector: Optional[EndEffectorFile] = Field(None, description="x is this site, or this point of a body")
    joints: list[str] = Field(..., min_length=1, description="the controlled joints, in the order of q")
    actuators: Optional[list[str]] = Field(None, description="velocity actuators, one per joint; default: the one on each joint")
    servo: Optional[ServoFile] = Field(None, description="install a velocity servo on each controlled joint (replaces the model's)")
    hold: Any = Field((), description="joints welded where the run starts: a list of names, or all (every joint not in joints)",
                      json_schema_extra={"anyOf": [{"type": "array", "items": {"type": "string"}}, {"const": HOLD_ALL}]})
    task_axes: list[Literal["x", "y", "z"]] = Field(["x", "y"], min_length=1, description="site coordinates that form x")
    # a list of numbers, or (not typed here, so that a bad list names the bad element) a keyframe's name
    q0: Optional[list[Real]] = Field(
        None, description="initial joint positions [rad or m], one per joint; or the name of a keyframe of the model (q0: home); "
                          "default: the model's first keyframe, else its reference pose",
        json_schema_extra={"anyOf": [{"type": "array", "items": {"type": "number"}}, {"type": "string"}, {"type": "null"}]})
    duration: PositiveReal = Field(..., description="[s]")
    timestep: Optional[PositiveReal] = Field(None, description="physics timestep [s]; default: the model's <option timestep>")
    control_period: Optional[PositiveReal] = Field(None, description="[s], a whole multiple of timestep (default: one timestep); "
                                                                     "u is held over it")
    engine: Literal["mujoco", "kinematic"] = "mujoco"
    trajectory: NamedBlock
    controller: NamedBlock
    bounds: BoundsFile
    on_violation: Literal["continue", "stop"] = Field("continue", description="what a run does when |e_i| >= Δ_i")
    output: OutputFile = OutputFile()
    physics: PhysicsFile = Field(PhysicsFile(), description="servo, plant and option overrides of the MJCF (ppc_mujoco.physics)")
    sensing: SensingFile = Field(SensingFile(), description="camera and encoder model (ppc_mujoco.sensing)")

    @field_validator("q0", mode="wrap")
    @classmethod
    def _keyframe(cls, value, handler):
        return value if isinstance(value, str) else handler(value)

    @field_validator("model")
    @classmethod
    def _model_path(cls, value):
        return path_text(value)

    @field_validator("hold", mode="before")
    @classmethod
    def _hold(cls, value):
        return parse_hold(value)


def _cross_checks(raw: ScenarioFile) -> list[Problem]:
    """Problems between fields that are each valid alone."""
    out: list[Problem] = []
    if raw.timestep is not None:
        period = raw.control_period if raw.control_period is not None else raw.timestep
        problem = timing_problem(raw.timestep, period, raw.duration, record_period=raw.output.period)
        if problem is not None:
            out.append(problem)
    n = len(raw.joints)
    named: tuple[tuple[str, list[str]], ...] = (("joints", raw.joints), ("task_axes", list(raw.task_axes)),
                                               ("actuators", raw.actuators or []))
    for key, names in named:
        for i, name in enumerate(names):
            if name in names[:i]:
                out.append((f"{key}[{i}]", f"expected each name once, got {name!r} again (also {key}[{names.index(name)}])"))
    if isinstance(raw.q0, list) and len(raw.q0) != n:
        out.append(("q0", f"expected {n} values (one per joint in joints), got {len(raw.q0)}: {show(raw.q0)}"))
    if isinstance(raw.q0, str) and not raw.q0:
        out.append(("q0", "expected a list of joint positions or the name of a keyframe, got an empty string"))
    if raw.actuators is not None and len(raw.actuators) != n:
        out.append(("actuators", f"expected {n} names (one per joint in joints), got {len(raw.actuators)}"))
    if raw.actuators is not None and raw.servo is not None:
        out.append(("actuators", "expected actuators or servo, not both (servo: installs the actuator of each joint)"))
    if raw.site is not None and raw.end_effector is not None:
        out.append(("site", "expected site or end_effector, not both (end_effector: {site: ...} is the same as site:)"))
    if isinstance(raw.hold, tuple):
        for i, name in enumerate(raw.hold):
            if name in raw.joints:
                out.append((f"hold[{i}]", f"expected a joint that is not controlled, got {name!r}, which is in joints"))
    m = len(raw.task_axes)
    if raw.bounds.size != m:
        key = "Delta" if raw.bounds.Delta is not None else "rho0"
        out.append((f"bounds.{key}", f"expected {m} values (one per task axis {raw.task_axes}), got {raw.bounds.size}"))
    return out


def path_text(value: str) -> str:
    """``value`` if it can name a file (no NUL character, which no system path holds)."""
    if "\x00" in value:
        raise ValueError(f"a path cannot hold a NUL character, got {value!r:.60}")
    return value


def timing_problem(timestep: float, period: float, duration: float, model: Optional[str] = None,
                   record_period: Optional[float] = None) -> Optional[Problem]:
    """``control_period`` against the physics ``timestep`` (the scenario's, or when ``model``
    names the MJCF file, that model's own ``<option timestep>``), ``duration`` and the
    recording's ``output.period``: ``(key, message)`` or None."""
    ratio = period / timestep
    if not math.isfinite(ratio) or ratio > MAX_SUBSTEPS:
        key = "timestep" if model is None else "control_period"
        return (key, f"control_period {period:g} s is {ratio:.3g} physics steps of {timestep:g} s; "
                     f"at most {MAX_SUBSTEPS:.0e} physics steps per control step")
    steps = duration / period
    if not math.isfinite(steps) or steps > MAX_COUNT:
        return ("duration", f"{duration:g} s is {steps:.3g} control steps of {period:g} s; a run has at most 2^53 "
                            f"({MAX_COUNT:.3g})")
    if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
        whole = max(1, math.floor(ratio))
        source = "timestep" if model is None else f"the model's timestep (<option timestep> of {model})"
        fix = "" if model is None else " (or give timestep: to override the model's)"
        return ("control_period",
                f"expected a whole multiple of {source} ({timestep:g} s), got {period:g} s ({ratio:.4g} x timestep): "
                f"u is held over whole physics steps; use e.g. {whole * timestep:g} or {(whole + 1) * timestep:g} s{fix}")
    if duration < period * (1 - 1e-9):
        return ("duration", f"expected at least one control period ({period:g} s), got {duration:g} s")
    if record_period is not None:
        every = record_period / period
        if not math.isfinite(every) or every > MAX_COUNT:
            return ("output.period", f"{record_period:g} s is {every:.3g} control periods; at most 2^53 ({MAX_COUNT:.3g})")
        if every < 1 - 1e-9 or abs(every - round(every)) > 1e-6:
            return ("output.period", f"expected a whole multiple of control_period ({period:g} s), "
                                     f"got {record_period:g} s ({every:.4g} x control_period)")
    return None


def control_steps(duration: float, period: float) -> int:
    """Control steps of a run of ``duration`` [s] at ``period`` [s]: t = 0, T, ..., strictly
    before ``duration``."""
    return int(math.floor(duration / period + 1e-9))


@dataclass(frozen=True, kw_only=True)
class ScenarioKeys:
    """The keys a run takes as the file gives them: shared by ``Scenario`` (what the file
    asked) and the run's ``simulation.prepare.ResolvedScenario`` (the same keys, with the
    values that come from the model filled in).

    Attributes (besides the file's keys):
      end_effector: the site or body point whose position is x.
      keyframe: the keyframe the start state comes from (every joint's position): its name,
        ``""`` for the model's first keyframe (its reference pose if it has none), None for
        the reference pose (``q0`` given as numbers).
    """

    name: str
    description: str
    model_path: Path
    joints: tuple[str, ...]
    actuators: Optional[tuple[str, ...]]
    task_axes: tuple[int, ...]
    duration: float
    engine: str
    controller_name: str
    controller_params: ControllerParams
    bounds: PerformanceBounds
    on_violation: str
    output: OutputFile
    source_path: Optional[Path] = None
    source_text: str = field(default="", repr=False)
    physics: PhysicsFile = PhysicsFile()
    end_effector: EndEffector = EndEffector("site", DEFAULT_SITE)
    servo: Optional[ServoFile] = None
    hold: Union[str, tuple[str, ...]] = ()
    keyframe: Optional[str] = None

    @property
    def controller(self) -> type[Controller]:
        """The registered controller class named by ``controller.name``."""
        return get_controller_class(self.controller_name)

    @property
    def digest(self) -> str:
        """sha256 of the scenario text, for recording ids."""
        return hashlib.sha256(self.source_text.encode()).hexdigest()

    def key_values(self) -> dict[str, Any]:
        """These keys by name (to build the resolved scenario from what the file asked)."""
        return {f.name: getattr(self, f.name) for f in fields(ScenarioKeys)}


@dataclass(frozen=True, kw_only=True)
class Scenario(ScenarioKeys):
    """What a scenario file asks for, validated. Build with ``load_scenario``; change with
    ``with_engine``, ``with_record_every``; run with ``simulation.prepare`` (which resolves it
    once against the model) or ``simulate``.

    The values only the model can give are not here: ``timestep``, ``control_period`` and
    ``q0`` are the file's (None: from the model), the trajectory's points given as
    ``start + offset`` are in ``trajectory_from_start``, ``sensing`` is the block as written.

    Attributes (besides those of ``ScenarioKeys``):
      timestep: the file's physics timestep [s] (None: the model's ``<option timestep>``).
      control_period: the file's control period [s], its timestep when it gives only that
        (None: one timestep of the model).
      q0: ``(n,)`` the file's start of the controlled joints [rad or m] (None: ``keyframe``).
      trajectory: the path; its points in ``trajectory_from_start`` are zeros until placed.
      trajectory_from_start: ``(key, offset)`` of trajectory points given as ``start + offset``.
      sensing: the ``sensing:`` block as given (resolved once the control period is known).
    """

    trajectory: Trajectory
    timestep: Optional[float] = None
    control_period: Optional[float] = None
    q0: Optional[np.ndarray] = None
    trajectory_from_start: tuple[tuple[str, tuple[float, ...]], ...] = ()
    sensing: SensingFile = SensingFile()

    def with_record_every(self, every: int) -> Scenario:
        """The same scenario recording every ``every``-th control step."""
        if not (isinstance(every, int) and 1 <= every <= MAX_COUNT):
            raise ScenarioError(f"expected a whole number of control steps from 1 to 2^53, got {every!r:.40}",
                                key="output.every")
        return replace(self, output=self.output.model_copy(update={"every": every, "period": None}))

    @property
    def arm_key(self) -> tuple:
        """Everything the compiled arm depends on (runs with equal keys can share one)."""
        return (str(self.model_path), self.joints, self.actuators, self.end_effector, self.task_axes, self.timestep,
                self.physics.model_dump_json(), self.servo.model_dump_json() if self.servo else "", self.hold, self.keyframe)

    def with_engine(self, engine: str) -> Scenario:
        if engine not in ENGINES:
            raise ScenarioError(f"unknown engine {engine!r}; choose one of {', '.join(ENGINES)}", key="engine")
        return replace(self, engine=engine)

    def _source(self) -> Optional[str]:
        return str(self.source_path) if self.source_path else None

    def timing(self, model_timestep: float) -> tuple[float, float]:
        """``(timestep, control_period)`` [s] in force on a model whose ``<option timestep>``
        is ``model_timestep``: the file's, else the model's (then checked here, as the file's
        are when it is read)."""
        if self.timestep is not None:
            return self.timestep, self.control_period if self.control_period is not None else self.timestep
        period = self.control_period if self.control_period is not None else model_timestep
        problem = timing_problem(model_timestep, period, self.duration, model=self.model_path.name,
                                 record_period=self.output.period)
        if problem is not None:
            raise ScenarioError(problem[1], path=self._source(), key=problem[0])
        return model_timestep, period

    def measurement(self, control_period: float) -> Optional[SensingSpec]:
        """The measurement model at ``control_period`` (None: the controller sees the true x and q)."""
        return _sensing(self.sensing, control_period, len(self.task_axes), len(self.joints), self._source())

    def placed_trajectory(self, x0: np.ndarray) -> Trajectory:
        """The trajectory with its points given as ``start + offset`` placed at ``x0 + offset``
        (``x0 (m,)`` the end effector's position at the start [m])."""
        if not self.trajectory_from_start:
            return self.trajectory
        values = self.trajectory.model_dump()
        for key, offset in self.trajectory_from_start:
            values[key] = [float(v) for v in np.asarray(x0, dtype=float) + (np.asarray(offset) if offset else 0.0)]
        return type(self.trajectory).model_validate(values)


def _from_start(block: dict, cls: Any, m: int) -> tuple[dict, tuple[tuple[str, tuple[float, ...]], ...], list[Problem]]:
    """A trajectory block whose points are given as ``start [+-] [...]``: the block with
    zeros in their place (so the rest validates), the offsets, and the problems."""
    found: list[tuple[str, tuple[float, ...]]] = []
    problems: list[Problem] = []
    out = dict(block)
    for key, value in block.items():
        if not isinstance(value, str) or not value.strip().startswith("start"):
            continue
        if key not in getattr(cls, "points", ()):
            where = ", ".join(cls.points) if getattr(cls, "points", ()) else "none here"
            problems.append((f"trajectory.{key}", f"only a point can be relative to the start ({where}), got {value!r}"))
            continue
        try:
            offset = parse_start_offset(value)
        except ValueError as exc:
            problems.append((f"trajectory.{key}", str(exc)))
            continue
        if offset is None:
            problems.append((f"trajectory.{key}", f"expected a list of numbers, start, or start + [...], got {value!r}"))
            continue
        if offset and len(offset) != m:
            problems.append((f"trajectory.{key}", f"expected {m} offsets (one per task axis), got {len(offset)} in {value!r}"))
            continue
        found.append((key, offset))
        out[key] = [0.0] * m
    return out, tuple(found), problems


def _named(kind: str, block: Any, registered: list[str], lookup, validate) -> tuple[Any, Any, list[Problem]]:
    """Validate a ``trajectory:`` or ``controller:`` block by its ``name``:
    ``(class, validated parameters, problems)``."""
    if not isinstance(block, dict) or not isinstance(block.get("name"), str):
        return None, None, []  # reported by the ScenarioFile validation
    name = block["name"]
    try:
        cls = lookup(name)
    except RegistryError:
        return None, None, [(f"{kind}.name", f"unknown {kind} {name!r}{suggest(name, registered)} (registered: {', '.join(registered)})")]
    params_model = getattr(cls, "Params", cls)
    try:
        return cls, validate(cls, {k: v for k, v in block.items() if k != "name"}), []
    except ValidationError as exc:
        return cls, None, problems_from(exc, params_model, kind, extra=["name"])


def parse_scenario(data: Any, *, path: str | Path = "<scenario>", text: str = "") -> Scenario:
    """Validate a parsed YAML document into a ``Scenario``.

    Raises ``ScenarioError`` listing every problem found (one line each, naming ``path``
    and the key); never anything else for any ``data``.
    """
    path = Path(path)
    shown = str(path)
    if data is None:
        raise ScenarioError("empty file; expected a mapping of scenario keys (model, joints, q0, ...)", path=shown)
    if not isinstance(data, dict):
        raise ScenarioError(f"expected a mapping of scenario keys (model, joints, q0, ...), got {show(data)}", path=shown)
    refuse_other_kind(data, "scenario", path=shown)
    errors = string_key_problems(data)
    if errors:
        _raise(errors, shown)
    raw = None
    try:
        raw = ScenarioFile.model_validate(data)
    except ValidationError as exc:
        for key, msg in problems_from(exc, ScenarioFile):
            if key in ("trajectory.name", "controller.name"):  # missing or not a string
                kind = key.split(".")[0]
                names = registered_trajectories() if kind == "trajectory" else registered_controllers()
                msg += f" (registered {kind}s: {', '.join(names)})"
            errors.append((key, msg))
    if raw is not None:
        errors += _cross_checks(raw)

    from_start: tuple[tuple[str, tuple[float, ...]], ...] = ()
    block = data.get("trajectory")
    if isinstance(block, dict) and isinstance(block.get("name"), str) and block["name"] in registered_trajectories():
        axes = data.get("task_axes", ["x", "y"])
        block, from_start, found = _from_start(block, get_trajectory_class(block["name"]), len(axes) if isinstance(axes, list) else 2)
        errors += found
    _, trajectory, found = _named(
        "trajectory", block, registered_trajectories(), get_trajectory_class,
        lambda cls, d: cls.model_validate(d),
    )
    errors += found
    ccls, params, found = _named(
        "controller", data.get("controller"), registered_controllers(), get_controller_class,
        lambda cls, d: cls.Params.model_validate(d),
    )
    errors += found
    if raw is not None and trajectory is not None and trajectory.dim != len(raw.task_axes):
        errors.append((
            "trajectory",
            f"expected a {len(raw.task_axes)}-dimensional path (task_axes {raw.task_axes}), "
            f"got {raw.trajectory.name!r} of dimension {trajectory.dim}",
        ))
    _raise(errors, shown)
    assert raw is not None and trajectory is not None and params is not None and ccls is not None  # else _raise

    if raw.end_effector is not None:
        ee = raw.end_effector
        offset = ee.offset or (0.0, 0.0, 0.0)
        end_effector = (EndEffector("site", ee.site, key="end_effector.site") if ee.site is not None else
                        EndEffector("body", str(ee.body), (float(offset[0]), float(offset[1]), float(offset[2])), key="end_effector.body"))
    else:
        end_effector = EndEffector("site", raw.site or DEFAULT_SITE)
    q0: Any = raw.q0
    period = raw.control_period if raw.control_period is not None else raw.timestep
    if period is not None:  # the sensing block checked as soon as the control period is known
        _sensing(raw.sensing, period, len(raw.task_axes), len(raw.joints), shown)
    problem = _package_problem(raw.model)
    if problem is not None:
        raise ScenarioError(problem, path=shown, key="model")
    scenario = Scenario(
        name=raw.name or path.stem,
        description=raw.description,
        model_path=model_location(raw.model, path),
        joints=tuple(raw.joints),
        actuators=tuple(raw.actuators) if raw.actuators is not None else None,
        task_axes=tuple(AXES[a] for a in raw.task_axes),
        duration=raw.duration,
        engine=raw.engine,
        trajectory=trajectory,
        controller_name=raw.controller.name,
        controller_params=params,
        bounds=raw.bounds.performance(),
        on_violation=raw.on_violation,
        output=raw.output,
        source_path=path,
        source_text=text,
        physics=raw.physics,
        sensing=raw.sensing,
        end_effector=end_effector,
        servo=raw.servo,
        hold=raw.hold,
        q0=np.asarray(q0, dtype=float) if isinstance(q0, list) else None,
        keyframe=None if isinstance(q0, list) else (q0 or ""),
        timestep=raw.timestep,
        control_period=period,
        trajectory_from_start=from_start,
    )
    check_controller(ccls, params, parse_dims(scenario), src=shown)
    return scenario


#: ``model: package:NAME/path``: a file inside an installed Python package.
PACKAGE_PREFIX = "package:"


def model_package(text: str) -> Optional[str]:
    """The package ``NAME`` of a ``model: package:NAME/path`` (None for a file path)."""
    return text[len(PACKAGE_PREFIX):].partition("/")[0] if text.startswith(PACKAGE_PREFIX) else None


def _find(package: str) -> Optional[importlib.machinery.ModuleSpec]:
    """The installed module ``package``, found without importing it (None if there is none)."""
    try:
        return importlib.util.find_spec(package) if package and "." not in package else None
    except (ImportError, ValueError):
        return None


def package_root(package: str) -> Optional[Path]:
    """The folder of the installed Python package ``package``, found without importing it;
    None if it is not installed (or is not a package's name)."""
    found = _find(package)
    roots = list(found.submodule_search_locations or []) if found is not None else []
    return Path(roots[0]) if roots else None


def _package_problem(text: str) -> Optional[str]:
    """Why ``model: package:NAME/...`` names no installed package (None if it does, or is a path)."""
    package = model_package(text)
    if package is None:
        return None
    if not package.isidentifier():
        return f"expected package:NAME/path/in/it.xml with NAME an installed Python package's name, got {text!r}"
    found = _find(package)
    if found is not None and found.submodule_search_locations:
        return None
    if found is not None:
        return f"expected package:NAME/path/in/it.xml with NAME a package (a folder of files), but {package!r} is a single module"
    every_arm = f" (the shipped robot arms' packages: pip install 'ppc-mujoco[{ARMS_EXTRA}]')" \
        if package in extra_packages(ARMS_EXTRA) else ""
    return f"the model is in the package {package!r}, which is not installed: pip install {package}{every_arm}"


def model_location(text: str, scenario_path: Path) -> Path:
    """Where ``model:`` points: relative to the scenario file, absolute, or
    ``package:NAME/path/in/it.xml`` inside the installed package ``NAME`` (a package that is
    not installed leaves a path that does not exist, which the model's loading reports by
    the package's name)."""
    package = model_package(text)
    if package is not None:
        inner = text[len(PACKAGE_PREFIX):].partition("/")[2]
        root = package_root(package)
        return Path(f"<package {package!r} is not installed>") / inner if root is None else root / inner
    model = Path(text).expanduser()
    return model if model.is_absolute() else (scenario_path.parent / model).resolve()


def parse_dims(scenario: Scenario) -> Dims:
    """What is known of the arm before its model is compiled: sizes, and ``p = 2`` (L1, L2)
    for the paper's planar arm (``None`` for kinematics read from the model)."""
    planar = getattr(scenario.controller_params, "kinematics", None) == "planar_two_link"
    period = scenario.control_period if scenario.control_period is not None else math.nan  # NaN: the model's timestep, not read yet
    return Dims(n=len(scenario.joints), m=len(scenario.task_axes), p=2 if planar else None,
                period=period, param_names=("L1", "L2") if planar else ())


def check_controller(cls: type[Controller], params: ControllerParams, dims: Dims, *, src: Optional[str]) -> None:
    """The controller against the arm: square or redundant, then its own ``check``; one
    ``ScenarioError`` naming the ``controller.*`` key."""
    redundant = dims.n > dims.m
    if dims.n < dims.m:
        raise ScenarioError(
            f"{cls.name!r} cannot control {dims.m} task axes with {dims.n} joints (fewer joints than task axes)",
            path=src, key="controller.name")
    if cls.square is True and redundant:
        raise ScenarioError(
            f"{cls.name!r} needs as many joints as task axes (a square Ĵ), got {dims.n} joints for {dims.m} task axes; "
            "for a redundant arm use ppc_redundant", path=src, key="controller.name")
    if cls.square is False and not redundant:
        raise ScenarioError(
            f"{cls.name!r} is for redundant arms (more joints than task axes), got {dims.n} joints for {dims.m} task axes; "
            "use ppc", path=src, key="controller.name")
    try:
        cls.check(params, dims)
    except ScenarioError as exc:  # names the parameter
        raise ScenarioError(exc.message, path=src, key=f"controller.{exc.key}" if exc.key else "controller") from None
    except ValueError as exc:
        raise ScenarioError(str(exc), path=src, key="controller") from None


def _raise(errors: list[Problem], path: str) -> None:
    if errors:
        (key, msg), *more = errors
        raise ScenarioError(msg, path=path, key=key, more=more)


def _sensing(f: SensingFile, period: float, m: int, n: int, shown: Optional[str]) -> Optional[SensingSpec]:
    """The measurement model (None: ideal)."""
    spec = resolve_sensing(f, control_period=period, m=m, n=n, src=shown)
    return None if spec.ideal else spec


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario YAML file."""
    path = Path(path)
    try:
        text = read_text(path)
    except FileNotFoundError:
        raise ScenarioError("no such file", path=str(path)) from None
    except IsADirectoryError:
        raise ScenarioError("is a directory; expected a scenario YAML file", path=str(path)) from None
    except OSError as exc:
        raise ScenarioError(f"cannot read: {exc.strerror or exc}", path=str(path)) from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"not a scenario file (YAML text): it is not UTF-8 ({exc.reason} at byte {exc.start})",
                            path=str(path)) from None
    if re.match(r"\s*(<\?xml[^>]*>\s*)?(<!--.*?-->\s*)*<mujoco\b", text, re.DOTALL):
        raise ScenarioError(f"is an MJCF model, not a scenario: a scenario names it (model: {path}); "
                            "ppc-mujoco init DIR copies the shipped scenarios to start from", path=str(path))
    return loads_scenario(text, path=path)


def loads_scenario(text: str, *, path: str | Path = "<scenario>") -> Scenario:
    """Validate scenario YAML text; ``path`` names it in messages and anchors ``model``."""
    data = parse_yaml(text, path=path)
    return parse_scenario(data, path=path, text=text)
