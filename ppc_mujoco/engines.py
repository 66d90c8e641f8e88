"""Engines: the MuJoCo physics loop and the ideal kinematic integrator.

Both run the same controller code on the same scenario and fill the same ``StepLog``;
sinks (MCAP, Rerun) receive it in blocks while the run goes on, so a run stopped early
still leaves every step recorded.

* ``mujoco``: per control step ``mj_step1`` (positions and sensors at time t) → read
  ``q``, ``q̇``, the site position ``x`` → controller → ``data.ctrl`` → ``mj_step2``; then
  ``substeps − 1`` further ``mj_step`` with the command held.
* ``kinematic``: the paper's ideal plant ``q̇ = u``. With ``u`` held over the control
  period T (zero-order hold) the exact solution is ``q(t+T) = q(t) + T u``; ``x`` is the
  model's site position at ``q`` (``mj_kinematics``), i.e. ``f(q; φ)`` with the true φ.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, replace
from typing import Iterable, Optional, Protocol

import mujoco
import numpy as np

from .controllers import Controller, get_controller_class
from .errors import ControllerFault, ModelError, RecordingError, ScenarioError
from .kinematics import get_kinematics
from .model import Arm, load_arm
from .scenario import Scenario
from .signals import deferred_signals
from .sensing import Measurement

__all__ = ["Event", "StepLog", "RunResult", "Sink", "simulate", "prepare"]

#: Steps handed to the sinks at a time.
BLOCK = 1000

#: Fields of a control step, in the order of the MCAP message (the data contract).
STEP_FIELDS = ("t", "q", "qdot", "x", "x_d", "xdot_d", "e", "delta", "kappa", "u", "phi_hat", "lyapunov",
               "tau", "q_true", "x_true", "e_true")


@dataclass(frozen=True)
class Event:
    """Something that happened during a run: ``kind`` is a short tag
    (``bound_crossed``, ``bound_reentered``, ``run_stopped``, ``singular_jacobian``,
    ``singular_released``, ``phi_projected``, ``phi_released``, ``non_finite``,
    ``interrupted``), ``message`` a sentence for people."""

    t: float
    kind: str
    message: str

    def __post_init__(self):
        object.__setattr__(self, "t", float(self.t))


class StepLog:
    """Preallocated columns, one row per control step.

    Shapes (N rows): ``t (N,)``, ``q qdot u tau q_true (N, n)``, ``x x_d xdot_d e delta
    kappa x_true e_true (N, m)``, ``phi_hat (N, p)``, ``lyapunov (N,)``.

    ``q``, ``x``, ``e`` are what the controller saw (after ``sensing``); ``q_true``,
    ``x_true``, ``e_true`` are the plant's (equal to them when sensing is ideal).
    ``tau`` is the servo force ``data.actuator_force`` over the step from t (0 under the kinematic
    engine, which has no actuator, and at a step where the run stopped before applying u).
    """

    def __init__(self, n_rows: int, n: int, m: int, p: int):
        self.capacity = n_rows
        self.count = 0
        z = np.zeros
        self.t = z(n_rows)
        self.q = z((n_rows, n))
        self.qdot = z((n_rows, n))
        self.x = z((n_rows, m))
        self.x_d = z((n_rows, m))
        self.xdot_d = z((n_rows, m))
        self.e = z((n_rows, m))
        self.delta = z((n_rows, m))
        self.kappa = z((n_rows, m))
        self.u = z((n_rows, n))
        self.phi_hat = z((n_rows, p))
        self.lyapunov = z(n_rows)
        self.tau = z((n_rows, n))
        self.q_true = z((n_rows, n))
        self.x_true = z((n_rows, m))
        self.e_true = z((n_rows, m))

    def column(self, name: str) -> np.ndarray:
        """The filled rows of one column."""
        return getattr(self, name)[: self.count]

    def columns(self, start: int = 0, stop: Optional[int] = None) -> dict[str, np.ndarray]:
        stop = self.count if stop is None else stop
        return {f: getattr(self, f)[start:stop] for f in STEP_FIELDS}


@dataclass
class RunContext:
    """Everything about a run that is fixed before its first step."""

    scenario: Scenario
    arm: Arm
    controller: Controller
    phi_true: np.ndarray
    param_names: tuple[str, ...]
    t: np.ndarray  # (N,) control instants [s]
    x_d: np.ndarray  # (N, m)
    xdot_d: np.ndarray  # (N, m)
    upper: Optional[np.ndarray] = None  # (N, m) bound above e [m]: e < upper
    lower: Optional[np.ndarray] = None  # (N, m) bound below e [m] (magnitude): -lower < e
    unidentifiable: tuple[str, ...] = ()  # offsets the kinematics cannot estimate (mjcf)


@dataclass
class RunResult:
    """The outcome of a run.

    Attributes:
      status: ``completed`` (all steps run), ``stopped`` (by the scenario's rule or a
        fault) or ``interrupted`` (a signal).
      success: ``status == "completed"``.
    """

    context: RunContext
    log: StepLog
    events: list[Event]
    status: str
    message: str
    wall_time: float

    @property
    def success(self) -> bool:
        return self.status == "completed"

    @property
    def scenario(self) -> Scenario:
        return self.context.scenario


class Sink(Protocol):
    def begin(self, ctx: RunContext) -> None: ...
    def write(self, log: StepLog, start: int, stop: int) -> None: ...
    def event(self, ev: Event) -> None: ...
    def end(self, result: RunResult) -> None: ...


def prepare(scenario: Scenario, *, arm: Optional[Arm] = None, desired: Optional[tuple[np.ndarray, np.ndarray]] = None) -> RunContext:
    """Compile the model, build the controller and check the start (``|e(0)| < Δ``, ``Ĵ``
    invertible). Raises ``ScenarioError`` naming the key on any problem.

    ``arm``: an already compiled arm for this scenario's model, joints and site (a batch
    of runs shares one; its servo gains may differ from the scenario's ``kv``); ``desired``:
    ``(x_d, ẋ_d)`` already evaluated at this scenario's control instants."""
    arm = load_arm(scenario) if arm is None else arm
    src = str(scenario.source_path) if scenario.source_path else None
    cls = get_controller_class(scenario.controller_name)
    kin_name = getattr(scenario.controller_params, "kinematics", None)
    context = replace(scenario.control_context(), joint_range=arm.joint_range())
    unidentifiable: tuple[str, ...] = ()
    if kin_name is not None:
        try:
            kin = get_kinematics(kin_name, arm)
        except ModelError as exc:
            raise ScenarioError(f"{arm.path.name}: {exc}", path=src, key="controller.kinematics") from None
        phi_true = arm.true_parameters(kin)
        names = kin.param_names
        if kin.needs_model:
            context = replace(context, kinematics=kin)
            unidentifiable = tuple(getattr(kin, "unidentifiable", ()))
            try:
                cls.check_context(scenario.controller_params, context)
            except ValueError as exc:
                raise ScenarioError(f"{exc} (kinematics {kin_name} of {arm.path.name})", path=src, key="controller") from None
    else:
        phi_true, names = np.zeros(0), ()
    controller = cls(scenario.controller_params, context)
    n = scenario.n_steps
    t = np.arange(n) * scenario.control_period
    x_d, xdot_d = scenario.trajectory.evaluate(t) if desired is None else desired
    bounds = scenario.performance
    upper, lower = bounds.upper_at(t), bounds.lower_at(t)

    data = mujoco.MjData(arm.model)
    data.qpos[arm.qpos_adr] = scenario.q0
    mujoco.mj_kinematics(arm.model, data)
    x0 = arm.site_position(data).copy()
    if kin_name is not None:
        f0 = kin.forward(scenario.q0, phi_true)
        if np.max(np.abs(f0 - x0)) > 1e-6:
            raise ScenarioError(
                f"the site of {arm.path.name} at q0 is {x0.tolist()} but {kin_name} with the model's "
                f"lengths {phi_true.tolist()} gives {f0.tolist()}: the model does not have this kinematic structure "
                "(base at the origin, joints about the task plane's normal)",
                path=src, key="controller.kinematics",
            )
    try:
        controller.initial_check(scenario.q0, x0, x_d[0])
    except ScenarioError as exc:
        raise ScenarioError(exc.message, path=src, key=exc.key or "q0") from None
    except ValueError as exc:
        raise ScenarioError(str(exc), path=src, key="q0") from None
    return RunContext(scenario, arm, controller, phi_true, names, t, x_d, xdot_d, upper, lower, unidentifiable)


def bound_events(t: float, e, bound, now_out, before) -> list[Event]:
    """The events of the axes whose inside/outside state changed at ``t``: crossings
    first, then re-entries. ``e``, ``bound`` (the active bound, by sign), ``now_out`` and
    ``before`` are per axis (arrays or tuples); shared by the general and fused loops."""
    crossed = [Event(t, "bound_crossed", f"|e_{i + 1}| = {abs(e[i]):.5g} m >= Delta_{i + 1} = {bound[i]:g} m at t = {t:.4f} s")
               for i in range(len(e)) if now_out[i] and not before[i]]
    back = [Event(t, "bound_reentered", f"|e_{i + 1}| = {abs(e[i]):.5g} m back inside Delta_{i + 1} = {bound[i]:g} m at t = {t:.4f} s")
            for i in range(len(e)) if before[i] and not now_out[i]]
    return crossed + back


def stop_message(t: float) -> str:
    return f"bound crossed at t = {t:.4f} s (on_violation: stop)"


def _begin_sinks(sinks: list[Sink], ctx: RunContext) -> None:
    """``begin`` every sink; an output that cannot be created is a ``RecordingError``."""
    with deferred_signals():
        for s in sinks:
            try:
                s.begin(ctx)
            except OSError as exc:
                where = getattr(exc, "filename", None) or getattr(s, "path", "")
                raise RecordingError(f"cannot write {where}: {exc.strerror or exc}") from None


def _controller_events(controller: Controller, t: float, emit) -> None:
    """Move what the controller reported during its last ``compute`` to the run's events."""
    pending = getattr(controller, "pending_events", None)
    if pending:
        for kind, message in pending:
            emit(Event(t, kind, message))
        pending.clear()


def simulate(scenario: Scenario, *, sinks: Iterable[Sink] = (), progress=None, fused: bool = True) -> RunResult:
    """Run ``scenario`` with its engine; feed every step to ``sinks`` in blocks.

    ``progress``, if given, is called with the number of steps done after each block.
    With ``fused`` (the default) a controller that has a fused law (``Controller.fused_law``)
    runs in ``fused_loop.run_fused``, the same steps without a NumPy call per step;
    ``fused=False`` forces the general loop below (the reference it is tested against).
    A ``KeyboardInterrupt`` (SIGINT, or SIGTERM turned into one by the CLI) ends the run
    cleanly: the sinks receive every finished step and an ``interrupted`` event.
    """
    ctx = prepare(scenario)
    sinks = list(sinks)
    _begin_sinks(sinks, ctx)
    arm, model = ctx.arm, ctx.arm.model
    data = mujoco.MjData(model)
    data.qpos[arm.qpos_adr] = scenario.q0
    controller = ctx.controller
    controller.reset()
    sensors = Measurement(scenario.sensing)
    sensors.reset()
    n_steps = len(ctx.t)
    n, m = len(scenario.joints), len(scenario.task_axes)
    log = StepLog(n_steps, n, m, len(ctx.phi_true) if len(ctx.phi_true) else len(controller.signals()["phi_hat"]))
    events: list[Event] = []
    upper, lower = ctx.upper, ctx.lower
    phi_true = ctx.phi_true
    qadr, dadr, act = arm.qpos_adr, arm.dof_adr, arm.actuator_ids
    site, axes = arm.site_id, arm.task_axes
    extra = scenario.substeps - 1
    T = scenario.control_period
    physics = scenario.engine == "mujoco"
    outside = np.zeros(m, dtype=bool)
    status, message = "completed", f"ran {n_steps} steps"
    flushed = 0

    # Sink calls never see a signal halfway: it is delivered when the call is done.
    def emit(ev: Event) -> None:
        with deferred_signals():
            events.append(ev)
            for s in sinks:
                s.event(ev)

    def flush(upto: int) -> None:
        nonlocal flushed
        if upto > flushed:
            with deferred_signals():
                for s in sinks:
                    s.write(log, flushed, upto)
                flushed = upto
            if progress is not None:
                progress(upto)

    q_ideal = scenario.q0.astype(float).copy()
    law = controller.fused_law() if fused and n == m == 2 and scenario.sensing is None else None
    wall0 = _time.perf_counter()
    k = 0
    try:
        if law is not None:
            from .fused_loop import run_fused

            status, message = run_fused(ctx, data, log, law, emit, flush, BLOCK)
        for k in range(n_steps if law is None else 0):
            t = ctx.t[k]
            if physics:
                mujoco.mj_step1(model, data)
                qdot = data.qvel[dadr]
            else:
                data.qpos[qadr] = q_ideal
                mujoco.mj_kinematics(model, data)
            q_true = data.qpos[qadr]
            x_true = data.site_xpos[site, axes]
            q, x = sensors.measure(k, q_true, x_true)
            x_d, xdot_d = ctx.x_d[k], ctx.xdot_d[k]
            e = x_d - x
            e_true = x_d - x_true
            try:
                u = controller.compute(t, q, x, x_d, xdot_d)
            except ControllerFault as fault:
                _controller_events(controller, t, emit)
                emit(Event(t, fault.kind, str(fault)))
                status, message = "stopped", str(fault)
                break
            if controller.pending_events:
                _controller_events(controller, t, emit)
            if not np.all(np.isfinite(u)):
                emit(Event(t, "non_finite", f"non-finite command u = {u.tolist()} at t = {t:.4f} s"))
                status, message = "stopped", f"non-finite command at t = {t:.4f} s"
                break
            sig = controller.signals()
            log.t[k] = t
            log.q[k] = q
            log.qdot[k] = qdot if physics else u
            log.x[k] = x
            log.x_d[k] = x_d
            log.xdot_d[k] = xdot_d
            log.e[k] = e
            delta = upper[k]
            log.delta[k] = delta
            log.kappa[k] = sig["kappa"]
            log.u[k] = u
            log.phi_hat[k] = sig["phi_hat"]
            log.lyapunov[k] = controller.lyapunov(e_true, phi_true)
            log.q_true[k] = q_true
            log.x_true[k] = x_true
            log.e_true[k] = e_true
            log.count = k + 1

            e = e_true  # the bound is judged on the true error
            now_out = (e >= delta) | (e <= -lower[k])
            if np.any(now_out != outside):
                for ev in bound_events(t, e, np.where(e >= 0, delta, lower[k]), now_out, outside):
                    emit(ev)
                outside = now_out
                if now_out.any() and scenario.on_violation == "stop":
                    status, message = "stopped", stop_message(t)
                    emit(Event(t, "run_stopped", message))
                    break

            if physics:
                data.ctrl[act] = u
                mujoco.mj_step2(model, data)
                log.tau[k] = data.actuator_force[act]
                for _ in range(extra):
                    mujoco.mj_step(model, data)
                if data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
                    status, message = "stopped", f"MuJoCo reported unstable physics after t = {t:.4f} s"
                    emit(Event(t, "non_finite", message))
                    break
            else:
                q_ideal = q_ideal + T * u
            if log.count - flushed >= BLOCK:
                flush(log.count)
    except KeyboardInterrupt:
        status, message = "interrupted", f"interrupted after {log.count} steps"
    # Finalising: further signals are dropped, the recordings are being completed anyway.
    with deferred_signals(deliver=False):
        if status == "interrupted":
            t_last = float(log.t[log.count - 1]) if log.count else 0.0
            ev = Event(t_last, "interrupted", message)
            events.append(ev)
            for s in sinks:
                s.event(ev)
        wall = _time.perf_counter() - wall0
        if log.count > flushed:
            for s in sinks:
                s.write(log, flushed, log.count)
            flushed = log.count
        result = RunResult(ctx, log, events, status, message, wall)
        for s in sinks:
            s.end(result)
    return result
