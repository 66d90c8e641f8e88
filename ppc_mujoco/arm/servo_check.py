"""Can the velocity servos do what the controller asks? Checked at the start pose, before
the run (``validate`` and the summary list the warnings):

* **stability** of the servos' velocity loop under the model's integrator and timestep: a
  servo of gain ``kv`` (gear ``g``) is a damping ``kv g²`` on its joint that MuJoCo's explicit
  Euler does not treat implicitly, so the joint velocity follows ``v ← v (1 − h λ)`` with ``λ``
  the largest eigenvalue of ``M⁻¹ D`` (``M`` the joint-space inertia, ``D`` the servos'
  damping): past ``h λ = 2`` it diverges, past 1 it overshoots and alternates sign every step
  (chatter between the force limits). The implicit integrators (``implicit``,
  ``implicitfast``) include it and are stable. (A model's RK4 is stepped by Euler,
  ``arm.physics.STEPPED_AS``, and is judged as Euler: RK4's own limit, 2.785, would claim a
  stability the split step does not have);
* **force range** against the load at the start: the gravity and bias forces the servo must
  hold (``qfrc_bias`` at rest) against its force limit;
* **lag** from the joint's own damping and friction: at steady speed the servo gives
  ``kv/(kv + damping)`` of the command, and loses ``frictionloss/kv`` [rad/s].
"""

from __future__ import annotations

import mujoco
import numpy as np

from .model import Arm

__all__ = ["servo_warnings", "euler_stability", "force_limits", "LAG_SHARE"]

#: A steady velocity deficit above this share of the command is warned of.
LAG_SHARE = 0.05
#: The stability limit of ``h λ`` for a real eigenvalue, by explicit integrator stepped.
STABLE = {int(mujoco.mjtIntegrator.mjINT_EULER): ("euler", 2.0)}


def _kv(model: mujoco.MjModel, a: int) -> float:
    """The velocity gain of servo ``a`` in joint units: ``−biasprm[2] · gear²``."""
    return float(-model.actuator_biasprm[a, 2]) * float(model.actuator_gear[a, 0]) ** 2


def force_limits(arm: Arm) -> np.ndarray:
    """``(n,)`` each servo's joint-force limit [N m] (``inf`` without ``forcelimited``)."""
    model = arm.model
    out = np.full(len(arm.actuator_ids), np.inf)
    for i, a in enumerate(arm.actuator_ids):
        if model.actuator_forcelimited[a]:
            out[i] = float(np.max(np.abs(model.actuator_forcerange[a]))) * abs(float(model.actuator_gear[a, 0]))
    return out


def euler_stability(arm: Arm, q0: np.ndarray) -> tuple[float, int]:
    """``(h λ, i)``: the largest step factor of the servos' velocity loop at ``q0`` and the
    controlled joint (index in ``q``) that its mode moves most."""
    model = arm.model
    data = arm.scratch()
    arm.reset(data, q0)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    try:
        mujoco.mj_fullM(model, data, full)  # MuJoCo 4.2
    except TypeError:
        mujoco.mj_fullM(model, full, data.qM)  # earlier: the sparse matrix itself
    damping = np.zeros(model.nv)
    for i, a in enumerate(arm.actuator_ids):
        damping[arm.dof_adr[i]] += _kv(model, int(a))
    eig, vec = np.linalg.eig(np.linalg.solve(full, np.diag(damping)))
    k = int(np.argmax(eig.real))
    mode = np.abs(vec[arm.dof_adr, k])
    return float(model.opt.timestep * eig[k].real), int(np.argmax(mode))


def servo_warnings(arm: Arm, q0: np.ndarray) -> list[str]:
    """One sentence per problem found (see the module); none for a model without servos."""
    model = arm.model
    if not len(arm.actuator_ids):
        return []
    out = []
    integrator = int(model.opt.integrator)
    if integrator in STABLE:
        name, limit = STABLE[integrator]
        factor, i = euler_stability(arm, q0)
        if factor > 1.0:
            what = ("diverges" if factor > limit else
                    "overshoots and changes sign every step: the servo chatters (between its force limits if it has them)")
            out.append(f"servo on joint '{arm.joint_names[i]}': h·kv/M = {factor:.3g} at the start pose (timestep "
                       f"{model.opt.timestep:g} s, {name} integrator, stable below {limit:g}, smooth below 1): its velocity "
                       f"loop {what}; physics: {{integrator: implicitfast}} treats the servo implicitly (or lower kv or the timestep)")
    limits = force_limits(arm)
    data = arm.scratch()
    arm.reset(data, q0)
    mujoco.mj_forward(model, data)
    for i, a in enumerate(arm.actuator_ids):
        dof = int(arm.dof_adr[i])
        joint = arm.joint_names[i]
        load = float(data.qfrc_bias[dof]) - float(data.qfrc_passive[dof])
        if abs(load) > limits[i]:
            out.append(f"servo on joint '{joint}': the load at the start pose (gravity and bias, {abs(load):.3g} N m) is "
                       f"over its force limit {limits[i]:.3g} N m: the joint sags whatever the command")
        kv, damp, friction = _kv(model, int(a)), float(model.dof_damping[dof]), float(model.dof_frictionloss[dof])
        if kv > 0 and damp / (kv + damp) > LAG_SHARE:
            out.append(f"servo on joint '{joint}': kv {kv:g} against the joint's damping {damp:g} gives only "
                       f"{kv / (kv + damp):.0%} of the commanded speed at steady state (a lag the controller must "
                       "absorb); a larger kv follows closer")
        if kv > 0 and friction / kv > 0.01:
            out.append(f"servo on joint '{joint}': frictionloss {friction:g} N m costs {friction / kv:.3g} rad/s of the "
                       f"command at kv {kv:g}")
    return out
