"""Servo, plant and option overrides (the scenario's ``physics:`` block and ``timestep``,
``ppc_mujoco.spec.physics``) applied to the MJCF through MuJoCo's model editing API
(``MjSpec``): ``apply_physics`` edits the servos and joints, ``apply_options`` the model's
``<option>``s and reports each one in force, the model's or overridden. The MJCF file is
never copied or rewritten as text.
"""

from __future__ import annotations

import math
from typing import Optional

import mujoco
import numpy as np

from ..errors import ScenarioError
from ..spec.physics import NO_SPLIT_RK4, PhysicsFile, as_list, as_pairs

__all__ = ["apply_physics", "apply_options", "INTEGRATORS", "STEPPED_AS"]

#: MuJoCo's integrators by name (``physics.integrator`` takes all but ``rk4``).
INTEGRATORS = {"euler": mujoco.mjtIntegrator.mjINT_EULER, "rk4": mujoco.mjtIntegrator.mjINT_RK4,
               "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT, "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST}
#: The integrator a model's own is stepped as, where they differ, and why.
STEPPED_AS = {"rk4": ("euler", NO_SPLIT_RK4)}


def _per_joint(value, n: int, key: str, src) -> list:
    """Broadcast a scalar (or a single pair) to ``n`` joints; check a list's length."""
    pairs = key in ("forcerange", "ctrlrange")
    items = as_pairs(value) if pairs else as_list(value)
    if len(items) == 1:
        return items * n
    if len(items) != n:
        raise ScenarioError(f"{len(items)} values for {n} joints (give one, or one per joint)", path=src, key=f"physics.{key}")
    return items


def apply_physics(spec: mujoco.MjSpec, physics: PhysicsFile, *, joints: list[str], actuators: list,
                  timestep: float, base: mujoco.MjModel, src: Optional[str] = None) -> None:
    """Edit ``spec`` in place.

    Args:
      joints: ``(n,)`` names of the controlled joints; actuators: ``(n,)`` their velocity
        servos (``MjsActuator`` elements of ``spec``).
      timestep: physics timestep [s] (for ``command_delay``).
      base: the model compiled without overrides (current body masses).
    """
    n = len(joints)
    acts = list(actuators)
    jnts = [spec.joint(j) for j in joints]
    if physics.kv is not None:
        for a, kv in zip(acts, _per_joint(physics.kv, n, "kv", src)):
            a.gainprm[0] = kv
            a.biasprm[2] = -kv
    if physics.forcerange is not None:
        for a, r in zip(acts, _per_joint(physics.forcerange, n, "forcerange", src)):
            a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            a.forcerange = list(r)
    if physics.ctrlrange is not None:
        for a, r in zip(acts, _per_joint(physics.ctrlrange, n, "ctrlrange", src)):
            a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            a.ctrlrange = list(r)
    if physics.damping is not None:
        for j, v in zip(jnts, _per_joint(physics.damping, n, "damping", src)):
            j.damping[0] = v
    if physics.frictionloss is not None:
        for j, v in zip(jnts, _per_joint(physics.frictionloss, n, "frictionloss", src)):
            j.frictionloss = v
    for name, mass in (physics.masses or {}).items():
        body = spec.body(name)
        bid = mujoco.mj_name2id(base, mujoco.mjtObj.mjOBJ_BODY, name)
        if body is None or bid <= 0:
            bodies = ", ".join(mujoco.mj_id2name(base, mujoco.mjtObj.mjOBJ_BODY, b) for b in range(1, base.nbody))
            raise ScenarioError(f"no body {name!r} in the model; bodies: {bodies}", path=src, key=f"physics.masses.{name}")
        current = float(base.body_mass[bid])
        if not current > 0:
            raise ScenarioError(f"body {name!r} has no mass to scale", path=src, key=f"physics.masses.{name}")
        scale = mass / current
        if body.explicitinertial:
            body.mass = mass
            body.inertia = np.asarray(body.inertia) * scale
            body.fullinertia = np.asarray(body.fullinertia) * scale
        else:
            for g in body.geoms:
                if math.isnan(g.mass):
                    g.density = g.density * scale
                else:
                    g.mass = g.mass * scale
    if physics.command_delay > 0:
        steps = physics.command_delay / timestep
        if abs(steps - round(steps)) > 1e-6:
            raise ScenarioError(
                f"{physics.command_delay:g} s is not a whole multiple of timestep ({timestep:g} s)",
                path=src, key="physics.command_delay",
            )
        for a in acts:
            a.nsample = int(round(steps))
            a.delay = physics.command_delay


def apply_options(spec: mujoco.MjSpec, physics: PhysicsFile, *, timestep: Optional[float]) -> dict[str, dict]:
    """Set the overridden options on ``spec``; ``{option: {"value": in force, "model": the
    model's, "overridden": bool}}`` for timestep, integrator, gravity and contacts. A model's
    RK4 is set to Euler, what the loop's split step integrates it by (``STEPPED_AS``): the
    value in force then differs from the model's without being overridden."""
    opt = spec.option
    contact_bit = int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    names = {int(v): k for k, v in INTEGRATORS.items()}
    model_integrator = names.get(int(opt.integrator), str(opt.integrator))
    model = {
        "timestep": float(opt.timestep),
        "integrator": model_integrator,
        "gravity": [float(g) for g in opt.gravity],
        "contacts": not (int(opt.disableflags) & contact_bit),
    }
    asked = {"timestep": timestep, "integrator": physics.integrator,
             "gravity": list(physics.gravity) if physics.gravity is not None else None, "contacts": physics.contacts}
    stepped = STEPPED_AS[model_integrator][0] if model_integrator in STEPPED_AS else None
    integrator = physics.integrator or stepped
    in_force = {**asked, "integrator": integrator}
    if timestep is not None:
        opt.timestep = timestep
    if integrator is not None:
        opt.integrator = INTEGRATORS[integrator]
    if physics.gravity is not None:
        opt.gravity = list(physics.gravity)
    if physics.contacts is not None:
        opt.disableflags = (int(opt.disableflags) & ~contact_bit) | (0 if physics.contacts else contact_bit)
    return {k: {"value": in_force[k] if in_force[k] is not None else v, "model": v,
                "overridden": asked[k] is not None and asked[k] != v} for k, v in model.items()}
