"""Servo and plant overrides (the scenario's ``physics:`` block), applied to the MJCF
through MuJoCo's model editing API: ``MjSpec.from_file`` → edit → ``compile``. The MJCF
file is never copied or rewritten as text.

Every override is optional and off by default; the MJCF's own values (its servo ``kv``,
its masses) are the inherent physics. Per-joint values are given in the order of the
scenario's ``joints`` (a single number applies to every joint):

* ``kv`` [N m s/rad]: velocity-servo gain, force ``kv (ctrl − q̇)``;
* ``forcerange`` [N m]: torque limit ``[lo, hi]`` (or one pair per joint); the servo
  force is clamped to it (``forcelimited``);
* ``ctrlrange`` [rad/s]: command limit, ``ctrl`` clamped to it (``ctrllimited``);
* ``damping`` [N m s/rad] and ``frictionloss`` [N m] of each joint;
* ``masses`` [kg]: ``{body: total mass}``; the body's geoms (or its explicit inertial)
  are scaled so that the compiled body mass is this, keeping the shape of the inertia;
* ``command_delay`` [s]: the servo applies the command ``command_delay`` late, through
  MuJoCo's actuator history buffer (``nsample``, ``delay``); a whole multiple of the
  physics timestep.

Only the ``mujoco`` engine has servos, so these change nothing under ``--engine kinematic``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Optional, Union

import mujoco
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from .errors import ScenarioError

__all__ = ["PhysicsFile", "apply_physics", "compile_with_physics"]

PerJoint = Union[float, list[float]]
Range = Union[tuple[float, float], list[tuple[float, float]]]


class PhysicsFile(BaseModel):
    """The ``physics:`` block of a scenario (all keys optional)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    kv: Optional[PerJoint] = Field(None, description="velocity-servo gain per joint [N m s/rad]")
    forcerange: Optional[Range] = Field(None, description="servo torque limit [lo, hi] [N m], or one pair per joint")
    ctrlrange: Optional[Range] = Field(None, description="command limit [lo, hi] [rad/s], or one pair per joint")
    damping: Optional[PerJoint] = Field(None, description="joint damping [N m s/rad]")
    frictionloss: Optional[PerJoint] = Field(None, description="joint dry friction [N m]")
    masses: Optional[dict[str, float]] = Field(None, description="{body name: mass [kg]}")
    command_delay: float = Field(0.0, ge=0, description="servo command latency [s], a multiple of timestep")

    @field_validator("kv")
    @classmethod
    def _positive(cls, v):
        for x in _as_list(v):
            if not x > 0:
                raise ValueError(f"must be positive, got {x}")
        return v

    @field_validator("damping", "frictionloss")
    @classmethod
    def _non_negative(cls, v):
        for x in _as_list(v):
            if x < 0:
                raise ValueError(f"must be >= 0, got {x}")
        return v

    @field_validator("forcerange", "ctrlrange")
    @classmethod
    def _ranges(cls, v):
        for lo, hi in _as_pairs(v):
            if not lo < hi:
                raise ValueError(f"needs lo < hi, got [{lo}, {hi}]")
        return v

    @field_validator("masses")
    @classmethod
    def _masses(cls, v):
        for name, x in (v or {}).items():
            if not x > 0:
                raise ValueError(f"{name} must be positive, got {x}")
        return v

    @property
    def active(self) -> bool:
        """True when any override is set."""
        return any(v not in (None, 0.0) for v in self.model_dump().values())

    def metadata(self) -> dict:
        """The overrides that are set, for the recording's metadata."""
        return {k: v for k, v in self.model_dump().items() if v not in (None, 0.0)}


def _as_list(v) -> list[float]:
    if v is None:
        return []
    return [float(x) for x in v] if isinstance(v, list) else [float(v)]


def _as_pairs(v) -> list[tuple[float, float]]:
    if v is None:
        return []
    if len(v) and isinstance(v[0], (list, tuple)):
        return [tuple(map(float, p)) for p in v]
    return [tuple(map(float, v))]


def _per_joint(value, n: int, key: str, src) -> list:
    """Broadcast a scalar (or a single pair) to ``n`` joints; check a list's length."""
    pairs = key in ("forcerange", "ctrlrange")
    items = _as_pairs(value) if pairs else _as_list(value)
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
