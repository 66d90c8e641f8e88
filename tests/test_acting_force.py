"""The two joint forces of the record: ``tau_servo`` (the velocity servo's ``kv (u − q̇)`` at
the start of a step) and ``tau_acting`` (the force that acts over the step). Under the
implicit-fast integrator MuJoCo integrates the servo's velocity dependence implicitly, so
the force that moves the arm is ``kv (u − q̇(t + h))``, not ``kv (u − q̇(t))``: the replay
below applies each logged force as a plain generalised force to the arm with its actuators
switched off, under explicit Euler, from each recorded state, and only ``tau_acting`` gives
back the recorded next state."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from ppc_mujoco.arm.model import load_arm
from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.spec.variants import variant

from .conftest import SCENARIOS

PAPER = SCENARIOS / "paper.yaml"


def replay(scenario, log, force: str) -> tuple[np.ndarray, np.ndarray]:
    """Step a copy of the run's model with the actuators off and explicit Euler from each
    recorded ``(q_true, qdot)``, the logged ``force`` applied as ``qfrc_applied``; returns the
    joint velocities and angles one step later ``(N - 1, n)``."""
    arm = load_arm(scenario)
    model = arm.model
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_ACTUATION
    assert np.all(model.dof_damping == 0)  # Euler would treat damping implicitly
    data = mujoco.MjData(model)
    q, qdot, tau = log.column("q_true"), log.column("qdot"), log.column(force)
    v_next, q_next = np.zeros_like(qdot[1:]), np.zeros_like(q[1:])
    for k in range(len(q) - 1):
        mujoco.mj_resetData(model, data)
        data.qpos[arm.qpos_adr] = q[k]
        data.qvel[arm.dof_adr] = qdot[k]
        data.qfrc_applied[arm.dof_adr] = tau[k]
        mujoco.mj_step(model, data)
        v_next[k] = data.qvel[arm.dof_adr]
        q_next[k] = data.qpos[arm.qpos_adr]
    return v_next, q_next


@pytest.mark.parametrize("overrides", [{}, {"physics.forcerange": [-2.0, 2.0]}], ids=["free", "torque_limit"])
def test_the_acting_force_replays_the_recorded_motion_and_the_servo_force_does_not(overrides):
    scenario = variant(PAPER, {"duration": 0.3, **overrides})
    log = simulate(scenario).kept_log()
    qdot, q = log.column("qdot"), log.column("q_true")
    v, qn = replay(scenario, log, "tau_acting")
    scale = np.abs(qdot).max()
    np.testing.assert_allclose(v, qdot[1:], rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(qn, q[1:], rtol=0, atol=1e-12)
    v_servo, _ = replay(scenario, log, "tau_servo")
    assert np.abs(v_servo - qdot[1:]).max() > 100 * np.abs(v - qdot[1:]).max() + 1e-3 * scale
    tau_servo, tau_acting = log.column("tau_servo"), log.column("tau_acting")
    if not overrides:
        # without a clamp: the acting force is the servo law at the end-of-step velocity
        kv = load_arm(scenario).model.actuator_gainprm[:, 0]
        np.testing.assert_allclose(tau_acting[:-1], kv * (log.column("u")[:-1] - qdot[1:]), rtol=1e-9, atol=1e-9)
        # and far smaller than the start-of-step force (M + h kv)/M ~ 6 and 18 times here
        ratio = np.sqrt(np.mean(tau_servo**2, axis=0) / np.mean(tau_acting**2, axis=0))
        assert np.all(ratio > 3), ratio


def test_the_metrics_are_the_figures_of_the_logged_forces():
    r = simulate(variant(PAPER, {"duration": 0.5, "control_period": 0.002}))
    log, m = r.kept_log(), r.metrics
    for name in ("tau_servo", "tau_acting"):
        tau = log.column(name)
        np.testing.assert_allclose(getattr(m, f"{name}_peak"), np.abs(tau).max(axis=0), rtol=1e-15)
        np.testing.assert_allclose(getattr(m, f"{name}_rms"), np.sqrt(np.mean(tau**2, axis=0)), rtol=1e-12)
    u = log.column("u")
    np.testing.assert_allclose(m.chatter, np.sqrt(np.mean(np.sum(np.diff(u, axis=0) ** 2, axis=1))), rtol=1e-12)
    np.testing.assert_allclose(m.kappa_e_peak, np.abs(log.column("kappa") * log.column("e")).max(axis=0), rtol=1e-15)
    assert 0 < m.feedback_effort < m.effort
    kin = simulate(variant(PAPER, {"duration": 0.1, "engine": "kinematic"})).kept_log()
    assert np.all(kin.column("tau_acting") == 0) and np.all(kin.column("tau_servo") == 0)


def test_the_acting_force_above_its_clamp_is_the_servo_s_implicit_velocity_term():
    """``tau_acting`` (``M Δq̇/h + bias − passive``) peaks at 1.07 N·m under a ±1 N·m clamp
    (``servo_kv_points``, row ``tau_max 1``). Under the implicit-fast integrator the servo acts
    with the velocity at the *end* of the step, ``kv (u − q̇(t + h)) = tau_servo − kv Δq̇``,
    while ``forcerange`` clamps ``tau_servo = kv (u − q̇(t))``, the force at its start. On a
    step where ``tau_servo`` is clamped MuJoCo drops the velocity term and the two are equal; on
    a step just inside the clamp the implicit term carries the acting force past it. Nothing
    else acts (no joint limits, contacts or damping in the model)."""
    sc = variant(PAPER, {"physics.forcerange": [-1.0, 1.0], "duration": 5.0,
                                                     "on_violation": "stop"})
    run = simulate(sc, keep_log=True)
    log = run.kept_log()
    qdot, tau_servo, tau_acting = log.column("qdot"), log.column("tau_servo"), log.column("tau_acting")
    kv = np.array([2000.0, 600.0])  # models/two_link.xml
    implicit = -kv * np.diff(qdot, axis=0)  # − kv (q̇(t + h) − q̇(t)) of each step but the last
    clamped = np.abs(tau_servo[:-1]) >= 1.0 - 1e-12
    assert clamped.any() and (~clamped).any()
    np.testing.assert_allclose(tau_acting[:-1][clamped], tau_servo[:-1][clamped], rtol=0, atol=1e-9)
    np.testing.assert_allclose(tau_acting[:-1][~clamped], (tau_servo[:-1] + implicit)[~clamped], rtol=0, atol=1e-9)
    peak = np.unravel_index(np.argmax(np.abs(tau_acting[:-1])), tau_acting[:-1].shape)
    assert abs(tau_acting[peak]) == pytest.approx(1.0712, abs=1e-4) and not clamped[peak]  # joint 1 at t = 4.317 s

