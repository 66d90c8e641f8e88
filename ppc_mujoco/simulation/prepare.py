"""Everything about a run that is fixed before its first step: the compiled arm, the
scenario's values that come from the model (its timestep, a start from its keyframe, a
trajectory placed relative to the end effector's start), the kinematic structure the estimate
enters (with the model's true values), the controller's view of the arm (``Dims``), and the
checks of the start. Any problem is a ``ScenarioError`` naming the scenario file and the key.
"""

from __future__ import annotations

from dataclasses import dataclass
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
from ..spec.scenario import Scenario, check_controller

__all__ = ["RunSetup", "prepare"]


@dataclass(frozen=True)
class RunSetup:
    """A scenario made ready to run.

    Attributes:
      scenario, arm: the validated scenario (nothing pending) and its compiled model.
      controller: the registered controller class.
      kinematics: the chain the estimate enters, the parameters' names and true values.
      dims: what the controller knows of the arm.
      x0: ``(m,)`` the true end-effector position at ``q0`` [m].
      warnings: what may go wrong, said before the run (``arm.workspace``, ``arm.servo_check``):
        a start near a joint limit, a trajectory out of reach, a servo unstable under the
        integrator, too weak for the load or lagging.
    """

    scenario: Scenario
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


def _source(scenario: Scenario) -> Optional[str]:
    return str(scenario.source_path) if scenario.source_path else None


def resolve(scenario: Scenario, arm: Arm) -> Scenario:
    """``scenario`` with what the model gives filled in (``Scenario.pending``): its timestep
    (and the control period checked against it), ``q0`` from its keyframe or reference pose,
    trajectory points relative to the end effector's start."""
    if scenario.timing is None:
        scenario = scenario.with_timing(float(arm.model.opt.timestep))
    if scenario.start_q0 is None:
        scenario = scenario.with_q0(arm.start_q0())
    return scenario.with_start(arm.x0(scenario.q0))


def prepare(scenario: Scenario, *, arm: Optional[Arm] = None) -> RunSetup:
    """Compile the model (or use ``arm``, compiled for this scenario's ``arm_key``), resolve
    what the scenario takes from the model, build the kinematics, check the controller
    against the arm and the start (``|e_i(0)|`` inside its bound where the controller needs
    it, ``Ĵ`` invertible)."""
    src = _source(scenario)
    arm = load_arm(scenario) if arm is None else arm
    scenario = resolve(scenario, arm)
    cls = scenario.controller
    params = scenario.controller_params
    name = getattr(params, "kinematics", "mjcf")
    try:
        kin = arm_kinematics(name, arm, scenario.q0)
    except ModelError as exc:
        key = "task_axes" if isinstance(exc, TaskAxisError) else "controller.kinematics"
        raise ScenarioError(f"{arm.path.name}: {exc}", path=src, key=key) from None
    dims = Dims(n=len(scenario.joints), m=len(scenario.task_axes), p=len(kin.phi), period=scenario.control_period,
                param_names=kin.param_names, chain=kin.chain, joint_range=arm.joint_range())
    check_controller(cls, params, dims, src=src)
    x0 = arm.x0(scenario.q0)
    if cls.start_inside_bounds:
        _check_start(scenario, x0, src, _start_source(scenario, arm))
    try:
        cls.initial_check(params, dims, scenario.q0)
    except ScenarioError as exc:
        raise ScenarioError(exc.message + _start_source(scenario, arm), path=src, key=exc.key or "q0") from None
    servos = servo_warnings(arm, scenario.q0) if scenario.engine == "mujoco" else kinematic_limits_warning(arm)
    warnings = tuple(limit_warnings(arm, scenario.q0) + reach_warnings(arm, scenario.trajectory, scenario.duration) + servos)
    return RunSetup(scenario, arm, cls, kin, dims, x0, warnings)


def _start_source(scenario: Scenario, arm: Arm) -> str:
    """Where ``q0`` came from, when the scenario did not give it."""
    if scenario.keyframe is None:
        return ""
    q0 = "[" + ", ".join(f"{v:.6g}" for v in scenario.q0) + "]"
    if arm.keyframe >= 0:
        return f" (q0 = {q0} from keyframe {mujoco.mj_id2name(arm.model, mujoco.mjtObj.mjOBJ_KEY, arm.keyframe) or arm.keyframe!r})"
    return f" (q0 = {q0}, the model's reference pose: the scenario gives no q0 and the model has no keyframe)"


def _check_start(scenario: Scenario, x0: np.ndarray, src: Optional[str], source: str = "") -> None:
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
