"""The scenario's ``physics:`` block: servo and plant overrides of the MJCF (all optional,
off by default; the MJCF's own servo and masses are the inherent physics). Per-joint values
are given in the order of the scenario's ``joints`` (a single number applies to every joint):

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

The model's own options are used unless overridden here (the top-level ``timestep`` key
overrides ``<option timestep>``); every override is logged (summary, MCAP metadata
``model_options``):

* ``integrator``: ``euler``, ``implicit`` or ``implicitfast``. Not ``rk4``: the loop writes the
  command between MuJoCo's ``mj_step1`` and ``mj_step2``, and that split step has no RK4
  (``mj_step2`` integrates it by Euler); a model whose own ``<option integrator>`` is RK4 is
  stepped by Euler, and the summary and the recording's ``model_options`` say so;
* ``gravity`` [m/s²]: ``[gx, gy, gz]``;
* ``contacts``: ``true`` / ``false`` (MuJoCo's contact disable flag);
* ``disable_equalities``: ``true`` turns off the equality constraints that act on the
  controlled chain (a weld to a mocap body, a joint coupling; ``arm.constraints``), which are
  otherwise refused; each one is logged.

``ppc_mujoco.arm.physics`` applies them to the model with ``MjSpec``. Only the ``mujoco``
engine has servos, so these change nothing under ``--engine kinematic``.
"""

from __future__ import annotations

from typing import Annotated, Literal, Optional, Union

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, field_validator

from ..reals import Real

__all__ = ["PhysicsFile", "as_list", "as_pairs", "PositivePerJoint", "NonNegativePerJoint", "OrderedRange",
           "NO_SPLIT_RK4"]

#: Why RK4 is not stepped: the one reason, for the refused override and for a model that asks it.
NO_SPLIT_RK4 = ("MuJoCo's split step (mj_step1, the command written, mj_step2), which the loop steps by, "
                "has no RK4: mj_step2 integrates it by Euler")

PerJoint = Union[float, list[float]]
Range = Union[tuple[float, float], list[tuple[float, float]]]


def _each_positive(v: PerJoint) -> PerJoint:
    for x in as_list(v):
        if not x > 0:
            raise ValueError(f"must be positive, got {x}")
    return v


def _each_non_negative(v: PerJoint) -> PerJoint:
    for x in as_list(v):
        if x < 0:
            raise ValueError(f"must be >= 0, got {x}")
    return v


def _each_ordered(v: Range) -> Range:
    for lo, hi in as_pairs(v):
        if not lo < hi:
            raise ValueError(f"needs lo < hi, got [{lo}, {hi}]")
    return v


#: One value for every joint or one per joint, each > 0 (servo gains).
PositivePerJoint = Annotated[PerJoint, AfterValidator(_each_positive)]
#: One value for every joint or one per joint, each >= 0 (damping, friction).
NonNegativePerJoint = Annotated[PerJoint, AfterValidator(_each_non_negative)]
#: One [lo, hi] pair for every joint or one per joint, each with lo < hi (force and command limits).
OrderedRange = Annotated[Range, AfterValidator(_each_ordered)]


class PhysicsFile(BaseModel):
    """The ``physics:`` block of a scenario (all keys optional)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    kv: Optional[PositivePerJoint] = Field(None, description="velocity-servo gain per joint [N m s/rad]")
    forcerange: Optional[OrderedRange] = Field(None, description="servo torque limit [lo, hi] [N m], or one pair per joint")
    ctrlrange: Optional[OrderedRange] = Field(None, description="command limit [lo, hi] [rad/s], or one pair per joint")
    damping: Optional[NonNegativePerJoint] = Field(None, description="joint damping [N m s/rad]")
    frictionloss: Optional[NonNegativePerJoint] = Field(None, description="joint dry friction [N m]")
    masses: Optional[dict[str, float]] = Field(None, description="{body name: mass [kg]}")
    command_delay: float = Field(0.0, ge=0, description="servo command latency [s], a multiple of timestep")
    integrator: Optional[Literal["euler", "implicit", "implicitfast"]] = Field(
        None, description="override of the model's <option integrator> (no rk4: the split step the loop needs has none)")
    gravity: Optional[tuple[Real, Real, Real]] = Field(None, description="override of the model's gravity [m/s^2]")
    contacts: Optional[bool] = Field(None, description="override: contacts on (true) or off (false)")
    disable_equalities: Optional[bool] = Field(
        None, description="true: turn off the equality constraints (welds, connects, couplings) that act on the controlled chain")




    @field_validator("integrator", mode="before")
    @classmethod
    def _not_rk4(cls, v):
        if isinstance(v, str) and v.lower() == "rk4":
            raise ValueError(f"rk4 is not stepped here: {NO_SPLIT_RK4}; use euler, implicit or implicitfast")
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
        return bool(self.metadata())

    def metadata(self) -> dict:
        """The overrides that are set, for the recording's metadata."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.model_dump().items()
                if v is not None and not (k == "command_delay" and v == 0.0)}


def as_list(v) -> list[float]:
    if v is None:
        return []
    return [float(x) for x in v] if isinstance(v, list) else [float(v)]


def as_pairs(v) -> list[tuple[float, float]]:
    if v is None:
        return []
    if len(v) and isinstance(v[0], (list, tuple)):
        return [(float(p[0]), float(p[1])) for p in v]
    return [(float(v[0]), float(v[1]))]


