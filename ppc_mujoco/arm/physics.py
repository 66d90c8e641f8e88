"""Servo and plant overrides (the scenario's ``physics:`` block, ``ppc_mujoco.spec.physics``)
applied to the MJCF through MuJoCo's model editing API: ``MjSpec.from_file`` → edit →
``compile``. The MJCF file is never copied or rewritten as text.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Optional

import mujoco
import numpy as np

from ..errors import ScenarioError
from ..spec.physics import PhysicsFile, as_list, as_pairs

__all__ = ["apply_physics", "compile_with_physics"]


def _per_joint(value, n: int, key: str, src) -> list:
    """Broadcast a scalar (or a single pair) to ``n`` joints; check a list's length."""
    pairs = key in ("forcerange", "ctrlrange")
    items = as_pairs(value) if pairs else as_list(value)
    if len(items) == 1:
        return items * n
    if len(items) != n:
        raise ScenarioError(f"{len(items)} values for {n} joints (give one, or one per joint)", path=src, key=f"physics.{key}")
    return items


def apply_physics(spec: mujoco.MjSpec, physics: PhysicsFile, *, joints: list[str], actuators: list[str],
                  timestep: float, base: mujoco.MjModel, src: Optional[str] = None) -> None:
    """Edit ``spec`` in place.

    Args:
      joints, actuators: ``(n,)`` names of the controlled joints and their velocity servos.
      timestep: physics timestep [s] (for ``command_delay``).
      base: the model compiled without overrides (current body masses).
    """
    n = len(joints)
    if any(a is None for a in actuators):
        raise ScenarioError("servo overrides need named actuators in the MJCF", path=src, key="physics")
    acts = [spec.actuator(a) for a in actuators]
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


def compile_with_physics(path: Path, physics: PhysicsFile, *, joints: list[str], actuators: list[str],
                         timestep: float, base: mujoco.MjModel, src: Optional[str] = None) -> mujoco.MjModel:
    """``MjSpec.from_file(path)`` → ``apply_physics`` → ``compile``; the timestep set."""
    spec = mujoco.MjSpec.from_file(str(path))
    spec.option.timestep = timestep
    apply_physics(spec, physics, joints=joints, actuators=actuators, timestep=timestep, base=base, src=src)
    try:
        model = spec.compile()
    except ValueError as exc:
        raise ScenarioError(f"the model does not compile with these overrides: {' '.join(str(exc).split())}",
                            path=src, key="physics") from None
    model.opt.timestep = timestep
    return model
