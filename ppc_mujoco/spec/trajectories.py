"""Desired task-space paths ``x_d(t)`` and their exact derivatives ``ẋ_d(t)``, by name.

A trajectory is a frozen, validated parameter object with ``evaluate(t)``; ``t`` may be
a scalar or an array ``(N,)`` [s], the results are ``(n,)`` or ``(N, n)`` [m], [m/s].
Register a new one with ``@register_trajectory``; the parameters listed in its ``points``
may be written relative to the end effector's start in a scenario (``center: start + [dx, dy]``).
"""

from __future__ import annotations

import math
from typing import Annotated, ClassVar, TypeVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..errors import RegistryError
from ..reals import PositiveReal, Real

__all__ = [
    "Trajectory",
    "PaperCircle",
    "Circle",
    "Point",
    "Circle3D",
    "register_trajectory",
    "registered_trajectories",
    "get_trajectory_class",
]


class Trajectory(BaseModel):
    """Base of every trajectory: its fields are the YAML parameters."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)
    name: ClassVar[str]
    #: Parameters that are points of the task space [m]: a scenario may give them relative
    #: to the end effector's start (``center: start + [dx, dy]``).
    points: ClassVar[tuple[str, ...]] = ()

    @property
    def dim(self) -> int:
        """Number of task coordinates."""
        raise NotImplementedError

    def evaluate(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(x_d(t), ẋ_d(t))``."""
        raise NotImplementedError


T = TypeVar("T", bound=type[Trajectory])
_REGISTRY: dict[str, type[Trajectory]] = {}


def register_trajectory(cls: T) -> T:
    """Class decorator: make ``cls`` available by ``cls.name``; a name already taken is refused."""
    taken = _REGISTRY.get(cls.name)
    if taken is not None and taken is not cls:
        raise RegistryError(f"trajectory name {cls.name!r} is already taken by {taken.__module__}.{taken.__qualname__}")
    _REGISTRY[cls.name] = cls
    return cls


def registered_trajectories() -> list[str]:
    return sorted(_REGISTRY)


def get_trajectory_class(name: str) -> type[Trajectory]:
    try:
        return _REGISTRY[name]
    except KeyError:
        raise RegistryError(
            f"unknown trajectory {name!r}; registered: {', '.join(registered_trajectories())}"
        ) from None


Vec2 = Annotated[list[Real], Field(min_length=2, max_length=2)]


@register_trajectory
class PaperCircle(Trajectory):
    """Paper eq. 27: a circle whose radius grows from 0 to ``radius``:

    ``x_d(t) = center + radius (1 − e^(−rate t)) (cos ωt, sin ωt)``, ω = ``omega`` [rad/s].
    """

    name: ClassVar[str] = "paper_circle"
    points: ClassVar[tuple[str, ...]] = ("center",)
    center: Vec2 = Field([0.45, 0.45], description="[m]")
    radius: PositiveReal = Field(0.1, description="final radius [m]")
    rate: PositiveReal = Field(1.0, description="growth rate of the radius [1/s]")
    omega: Real = Field(math.pi, description="angular rate [rad/s]")

    @property
    def dim(self) -> int:
        return 2

    def evaluate(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        c = np.asarray(self.center)
        decay = np.exp(-self.rate * t)
        rho = self.radius * (1.0 - decay)  # radius(t)
        rho_dot = self.radius * self.rate * decay
        cs, sn = np.cos(self.omega * t), np.sin(self.omega * t)
        x = c + np.stack([rho * cs, rho * sn], axis=-1)
        xdot = np.stack(
            [rho_dot * cs - rho * self.omega * sn, rho_dot * sn + rho * self.omega * cs], axis=-1
        )
        return x, xdot


@register_trajectory
class Circle(Trajectory):
    """A circle of constant radius: ``center + radius (cos(ωt + phase), sin(ωt + phase))``."""

    name: ClassVar[str] = "circle"
    points: ClassVar[tuple[str, ...]] = ("center",)
    center: Vec2 = Field([0.45, 0.45], description="[m]")
    radius: PositiveReal = Field(0.1, description="[m]")
    omega: Real = Field(math.pi, description="angular rate [rad/s]")
    phase: Real = Field(0.0, description="[rad]")

    @property
    def dim(self) -> int:
        return 2

    def evaluate(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        a = self.omega * t + self.phase
        c = np.asarray(self.center)
        x = c + self.radius * np.stack([np.cos(a), np.sin(a)], axis=-1)
        xdot = self.radius * self.omega * np.stack([-np.sin(a), np.cos(a)], axis=-1)
        return x, xdot


@register_trajectory
class Point(Trajectory):
    """Regulation to a fixed point: ``x_d = position``, ``ẋ_d = 0``."""

    name: ClassVar[str] = "point"
    points: ClassVar[tuple[str, ...]] = ("position",)
    position: list[Real] = Field(..., min_length=1, description="[m]")

    @property
    def dim(self) -> int:
        return len(self.position)

    def evaluate(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        x = np.broadcast_to(np.asarray(self.position), t.shape + (self.dim,)).copy()
        return x, np.zeros_like(x)


Vec3 = tuple[float, float, float]


@register_trajectory
class Circle3D(Trajectory):
    """Eq. 27 in any plane of space: a circle whose radius grows from 0 to ``radius``,

    ``x_d(t) = center + radius (1 − e^(−rate t)) (cos ωt a + sin ωt b)``, with ``a`` the unit
    part of ``start`` across ``normal`` and ``b = normal × a`` (the circle turns positively
    about ``normal``). With ``normal = z`` and ``start = x`` it is ``paper_circle`` in 3D.
    """

    name: ClassVar[str] = "circle3d"
    points: ClassVar[tuple[str, ...]] = ("center",)
    center: Vec3
    normal: Vec3 = (0.0, 0.0, 1.0)
    start: Vec3 = Field((1.0, 0.0, 0.0), description="direction of x_d at ωt = 0 (its part across normal)")
    radius: float = Field(0.1, gt=0)
    rate: float = Field(1.0, gt=0, description="growth rate of the radius [1/s]")
    omega: float = Field(math.pi, description="angular rate [rad/s]")

    @model_validator(mode="after")
    def _plane(self):
        n = np.asarray(self.normal, dtype=float)
        if not np.linalg.norm(n) > 0:
            raise ValueError("normal must be a non-zero vector")
        n = n / np.linalg.norm(n)
        a = np.asarray(self.start, dtype=float)
        a = a - (a @ n) * n
        if not np.linalg.norm(a) > 1e-9:
            raise ValueError(f"start {list(self.start)} is parallel to normal {list(self.normal)}")
        return self

    def basis(self) -> tuple[np.ndarray, np.ndarray]:
        """The in-plane unit vectors ``(a, b)`` ``(3,)``."""
        n = np.asarray(self.normal, dtype=float)
        n = n / np.linalg.norm(n)
        a = np.asarray(self.start, dtype=float)
        a = a - (a @ n) * n
        a = a / np.linalg.norm(a)
        return a, np.cross(n, a)

    @property
    def dim(self) -> int:
        return 3

    def evaluate(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)[..., None]
        a, b = self.basis()
        decay = np.exp(-self.rate * t)
        rho = self.radius * (1.0 - decay)
        rho_dot = self.radius * self.rate * decay
        cs, sn = np.cos(self.omega * t), np.sin(self.omega * t)
        x = np.asarray(self.center) + rho * (cs * a + sn * b)
        xdot = rho_dot * (cs * a + sn * b) + rho * self.omega * (-sn * a + cs * b)
        return x, xdot
