"""Everything about a run that is fixed before its first step: the compiled arm, the
scenario's values that come from the model (its timestep, a start from its keyframe, a
trajectory placed relative to the end effector's start), the kinematic structure the estimate
enters (with the model's true values), the controller's view of the arm (``Dims``), and the
checks of the start. Any problem is a ``ScenarioError`` naming the scenario file and the key.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Optional

import mujoco
import numpy as np

from ..arm.chain import ChainExtraction, TaskAxisError, arm_kinematics
from ..arm.model import Arm, load_arm
from ..arm.servo_check import servo_warnings
from ..arm.workspace import kinematic_limits_warning, limit_warnings, reach_warnings
from ..errors import ModelError, ScenarioError
from ..kernels import Controller, Dims
from ..maths.bounds import bound_ratio, upper_bound
from ..spec.scenario import Scenario, ScenarioKeys, check_controller, control_steps
from ..spec.sensing import SensingSpec
from ..spec.trajectories import Trajectory

__all__ = ["ResolvedScenario", "RunSetup", "prepare"]


@dataclass(frozen=True, kw_only=True)
class ResolvedScenario(ScenarioKeys):
    """A scenario with every value in force: the file's keys (``ScenarioKeys``) and what
    ``prepare`` took from the model when the file did not give it. Built once, by ``prepare``,
    from a ``Scenario`` and the compiled arm; what a run and its sinks read.

    Attributes (besides those of ``ScenarioKeys``):
      timestep: physics timestep [s] (the file's, else the model's ``<option timestep>``).
      control_period: control period T [s], a whole number of timesteps: u is held over it.
      q0: ``(n,)`` initial positions of the controlled joints [rad or m] (the file's, else
        from the keyframe or the reference pose).
      trajectory: the path, its points given as ``start + offset`` placed at the start.
      sensing: the measurement model (None: the controller sees the true x and q).
    """

    timestep: float
    control_period: float
    q0: np.ndarray
    trajectory: Trajectory
    sensing: Optional[SensingSpec] = None

    @property
    def substeps(self) -> int:
        """Physics steps per control step."""
        return int(round(self.control_period / self.timestep))

    @property
    def n_steps(self) -> int:
        """Number of control steps: t = 0, T, ..., strictly before ``duration``."""
        return control_steps(self.duration, self.control_period)

    @property
    def record_every(self) -> int:
        """The recordings hold the control steps ``k`` with ``k mod record_every = 0``
        (``output.every``, or ``output.period / control_period``; 1 by default)."""
        if self.output.every is not None:
            return int(self.output.every)
        if self.output.period is not None:
            return max(1, int(round(self.output.period / self.control_period)))
        return 1


@dataclass(frozen=True)
class RunSetup:
    """A scenario made ready to run.

    Attributes:
      scenario, arm: the scenario resolved against its compiled model, and the model.
      controller: the registered controller class.
      kinematics: the chain the estimate enters, the parameters' names and true values.
      dims: what the controller knows of the arm.
      x0: ``(m,)`` the true end-effector position at ``q0`` [m].
      warnings: what may go wrong, said before the run (``arm.workspace``, ``arm.servo_check``):
        a start near a joint limit, a trajectory out of reach, a servo unstable under the
        integrator, too weak for the load or lagging.
    """

    scenario: ResolvedScenario
    arm: Arm
    controller: type[Controller]
    kinematics: ChainExtraction
    dims: Dims
    x0: np.ndarray
    warnings: tuple[str, ...] = ()

    @property
    def param_names(self) -> tuple[str, ...]:
        return self.kinematics.param_names

    @property
    def phi_true(self) -> np.ndarray:
        return self.kinematics.phi

    @property
    def unidentifiable(self) -> tuple[str, ...]:
        return self.kinematics.notes

    @property
    def notes(self) -> tuple[str, ...]:
        """What was made of the model for the run (servos, held joints, options, start), and
        the offsets estimated as one sum."""
        return self.arm.notes + self.kinematics.merged_notes

    def with_duration(self, duration: float) -> RunSetup:
        """The same run ending at ``duration`` [s] (a re-run of a run a signal ended)."""
        return replace(self, scenario=replace(self.scenario, duration=duration))


def _source(scenario: ScenarioKeys) -> Optional[str]:
    return str(scenario.source_path) if scenario.source_path else None


def resolve(scenario: Scenario, arm: Arm) -> ResolvedScenario:
    """``scenario`` with what the model gives filled in: its timestep (and the control period
    checked against it), ``q0`` from its keyframe or reference pose, trajectory points
    relative to the end effector's start, the measurement model at the control period."""
    timestep, period = scenario.timing(float(arm.model.opt.timestep))
    q0 = scenario.q0.copy() if scenario.q0 is not None else np.asarray(arm.start_q0(), dtype=float).copy()
    return ResolvedScenario(**scenario.key_values(), timestep=timestep, control_period=period, q0=q0,
                            trajectory=scenario.placed_trajectory(arm.x0(q0)), sensing=scenario.measurement(period))


def prepare(scenario: Scenario, *, arm: Optional[Arm] = None) -> RunSetup:
    """Compile the model (or use ``arm``, compiled for this scenario's ``arm_key``), resolve
    what the scenario takes from the model (``ResolvedScenario``, built here once), build the
    kinematics, check the controller against the arm and the start (``|e_i(0)|`` inside its
    bound where the controller needs it, ``Ĵ`` invertible)."""
    src = _source(scenario)
    arm = load_arm(scenario) if arm is None else arm
    resolved = resolve(scenario, arm)
    cls = resolved.controller
    params = resolved.controller_params
    name = getattr(params, "kinematics", "mjcf")
    try:
        kin = arm_kinematics(name, arm, resolved.q0)
    except ModelError as exc:
        key = "task_axes" if isinstance(exc, TaskAxisError) else "controller.kinematics"
        raise ScenarioError(f"{arm.path.name}: {exc}", path=src, key=key) from None
    dims = Dims(n=len(resolved.joints), m=len(resolved.task_axes), p=len(kin.phi), period=resolved.control_period,
                param_names=kin.param_names, chain=kin.chain, joint_range=arm.joint_range())
    check_controller(cls, params, dims, src=src)
    x0 = arm.x0(resolved.q0)
    if cls.start_inside_bounds:
        _check_start(resolved, x0, src, _start_source(resolved, arm))
    try:
        cls.initial_check(params, dims, resolved.q0)
    except ScenarioError as exc:
        raise ScenarioError(exc.message + _start_source(resolved, arm), path=src, key=exc.key or "q0") from None
    servos = servo_warnings(arm, resolved.q0) if resolved.engine == "mujoco" else kinematic_limits_warning(arm)
    warnings = tuple(limit_warnings(arm, resolved.q0) + reach_warnings(arm, resolved.trajectory, resolved.duration) + servos)
    return RunSetup(resolved, arm, cls, kin, dims, x0, warnings)


def _start_source(scenario: ResolvedScenario, arm: Arm) -> str:
    """Where ``q0`` came from, when the scenario did not give it."""
    if scenario.keyframe is None:
        return ""
    q0 = "[" + ", ".join(f"{v:.6g}" for v in scenario.q0) + "]"
    if arm.keyframe >= 0:
        return f" (q0 = {q0} from keyframe {mujoco.mj_id2name(arm.model, mujoco.mjtObj.mjOBJ_KEY, arm.keyframe) or arm.keyframe!r})"
    return f" (q0 = {q0}, the model's reference pose: the scenario gives no q0 and the model has no keyframe)"


def _check_start(scenario: ResolvedScenario, x0: np.ndarray, src: Optional[str], source: str = "") -> None:
    """``|e_i(0)|`` strictly inside the bound: the barrier is undefined on it and beyond."""
    bounds = scenario.bounds
    x_d0, _ = scenario.trajectory.evaluate(0.0)
    e0 = np.asarray(x_d0) - x0
    for i, e in enumerate(e0):
        upper = upper_bound(0.0, bounds.rho0[i], bounds.rho_inf[i], bounds.rate[i])
        lower = bounds.lower[i] * upper
        if bound_ratio(e, upper, lower) >= 1.0:
            bound = upper if e >= 0 else lower
            side = (f"the bound bounds.Delta[{i}]" if not bounds.time_varying and bounds.symmetric
                    else f"the upper bound [{i}]" if e >= 0 else f"the lower bound [{i}]")
            raise ScenarioError(
                f"|e_{i + 1}(0)| = {abs(e):.6g} m is not inside {side} = {bound:g} m "
                f"(outside by {abs(e) - bound:.3g} m){source}: the barrier gain of eq. 7 is undefined; "
                "start closer to x_d(0) (center: start + [...] places the trajectory there) or widen the bound",
                path=src, key="q0",
            )
