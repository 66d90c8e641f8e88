"""Scenario keys that say how to use a model as its author wrote it, unmodified (all
applied by ``ppc_mujoco.arm`` through ``MjSpec``, never by editing the MJCF text):

* ``end_effector:`` ``{site: NAME}`` or ``{body: NAME, offset: [x, y, z]}`` (a point fixed
  in the body, ``offset`` in the body's frame [m]); the short form ``site: NAME`` is the same
  as ``end_effector: {site: NAME}``.
* ``servo:`` a velocity servo on each controlled joint, ``force = kv (u − q̇)`` at the joint
  (gear 1), replacing the model's actuator of that joint (a motor, a position servo, ...) or
  added where it has none; every other actuator acting on the chain is disabled.
* ``hold:`` joints welded where the run starts (``all``: every joint not in ``joints``).
* ``q0:`` a keyframe of the model by name (``q0: home``) instead of a list of values.
* a trajectory's points (``center``, ``position``) relative to the end effector's start:
  ``center: start`` or ``center: start + [dx, dy]`` (``-`` also).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any, Literal, Optional, Union

from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..reals import Real
from .physics import OrderedRange, PositivePerJoint

__all__ = ["EndEffectorFile", "EndEffector", "ServoFile", "HOLD_ALL", "parse_hold", "parse_start_offset",
           "START_PATTERN", "DEFAULT_SITE"]

#: The site a scenario names when it names none.
DEFAULT_SITE = "end_effector"
#: ``hold: all``.
HOLD_ALL = "all"
#: ``start``, ``start + [dx, dy]``, ``start - [dx, dy, dz]``.
START_PATTERN = re.compile(r"^\s*start\s*(?:([+-])\s*\[([^\]]*)\])?\s*$")


class _Strict(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class EndEffectorFile(_Strict):
    """``end_effector:``: a site, or a point fixed in a body."""

    site: Optional[str] = Field(None, description="a site of the model whose position is x")
    body: Optional[str] = Field(None, description="a body of the model; x is the point at offset in its frame")
    offset: Optional[tuple[Real, Real, Real]] = Field(None, description="[m] in the body's frame (with body; default 0 0 0)")

    @model_validator(mode="after")
    def _one(self):
        if (self.site is None) == (self.body is None):
            raise ValueError("expected exactly one of site or body")
        if self.site is not None and self.offset is not None:
            raise ValueError("offset goes with body (a site is already a point; move the site or name its body)")
        return self


@dataclass(frozen=True)
class EndEffector:
    """The point whose position is ``x``: a site (``kind = "site"``) or a point at
    ``offset (3,)`` [m] in a body's frame (``kind = "body"``); ``key``: the scenario key that
    names it (for messages)."""

    kind: Literal["site", "body"]
    name: str
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    key: str = "site"  # where the scenario names it (for messages)

    def describe(self) -> str:
        if self.kind == "site":
            return f"site {self.name!r}"
        at = "" if self.offset == (0.0, 0.0, 0.0) else f" + [{', '.join(f'{v:g}' for v in self.offset)}] in its frame"
        return f"body {self.name!r}{at}"


class ServoFile(_Strict):
    """``servo:``: the velocity servo installed on each controlled joint (one value, or one
    per joint in the order of ``joints``)."""

    type: Literal["velocity"] = Field("velocity", description="velocity servo: force = kv (u - qdot) at the joint")
    kv: PositivePerJoint = Field(..., description="servo gain per joint [N m s/rad, or N s/m for a slide]")
    forcerange: Optional[OrderedRange] = Field(None, description="force limit [lo, hi] [N m or N], or one pair per joint")
    ctrlrange: Optional[OrderedRange] = Field(None, description="command limit [lo, hi] [rad/s or m/s], or one pair per joint")




def parse_hold(value: Any) -> Union[str, tuple[str, ...]]:
    """``hold:``: ``all`` or a list of joint names (``ValueError`` otherwise)."""
    if value == HOLD_ALL:
        return HOLD_ALL
    if isinstance(value, list) and all(isinstance(v, str) for v in value):
        for i, name in enumerate(value):
            if name in value[:i]:
                raise ValueError(f"expected each joint once, got {name!r} again")
        return tuple(value)
    raise ValueError(f"expected 'all' or a list of joint names, got {value!r}")


def parse_start_offset(text: str) -> Optional[tuple[float, ...]]:
    """``start + [dx, dy]`` → ``(dx, dy)``; ``start`` → ``()``; anything else → ``None``.
    ``ValueError`` when the list holds something other than numbers."""
    match = START_PATTERN.match(text)
    if match is None:
        return None
    sign, items = match.groups()
    if sign is None:
        return ()
    values = []
    for item in items.split(","):
        try:
            values.append(float(item))
        except ValueError:
            raise ValueError(f"expected numbers in start {sign} [...], got {item.strip()!r}") from None
        if values[-1] != values[-1] or abs(values[-1]) == float("inf"):
            raise ValueError(f"expected finite numbers in start {sign} [...], got {item.strip()!r}")
    return tuple(-v if sign == "-" else v for v in values)
