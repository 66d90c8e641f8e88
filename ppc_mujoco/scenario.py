"""Scenario files: YAML parsed once, at the edge, into frozen validated objects.

Unknown keys are errors everywhere. Every problem is reported as a ``ScenarioError``
naming the file and the key path (``controller.Gamma[1]``). Nothing deeper in the
package checks types again.
"""

from __future__ import annotations

import difflib
import hashlib
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal, Optional

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .controllers import ControlContext, ControllerParams, get_controller_class, registered_controllers
from .errors import RegistryError, ScenarioError
from .physics import PhysicsFile
from .sensing import SensingFile, SensingSpec, resolve_sensing
from .trajectories import Trajectory, get_trajectory_class, registered_trajectories

__all__ = ["Scenario", "load_scenario", "parse_scenario", "ScenarioFile"]

ENGINES = ("mujoco", "kinematic")
AXES = {"x": 0, "y": 1, "z": 2}


class _Strict(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class NamedBlock(BaseModel):
    """``{name: ..., <parameters>}``: the parameters are validated by the named class."""

    model_config = ConfigDict(frozen=True, extra="allow")
    name: str


class BoundsFile(_Strict):
    Delta: list[float] = Field(..., min_length=1, description="performance bounds Δ_i [m]: |e_i| < Δ_i")

    @model_validator(mode="after")
    def _positive(self):
        for i, d in enumerate(self.Delta):
            if not d > 0:
                raise ValueError(f"Delta[{i}] must be positive, got {d}")
        return self


class OutputFile(_Strict):
    dir: str = Field("recordings", description="directory for <name>.mcap and <name>.rrd (relative to the working directory)")
    mcap: bool = True
    rrd: bool = True


class ScenarioFile(_Strict):
    """The schema of a scenario YAML file."""

    name: Optional[str] = Field(None, description="defaults to the file's stem")
    description: str = ""
    model: str = Field(..., description="MJCF file, relative to the scenario file")
    site: str = Field("end_effector", description="end-effector site whose position is x")
    joints: list[str] = Field(..., min_length=1, description="the controlled joints, in the order of q")
    actuators: Optional[list[str]] = Field(None, description="velocity actuators, one per joint; default: the one on each joint")
    task_axes: list[Literal["x", "y", "z"]] = Field(["x", "y"], description="site coordinates that form x")
    q0: list[float] = Field(..., description="initial joint angles [rad]")
    duration: float = Field(..., gt=0, description="[s]")
    timestep: float = Field(0.001, gt=0, description="physics timestep [s]")
    control_period: float = Field(0.001, gt=0, description="[s], a multiple of timestep; u is held over it")
    engine: Literal["mujoco", "kinematic"] = "mujoco"
    trajectory: NamedBlock
    controller: NamedBlock
    bounds: BoundsFile
    on_violation: Literal["continue", "stop"] = Field("continue", description="what a run does when |e_i| >= Δ_i")
    output: OutputFile = OutputFile()
    physics: PhysicsFile = Field(PhysicsFile(), description="servo and plant overrides of the MJCF (ppc_mujoco.physics)")
    sensing: SensingFile = Field(SensingFile(), description="camera and encoder model (ppc_mujoco.sensing)")

    @model_validator(mode="after")
    def _consistent(self):
        ratio = self.control_period / self.timestep
        if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
            raise ValueError(
                f"control_period ({self.control_period:g} s) must be a whole multiple of timestep ({self.timestep:g} s)"
            )
        if len(self.q0) != len(self.joints):
            raise ValueError(f"q0 has {len(self.q0)} values for {len(self.joints)} joints")
        if len(self.bounds.Delta) != len(self.task_axes):
            raise ValueError(f"bounds.Delta has {len(self.bounds.Delta)} values for {len(self.task_axes)} task axes")
        if self.actuators is not None and len(self.actuators) != len(self.joints):
            raise ValueError(f"actuators has {len(self.actuators)} names for {len(self.joints)} joints")
        return self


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
    delta: np.ndarray
    on_violation: str
    output: OutputFile
    source_path: Optional[Path] = None
    source_text: str = field(default="", repr=False)
    physics: PhysicsFile = PhysicsFile()
    sensing: Optional[SensingSpec] = None  # None: the controller sees the true x and q

    @property
    def substeps(self) -> int:
        """Physics steps per control step."""
        return int(round(self.control_period / self.timestep))

    @property
    def n_steps(self) -> int:
        """Number of control steps: t = 0, T, ..., strictly before ``duration``."""
        return int(math.floor(self.duration / self.control_period + 1e-9))

    @property
    def digest(self) -> str:
        """sha256 of the scenario text, for recording ids."""
        return hashlib.sha256(self.source_text.encode()).hexdigest()

    def control_context(self) -> ControlContext:
        return ControlContext(
            n_joints=len(self.joints), n_task=len(self.task_axes), delta=self.delta.copy(), period=self.control_period
        )

    def with_engine(self, engine: str) -> "Scenario":
        if engine not in ENGINES:
            raise ScenarioError(f"unknown engine {engine!r}; choose one of {', '.join(ENGINES)}", key="engine")
        return replace(self, engine=engine)


def _loc(loc: tuple[Any, ...], prefix: str = "") -> str:
    out = prefix
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _messages(err: ValidationError, fields: list[str], prefix: str = "") -> list[tuple[str, str]]:
    out = []
    for item in err.errors():
        loc = tuple(p for p in item["loc"] if not (isinstance(p, str) and p.startswith("function-")))
        key = _loc(loc, prefix)
        msg = item["msg"].removeprefix("Value error, ")
        if item["type"] == "extra_forbidden":
            bad = str(loc[-1]) if loc else ""
            near = difflib.get_close_matches(bad, fields, n=1)
            msg = f"unknown key{'; did you mean ' + repr(near[0]) + '?' if near else ''} (valid: {', '.join(fields)})"
        elif "input" in item and item["type"] not in ("missing",):
            value = item["input"]
            if not isinstance(value, dict):
                msg += f" (got {value!r})"
        out.append((key or prefix or "(top level)", msg))
    return out


def _raise(errors: list[tuple[str, str]], path: str) -> None:
    if not errors:
        return
    key, msg = errors[0]
    text = msg if len(errors) == 1 else msg + "".join(f"\n{path}: {k}: {m}" for k, m in errors[1:])
    raise ScenarioError(text, path=path, key=key)


def _fields_of(model: type[BaseModel]) -> list[str]:
    return list(model.model_fields)


def parse_scenario(data: Any, *, path: str | Path = "<scenario>", text: str = "") -> Scenario:
    """Validate a parsed YAML document into a ``Scenario``."""
    path = Path(path)
    shown = str(path)
    if not isinstance(data, dict):
        raise ScenarioError(f"a scenario must be a mapping of keys, got {type(data).__name__}", path=shown)
    try:
        raw = ScenarioFile.model_validate(data)
    except ValidationError as exc:
        _raise(_messages(exc, _fields_of(ScenarioFile)), shown)
        raise  # unreachable

    errors: list[tuple[str, str]] = []
    # Trajectory by name.
    traj_data = dict(raw.trajectory.model_extra or {})
    trajectory = None
    try:
        tcls = get_trajectory_class(raw.trajectory.name)
        trajectory = tcls.model_validate(traj_data)
        if trajectory.dim != len(raw.task_axes):
            errors.append(("trajectory", f"{raw.trajectory.name!r} is {trajectory.dim}-dimensional, task_axes has {len(raw.task_axes)}"))
    except RegistryError:
        errors.append(("trajectory.name", f"unknown trajectory {raw.trajectory.name!r}; registered: {', '.join(registered_trajectories())}"))
    except ValidationError as exc:
        errors += _messages(exc, ["name"] + _fields_of(tcls), "trajectory")

    # Controller by name.
    ctrl_data = dict(raw.controller.model_extra or {})
    params = None
    try:
        ccls = get_controller_class(raw.controller.name)
        params = ccls.Params.model_validate(ctrl_data)
    except RegistryError:
        errors.append(("controller.name", f"unknown controller {raw.controller.name!r}; registered: {', '.join(registered_controllers())}"))
    except ValidationError as exc:
        errors += _messages(exc, ["name"] + _fields_of(ccls.Params), "controller")
    _raise(errors, shown)

    scenario = Scenario(
        name=raw.name or path.stem,
        description=raw.description,
        model_path=(path.parent / raw.model).resolve() if not Path(raw.model).is_absolute() else Path(raw.model),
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
        delta=np.asarray(raw.bounds.Delta, dtype=float),
        on_violation=raw.on_violation,
        output=raw.output,
        source_path=path,
        source_text=text,
        physics=raw.physics,
        sensing=_sensing(raw, shown),
    )
    try:
        ccls.check_context(params, scenario.control_context())
    except ValueError as exc:
        raise ScenarioError(str(exc), path=shown, key="controller") from None
    return scenario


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
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"cannot read: {exc}", path=str(path)) from None
    return loads_scenario(text, path=path)


def loads_scenario(text: str, *, path: str | Path = "<scenario>") -> Scenario:
    """Validate scenario YAML text; ``path`` names it in messages and anchors ``model``."""
    try:
        data = yaml.safe_load(text)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
        raise ScenarioError(f"YAML syntax error: {where}{exc.problem}", path=str(path)) from None
    except yaml.YAMLError as exc:
        raise ScenarioError(f"YAML error: {exc}", path=str(path)) from None
    return parse_scenario(data, path=path, text=text)
