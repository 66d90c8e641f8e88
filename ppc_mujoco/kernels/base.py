"""What a controller is, and the registry of controllers by name.

A controller is a registered name, a validated parameter block (``Params``, a pydantic
model: the YAML ``controller:`` block minus ``name``) and one stateless step written once
for a batch of runs::

    step(par, st, b, k, t, obs, work, out, ev) -> 0 (command in out.u) or 1 (stop: event emitted)

``par`` (the ``Arrays`` named tuple: parameters of every run in the batch, leading axis B)
and ``st`` (the ``State`` named tuple: what the law carries from one step to the next,
e.g. ``φ̂``) are indexed by the run ``b``; ``obs`` is what the run observes at step ``k``
and time ``t`` (``Observation``), ``work`` per-thread scratch, ``out`` the command and the
signals for the log (``Output``), ``ev`` the run's event buffer (``events.emit``).
``lyapunov(par, st, b, obs, out, phi_true)`` gives the controller's V for the log (with
the true parameters, which only the engine knows). Both are compiled (``maths.jit.njit``);
the engine's loop calls them through ``controller_step`` / ``controller_lyapunov``, which
pick a controller's functions at compile time: by the name in the field ``tag`` of its
``Arrays`` (a ``ControllerTag``: controllers that share one ``Arrays`` type, the gain laws of
``kernels.gain_law``), else by the type of its ``Arrays``.

The Python side of a controller (classmethods, no instances): ``check`` the parameters
against the arm (``Dims``), ``pack`` the parameters of B runs into ``Arrays`` and their
initial ``State``, ``initial_check`` the start. Adding a controller is adding one file with
a subclass decorated by ``@register_controller``; another package registers one through
the entry-point group ``ppc_mujoco.controllers`` (``name = "package.module:Class"``).
"""

from __future__ import annotations

import inspect
from collections.abc import Sequence
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Any, ClassVar, NamedTuple, Optional, TypeVar

import numpy as np
from numba.core import types
from numba.core.imputils import lower_constant
from numba.extending import NativeValue, models, overload, register_model, typeof_impl, unbox
from pydantic import BaseModel, ConfigDict

from ..errors import RegistryError
from ..maths.jit import njit
from ..maths.kinematics import Chain, Pose, new_pose

__all__ = [
    "ENTRY_POINT_GROUP", "Dims", "Observation", "Output", "Work", "new_work", "ControllerParams", "Controller",
    "register_controller", "registered_controllers", "get_controller_class", "controller_step", "controller_lyapunov",
    "controller_files", "ControllerTag", "ControllerTagType",
]

ENTRY_POINT_GROUP = "ppc_mujoco.controllers"


class ControllerTag:
    """A registered controller's name carried in its ``Arrays`` (the field ``tag``), so that
    controllers sharing one ``Arrays`` type are told apart at compile time: its numba type
    (``ControllerTagType``) is the name, and holds no data."""

    __slots__ = ("name",)

    def __init__(self, name: str):
        self.name = name

    def __repr__(self) -> str:
        return f"ControllerTag({self.name!r})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, ControllerTag) and other.name == self.name

    def __hash__(self) -> int:
        return hash(self.name)

    def __reduce__(self) -> tuple[type, tuple[str]]:
        return ControllerTag, (self.name,)


class ControllerTagType(types.Type):
    """numba's type of a ``ControllerTag``: one type per controller name (compiled code is
    specialised on it and cached by it)."""

    def __init__(self, controller: str):
        self.controller = controller
        super().__init__(name=f"ControllerTag({controller})")

    @property
    def key(self) -> str:
        return self.controller


@typeof_impl.register(ControllerTag)
def _typeof_tag(val: ControllerTag, c: Any) -> ControllerTagType:
    return ControllerTagType(val.name)


register_model(ControllerTagType)(models.OpaqueModel)


@unbox(ControllerTagType)
def _unbox_tag(typ: ControllerTagType, obj: Any, c: Any) -> NativeValue:
    return NativeValue(c.context.get_dummy_value())


@lower_constant(ControllerTagType)
def _constant_tag(context: Any, builder: Any, ty: ControllerTagType, pyval: ControllerTag) -> Any:
    return context.get_dummy_value()


def _tagged(arrays_type: type) -> bool:
    return "tag" in getattr(arrays_type, "_fields", ())


class ControllerParams(BaseModel):
    """Base of a controller's parameters (the YAML ``controller:`` block minus ``name``)."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


@dataclass(frozen=True)
class Dims:
    """What a controller may know of the run it serves (never the true parameters).

    Attributes:
      n, m, p: joints, task coordinates, estimated parameters.
      period: control period T [s] (the command is held over it).
      param_names: ``(p,)`` names of the parameters in φ (``L1``, ``h2``, ...).
      chain: the kinematic structure φ enters (``maths.kinematics.Chain``); None before the
        model is compiled (parameter checks at parse time).
      joint_range: ``(n, 2)`` joint limits from the model [rad or m], ±inf when unlimited.
    """

    n: int
    m: int
    p: Optional[int]
    period: float
    param_names: tuple[str, ...] = ()
    chain: Optional[Chain] = None
    joint_range: Optional[np.ndarray] = None


class Observation(NamedTuple):
    """What a run observes at a control step (arrays filled by the loop).

    ``q (n,)`` measured joint angles [rad]; ``x x_d xdot_d e (m,)`` measured position,
    desired position and velocity, ``e = x_d − x`` [m, m/s]; ``e_true (m,)`` the plant's
    error (for V only); ``upper lower (m,)`` the bound above and below e at t (magnitudes),
    ``log_rate (m,)`` ``ρ̇/ρ = d ln ρ / dt`` [1/s], ``steady_upper steady_lower (m,)`` their
    values as t → ∞; ``period (1,)`` the run's control period T [s] (the command is held over
    it; the loop's own, so that it is stored once).
    """

    q: np.ndarray
    x: np.ndarray
    x_d: np.ndarray
    xdot_d: np.ndarray
    e: np.ndarray
    e_true: np.ndarray
    upper: np.ndarray
    lower: np.ndarray
    log_rate: np.ndarray
    steady_upper: np.ndarray
    steady_lower: np.ndarray
    period: np.ndarray


class Output(NamedTuple):
    """A step's result: ``u (n,)`` the command [rad/s]; ``kappa (m,)`` the gain [1/s] and
    ``phi_used (p,)`` the estimate [m] it was computed with (logged); ``u_feedforward (n,)``
    the part of ``u`` that does not depend on the error (``Ĵ⁻¹ẋ_d`` for the adaptive laws
    here; a law without one leaves it NaN, as the loop sets it before each step), from which
    the feedback effort ``∫‖u − u_feedforward‖² dt`` is kept."""

    u: np.ndarray
    kappa: np.ndarray
    phi_used: np.ndarray
    u_feedforward: np.ndarray


class Work(NamedTuple):
    """Scratch of one thread, sized for a run: the pose, ``jac (m, n)``, ``w (m, p)``,
    ``lu_n (n, n)``, ``a_m w_m lu_m (m, m)``, vectors ``v y rhs kappa_u drive e_law (m,)``
    (``drive``: what the adaptive law integrates, ``κ e`` for eq. 12; ``e_law``: the error
    the law uses, the measured one or its filtered value), ``z (n,)``, ``phi_next (p,)``."""

    pose: Pose
    jac: np.ndarray
    w: np.ndarray
    lu_n: np.ndarray
    a_m: np.ndarray
    w_m: np.ndarray
    lu_m: np.ndarray
    v: np.ndarray
    y: np.ndarray
    rhs: np.ndarray
    kappa_u: np.ndarray
    drive: np.ndarray
    e_law: np.ndarray
    z: np.ndarray
    phi_next: np.ndarray


@njit(allocates=True)
def new_work(chain: Any, n: int, m: int, p: int) -> Work:
    """Scratch for a thread stepping runs of these sizes (allocates)."""
    return Work(new_pose(chain), np.zeros((m, n)), np.zeros((m, p)), np.zeros((n, n)), np.zeros((m, m)),
                np.zeros((m, m)), np.zeros((m, m)), np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m),
                np.zeros(m), np.zeros(m), np.zeros(n), np.zeros(p))


class Controller:
    """A kinematic controller: observation in, joint-velocity command out (see the module).

    Class attributes a subclass sets: ``name``, ``Params``, ``Arrays``, ``step``,
    ``lyapunov``; ``lyapunov_title`` (what its V is, for plots), ``square`` (True: needs
    as many joints as task axes; False: needs more; None: any) and ``start_inside_bounds``
    (refuse a start with ``|e_i(0)|`` on or outside its bound).
    """

    name: ClassVar[str]
    Params: ClassVar[type[ControllerParams]]
    Arrays: ClassVar[type]
    step: ClassVar[Any]
    lyapunov: ClassVar[Any]
    lyapunov_title: ClassVar[str] = "V"
    square: ClassVar[Optional[bool]] = True
    start_inside_bounds: ClassVar[bool] = True

    @classmethod
    def check(cls, params: ControllerParams, dims: Dims) -> None:
        """Raise ``ScenarioError(message, key=PARAMETER)`` when ``params`` do not fit the arm
        (vector lengths, ...). Called at parse time (``dims.p`` None for kinematics read from
        the model) and again once the model is compiled."""

    @classmethod
    def pack(cls, params: Sequence[ControllerParams], dims: Sequence[Dims]) -> tuple[Any, Any]:
        """``(Arrays, State)`` of B runs (leading axis B), the state at t = 0."""
        raise NotImplementedError

    @classmethod
    def initial_check(cls, params: ControllerParams, dims: Dims, q0: np.ndarray) -> None:
        """Refuse to start when the law is undefined at ``q0``: ``ScenarioError(message, key=KEY)``
        with the scenario key to blame (``controller.phi_hat0``)."""


C = TypeVar("C", bound=type[Controller])
_REGISTRY: dict[str, type[Controller]] = {}
_BY_ARRAYS: dict[type, type[Controller]] = {}
_ENTRY_POINTS_LOADED = False


def register_controller(cls: C) -> C:
    """Class decorator: make ``cls`` available by ``cls.name``; a name already taken is refused."""
    taken = _REGISTRY.get(cls.name)
    if taken is not None and taken is not cls:
        raise RegistryError(f"controller name {cls.name!r} is already taken by {taken.__module__}.{taken.__qualname__}")
    if not _tagged(cls.Arrays):
        other = _BY_ARRAYS.get(cls.Arrays)
        if other is not None and other is not cls:
            raise RegistryError(f"controller {cls.name!r} reuses the Arrays type of {other.name!r}; each needs its own "
                                "(or a field 'tag', a ControllerTag)")
        _BY_ARRAYS[cls.Arrays] = cls
    _REGISTRY[cls.name] = cls
    return cls


def _load_entry_points() -> None:
    global _ENTRY_POINTS_LOADED
    if _ENTRY_POINTS_LOADED:
        return
    _ENTRY_POINTS_LOADED = True
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        try:
            cls = ep.load()
        except Exception as exc:  # any failure of someone else's module: one clear line
            raise RegistryError(f"cannot load the controller entry point {ep.name!r} ({ep.value}): "
                                f"{type(exc).__name__}: {exc}") from None
        if getattr(cls, "name", None) != ep.name:
            raise RegistryError(f"entry point {ep.name!r} ({ep.value}) names a controller called {getattr(cls, 'name', None)!r}")
        register_controller(cls)


def registered_controllers() -> list[str]:
    _load_entry_points()
    return sorted(_REGISTRY)


def get_controller_class(name: str) -> type[Controller]:
    if name not in _REGISTRY:
        _load_entry_points()
    try:
        return _REGISTRY[name]
    except KeyError:
        raise RegistryError(f"unknown controller {name!r}; registered: {', '.join(registered_controllers())}") from None


def controller_files() -> list[str]:
    """Source files of the registered controllers from other packages (their compiled steps
    are built into the engine's loop, so they key its cache)."""
    _load_entry_points()
    files = []
    for cls in _REGISTRY.values():
        if not cls.__module__.startswith("ppc_mujoco."):
            path = inspect.getsourcefile(cls)
            if path:
                files.append(path)
    return sorted(set(files))


def _by_arrays(arrays_type: type) -> type[Controller]:
    try:
        return _BY_ARRAYS[arrays_type]
    except KeyError:
        raise RegistryError(f"no registered controller has parameter arrays of type {arrays_type.__name__}") from None


def _of_value(par: Any) -> type[Controller]:
    tag = getattr(par, "tag", None)
    return get_controller_class(tag.name) if isinstance(tag, ControllerTag) else _by_arrays(type(par))


def _of_type(par: Any) -> type[Controller]:
    """The controller of the numba type of its ``Arrays`` (a named tuple type)."""
    fields = tuple(getattr(par, "fields", ()))
    if "tag" in fields:
        tag = par.types[fields.index("tag")]
        if isinstance(tag, ControllerTagType):
            return get_controller_class(tag.controller)
    return _by_arrays(par.instance_class)


def controller_step(par: Any, st: Any, b: int, k: int, t: float, obs: Any, work: Any, out: Any, ev: Any) -> int:
    """The step of the controller whose parameters are ``par`` (see the module)."""
    return _of_value(par).step(par, st, b, k, t, obs, work, out, ev)


def controller_lyapunov(par: Any, st: Any, b: int, obs: Any, out: Any, phi_true: np.ndarray) -> float:
    """The V of the controller whose parameters are ``par``."""
    return _of_value(par).lyapunov(par, st, b, obs, out, phi_true)


# numba requires a typing function and its implementation to have the same signature, annotations
# included: the overloads below are left unannotated (hence the type: ignore).
@overload(controller_step, inline="always")
def _compiled_step(par, st, b, k, t, obs, work, out, ev):  # type: ignore[no-untyped-def]
    impl = _of_type(par).step

    def call(par, st, b, k, t, obs, work, out, ev):  # type: ignore[no-untyped-def]
        return impl(par, st, b, k, t, obs, work, out, ev)

    return call


@overload(controller_lyapunov, inline="always")
def _compiled_lyapunov(par, st, b, obs, out, phi_true):  # type: ignore[no-untyped-def]
    impl = _of_type(par).lyapunov

    def call(par, st, b, obs, out, phi_true):  # type: ignore[no-untyped-def]
        return impl(par, st, b, obs, out, phi_true)

    return call
