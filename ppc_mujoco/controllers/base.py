"""The controller interface and the registry of controllers by name.

A controller is constructed from its validated parameters and a ``ControlContext``
(what the scenario declares: sizes, the performance bounds, the control period; never
the true kinematic parameters). Each control step it receives only
``t, q, x (measured), x_d, ẋ_d`` and returns the joint-velocity command ``u``; it then
reports the internal signals used for that command (``kappa``, ``phi_hat``).

Adding a controller is adding one file with a subclass decorated by
``@register_controller``; a third-party package registers one through the entry-point
group ``ppc_mujoco.controllers`` (``name = "package.module:Class"``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Any, ClassVar, Optional, TypeVar

import numpy as np
from pydantic import BaseModel, ConfigDict

from ..errors import RegistryError

__all__ = [
    "ControlContext",
    "Controller",
    "ControllerParams",
    "register_controller",
    "registered_controllers",
    "get_controller_class",
    "ENTRY_POINT_GROUP",
]

ENTRY_POINT_GROUP = "ppc_mujoco.controllers"


class ControllerParams(BaseModel):
    """Base of a controller's parameters (the YAML ``controller:`` block minus ``name``)."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


@dataclass(frozen=True)
class ControlContext:
    """What a controller is told at construction.

    Attributes:
      n_joints: number of joints ``n`` it commands.
      n_task: number of task coordinates.
      delta: ``(n_task,)`` performance bounds Δ [m] the run is judged against (for a
        time-varying bound, its value at t = 0).
      period: control period T [s]; the command is held over it.
      bounds: the full performance bounds (``ppc_mujoco.funnel.PerformanceBounds``);
        None means ``|e_i| < delta_i``.
      kinematics: the ``KinematicModel`` built from the scenario's model, for kinematics
        that are read from it (``mjcf``); set by the engine, None at parse time.
      joint_range: ``(n, 2)`` joint limits from the model [rad or m] (±inf when
        unlimited); set by the engine, None at parse time.
    """

    n_joints: int
    n_task: int
    delta: np.ndarray
    period: float
    bounds: Optional[Any] = None
    kinematics: Optional[Any] = None
    joint_range: Optional[np.ndarray] = None

    @property
    def performance(self):
        """``bounds``, or the constant ``|e_i| < delta_i`` when none were given."""
        from ..funnel import PerformanceBounds

        return self.bounds if self.bounds is not None else PerformanceBounds.constant(self.delta)


class Controller(ABC):
    """A kinematic controller: observation in, joint-velocity command out."""

    name: ClassVar[str]
    Params: ClassVar[type[ControllerParams]]

    #: ``(kind, message)`` of things that happened inside the controller during the
    #: last ``compute`` (e.g. the projection of φ̂ became active); the engine moves them
    #: to the run's events, stamped with the step's time. Append only on a change, never
    #: every step.
    pending_events: list[tuple[str, str]]

    def __init__(self, params: ControllerParams, context: ControlContext):
        self.params = params
        self.context = context
        self.pending_events = []

    @classmethod
    def check_context(cls, params: ControllerParams, context: ControlContext) -> None:
        """Raise ``ScenarioError(message, key=PARAMETER)`` (or a ``ValueError``) when
        ``params`` do not fit the scenario (e.g. vector lengths against ``n``)."""

    @abstractmethod
    def reset(self) -> None:
        """Return to the initial state (e.g. ``φ̂ = φ̂(0)``)."""

    @abstractmethod
    def compute(self, t: float, q: np.ndarray, x: np.ndarray, x_d: np.ndarray, xdot_d: np.ndarray) -> np.ndarray:
        """The command ``u`` ``(n,)`` [rad/s] for this step; advances internal state by one period.

        Args:
          t: time [s].
          q: ``(n,)`` joint angles [rad].
          x: ``(n_task,)`` measured end-effector position [m].
          x_d, xdot_d: ``(n_task,)`` desired position [m] and velocity [m/s].
        """

    @abstractmethod
    def signals(self) -> dict[str, np.ndarray]:
        """Internal signals used for the last command: ``kappa`` ``(n_task,)`` and
        ``phi_hat`` ``(p,)`` (empty if the controller has none)."""

    def lyapunov(self, e: np.ndarray, phi: np.ndarray) -> float:
        """Value of the controller's Lyapunov function for the log, given the true
        parameters ``phi`` (supplied by the engine, never used for control). NaN when the
        controller has none."""
        return float("nan")

    def initial_check(self, q: np.ndarray, x: np.ndarray, x_d: np.ndarray) -> None:
        """Refuse to start when the law is undefined at t = 0: ``ScenarioError(message,
        key=KEY)`` with the scenario key to blame (``q0``, ``controller.phi_hat0``), or a
        ``ValueError`` (blamed on ``q0``)."""

    def fused_law(self):
        """The law as a ``ppc_mujoco.fused.TwoLinkLaw`` when it has that fast path (the
        engines and sweeps then step it without a NumPy call per step), else None."""
        return None


C = TypeVar("C", bound=type[Controller])
_REGISTRY: dict[str, type[Controller]] = {}
_ENTRY_POINTS_LOADED = False


def register_controller(cls: C) -> C:
    """Class decorator: make ``cls`` available by ``cls.name``."""
    _REGISTRY[cls.name] = cls
    return cls


def _load_entry_points() -> None:
    global _ENTRY_POINTS_LOADED
    if _ENTRY_POINTS_LOADED:
        return
    _ENTRY_POINTS_LOADED = True
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        if ep.name in _REGISTRY:
            continue
        cls = ep.load()
        _REGISTRY.setdefault(getattr(cls, "name", ep.name), cls)


def registered_controllers() -> list[str]:
    _load_entry_points()
    return sorted(_REGISTRY)


def get_controller_class(name: str) -> type[Controller]:
    if name not in _REGISTRY:
        _load_entry_points()
    try:
        return _REGISTRY[name]
    except KeyError:
        raise RegistryError(
            f"unknown controller {name!r}; registered: {', '.join(registered_controllers())}"
        ) from None
