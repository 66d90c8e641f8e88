"""Scenario files: YAML parsed once, at the edge, into frozen validated objects.

Unknown keys are errors everywhere. Every problem is reported as a ``ScenarioError``
naming the file and the key path (``controller.Gamma[1]``). Nothing deeper in the
package checks types again.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Annotated, Any, Literal, Optional

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, Strict, ValidationError, model_validator

from ..errors import RegistryError, ScenarioError
from ..kernels import Controller, ControllerParams, Dims, get_controller_class, registered_controllers
from ..numbers import NonNegativeReal, PositiveReal, Real
from .physics import PhysicsFile
from .sensing import SensingFile, SensingSpec, resolve_sensing
from .trajectories import Trajectory, get_trajectory_class, registered_trajectories
from .validation import NAME_PATTERN, Problem, UniqueKeyLoader, key_path, problems_from, show, suggest

__all__ = ["Scenario", "PerformanceBounds", "load_scenario", "loads_scenario", "parse_scenario", "ScenarioFile", "ENGINES"]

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

    dir: str = Field("recordings", description="directory for <name>.mcap and <name>.rrd (relative to the working directory)")
    mcap: bool = True
    rrd: bool = True
    every: Optional[Annotated[int, Strict(), Field(ge=1)]] = Field(
        None, description="record every N-th control step (t = 0, N T, 2 N T, ...) to the MCAP and the .rrd; "
                          "the summary, metrics and events still cover every step (default 1: every step)")
    period: Optional[PositiveReal] = Field(
        None, description="or: record one step every PERIOD seconds, a whole multiple of control_period")

    @model_validator(mode="after")
    def _one_rate(self):
        if self.every is not None and self.period is not None:
            raise ValueError(f"give either every or period, not both (got every {self.every} and period {self.period:g} s)")
        return self


class ScenarioFile(_Strict):
    """The schema of a scenario YAML file."""

    name: Optional[str] = Field(None, pattern=NAME_PATTERN, description="defaults to the file's stem; names the outputs")
    description: str = ""
    model: str = Field(..., description="MJCF file, relative to the scenario file")
    site: str = Field("end_effector", description="end-effector site whose position is x")
    joints: list[str] = Field(..., min_length=1, description="the controlled joints, in the order of q")
    actuators: Optional[list[str]] = Field(None, description="velocity actuators, one per joint; default: the one on each joint")
    task_axes: list[Literal["x", "y", "z"]] = Field(["x", "y"], min_length=1, description="site coordinates that form x")
    q0: list[Real] = Field(..., description="initial joint angles [rad], one per joint")
    duration: PositiveReal = Field(..., description="[s]")
    timestep: PositiveReal = Field(0.001, description="physics timestep [s]")
    control_period: PositiveReal = Field(0.001, description="[s], a multiple of timestep; u is held over it")
    engine: Literal["mujoco", "kinematic"] = "mujoco"
    trajectory: NamedBlock
    controller: NamedBlock
    bounds: BoundsFile
    on_violation: Literal["continue", "stop"] = Field("continue", description="what a run does when |e_i| >= Δ_i")
    output: OutputFile = OutputFile()
    physics: PhysicsFile = Field(PhysicsFile(), description="servo and plant overrides of the MJCF (ppc_mujoco.physics)")
    sensing: SensingFile = Field(SensingFile(), description="camera and encoder model (ppc_mujoco.sensing)")


def _cross_checks(raw: ScenarioFile) -> list[Problem]:
    """Problems between fields that are each valid alone."""
    out: list[Problem] = []
    ratio = raw.control_period / raw.timestep
    if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
        out.append((
            "control_period",
            f"expected a whole multiple of timestep ({raw.timestep:g} s), got {raw.control_period:g} s ({ratio:.4g} x timestep)",
        ))
    elif raw.duration < raw.control_period * (1 - 1e-9):
        out.append(("duration", f"expected at least one control period ({raw.control_period:g} s), got {raw.duration:g} s"))
    if raw.output.period is not None:
        every = raw.output.period / raw.control_period
        if every < 1 - 1e-9 or abs(every - round(every)) > 1e-6:
            out.append(("output.period", f"expected a whole multiple of control_period ({raw.control_period:g} s), "
                                         f"got {raw.output.period:g} s ({every:.4g} x control_period)"))
    n = len(raw.joints)
    named: tuple[tuple[str, list[str]], ...] = (("joints", raw.joints), ("task_axes", list(raw.task_axes)),
                                               ("actuators", raw.actuators or []))
    for key, names in named:
        for i, name in enumerate(names):
            if name in names[:i]:
                out.append((f"{key}[{i}]", f"expected each name once, got {name!r} again (also {key}[{names.index(name)}])"))
    if len(raw.q0) != n:
        out.append(("q0", f"expected {n} values (one per joint in joints), got {len(raw.q0)}: {show(raw.q0)}"))
    if raw.actuators is not None and len(raw.actuators) != n:
        out.append(("actuators", f"expected {n} names (one per joint in joints), got {len(raw.actuators)}"))
    m = len(raw.task_axes)
    if raw.bounds.size != m:
        key = "Delta" if raw.bounds.Delta is not None else "rho0"
        out.append((f"bounds.{key}", f"expected {m} values (one per task axis {raw.task_axes}), got {raw.bounds.size}"))
    return out


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. Build with ``load_scenario``; change with ``with_engine``."""

    name: str
    description: str
    model_path: Path
    site: str
    joints: tuple[str, ...]
    actuators: Optional[tuple[str, ...]]
    task_axes: tuple[int, ...]
    q0: np.ndarray
    duration: float
    timestep: float
    control_period: float
    engine: str
    trajectory: Trajectory
    controller_name: str
    controller_params: ControllerParams
    bounds: PerformanceBounds
    on_violation: str
    output: OutputFile
    source_path: Optional[Path] = None
    source_text: str = field(default="", repr=False)
    physics: PhysicsFile = PhysicsFile()
    sensing: Optional[SensingSpec] = None  # None: the controller sees the true x and q

    @property
    def controller(self) -> type[Controller]:
        """The registered controller class named by ``controller.name``."""
        return get_controller_class(self.controller_name)

    @property
    def substeps(self) -> int:
        """Physics steps per control step."""
        return int(round(self.control_period / self.timestep))

    @property
    def n_steps(self) -> int:
        """Number of control steps: t = 0, T, ..., strictly before ``duration``."""
        return int(math.floor(self.duration / self.control_period + 1e-9))

    @property
    def record_every(self) -> int:
        """The recordings hold the control steps ``k`` with ``k mod record_every = 0``
        (``output.every``, or ``output.period / control_period``; 1 by default)."""
        if self.output.every is not None:
            return int(self.output.every)
        if self.output.period is not None:
            return max(1, int(round(self.output.period / self.control_period)))
        return 1

    def with_record_every(self, every: int) -> Scenario:
        """The same scenario recording every ``every``-th control step."""
        if not (isinstance(every, int) and every >= 1):
            raise ScenarioError(f"expected a whole number >= 1 of control steps, got {every!r}", key="output.every")
        return replace(self, output=self.output.model_copy(update={"every": every, "period": None}))

    @property
    def digest(self) -> str:
        """sha256 of the scenario text, for recording ids."""
        return hashlib.sha256(self.source_text.encode()).hexdigest()

    def with_engine(self, engine: str) -> Scenario:
        if engine not in ENGINES:
            raise ScenarioError(f"unknown engine {engine!r}; choose one of {', '.join(ENGINES)}", key="engine")
        return replace(self, engine=engine)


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


def _string_keys(data: Any, loc: tuple = ()) -> list[Problem]:
    """Mapping keys that are not strings (YAML allows ``1:`` or ``true:``)."""
    out: list[Problem] = []
    if isinstance(data, dict):
        for k, v in data.items():
            if not isinstance(k, str):
                out.append((key_path(loc) or "(top level)", f"keys must be strings, got {show(k)}"))
            else:
                out += _string_keys(v, (*loc, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            out += _string_keys(v, (*loc, i))
    return out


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
    errors = _string_keys(data)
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

    _, trajectory, found = _named(
        "trajectory", data.get("trajectory"), registered_trajectories(), get_trajectory_class,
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

    model = Path(raw.model).expanduser()
    scenario = Scenario(
        name=raw.name or path.stem,
        description=raw.description,
        model_path=model if model.is_absolute() else (path.parent / model).resolve(),
        site=raw.site,
        joints=tuple(raw.joints),
        actuators=tuple(raw.actuators) if raw.actuators is not None else None,
        task_axes=tuple(AXES[a] for a in raw.task_axes),
        q0=np.asarray(raw.q0, dtype=float),
        duration=raw.duration,
        timestep=raw.timestep,
        control_period=raw.control_period,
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
        sensing=_sensing(raw, shown),
    )
    check_controller(ccls, params, parse_dims(scenario), src=shown)
    return scenario


def parse_dims(scenario: Scenario) -> Dims:
    """What is known of the arm before its model is compiled: sizes, and ``p = 2`` (L1, L2)
    for the paper's planar arm (``None`` for kinematics read from the model)."""
    planar = getattr(scenario.controller_params, "kinematics", None) == "planar_two_link"
    return Dims(n=len(scenario.joints), m=len(scenario.task_axes), p=2 if planar else None,
                period=scenario.control_period, param_names=("L1", "L2") if planar else ())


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


def _sensing(raw: ScenarioFile, shown: str) -> Optional[SensingSpec]:
    spec = resolve_sensing(raw.sensing, control_period=raw.control_period, m=len(raw.task_axes), n=len(raw.joints), src=shown)
    return None if spec.ideal else spec


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario YAML file."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ScenarioError("no such file", path=str(path)) from None
    except IsADirectoryError:
        raise ScenarioError("is a directory; expected a scenario YAML file", path=str(path)) from None
    except OSError as exc:
        raise ScenarioError(f"cannot read: {exc.strerror or exc}", path=str(path)) from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"cannot read: not UTF-8 text ({exc.reason} at byte {exc.start})", path=str(path)) from None
    return loads_scenario(text, path=path)


def loads_scenario(text: str, *, path: str | Path = "<scenario>") -> Scenario:
    """Validate scenario YAML text; ``path`` names it in messages and anchors ``model``."""
    try:
        data = yaml.load(text, Loader=UniqueKeyLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
        context = f" ({exc.context})" if exc.context and exc.problem_mark is not None else ""
        raise ScenarioError(f"YAML syntax error: {where}{exc.problem}{context}", path=str(path)) from None
    except (yaml.YAMLError, ValueError, TypeError, RecursionError) as exc:  # e.g. a timestamp out of range
        raise ScenarioError(f"YAML error: {' '.join(str(exc).split())}", path=str(path)) from None
    return parse_scenario(data, path=path, text=text)
