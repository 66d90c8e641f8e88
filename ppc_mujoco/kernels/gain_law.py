"""The square adaptive laws with a gain per task axis, each one given by its triple (κ, s, P)
(``docs/rivals.md``) and stepped by one compiled skeleton:

    κ_i = gain(e_i, k_i, b_i), capped at kappa_max                  the gain
    u   = Ĵ⁻¹ (ẋ_d + (κ − ρ̇/ρ) e)                                  eq. 6
    dφ̂/dt = −Γ Wᵀ(q, u) s,   s_i = drive(e_i, k_i, κ_i, b_i, β_i)  the drive (eq. 12 for ppc)
    V   = Σ_i potential(e_i, k_i, b_i, β_i) + ½ φ̃ᵀ Γ⁻¹ φ̃          (eq. 14 for ppc)

``b_i`` is the active bound (the one on the side of ``e_i``) and ``β_i`` its steady value.
Under ideal kinematics ``dV/dt = −Σ s_i κ_i e_i ≤ 0`` for constant bounds when ``dP/de = s``.

A law is a subclass of ``GainLaw`` decorated by ``@register_controller`` that sets ``name``,
``Params`` (a ``GainLawParams``), ``lyapunov_title`` and its three compiled scalar functions
``gain(e, k, bound)``, ``drive(e, k, gain, bound, steady)`` and ``potential(e, k, bound,
steady)`` (``maths.jit.njit``). Every law shares one ``Arrays`` type (``GainArrays``): its
field ``tag`` names the law, and the skeleton calls the law's functions through ``law_gain``,
``law_drive`` and ``law_potential``, resolved by that name at compile time (as Python
functions when numba is off).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar, NamedTuple, Optional

import numpy as np
from numba.extending import overload
from pydantic import Field

from ..errors import ScenarioError
from ..maths.bounds import active_bound
from ..maths.jit import njit
from ..reals import PositiveReal
from .adaptive import (
    AdaptiveArrays,
    AdaptiveParams,
    AdaptiveState,
    check_adaptive,
    check_invertible_start,
    estimate_potential,
    guarded_adapt,
    law_error,
    pack_adaptive,
    square_command,
)
from .base import Controller, ControllerTag, Dims, get_controller_class

__all__ = ["GainLawParams", "GainArrays", "GainLaw", "check_gains", "pack_gains", "weighted_drive", "law_gain",
           "law_drive", "law_potential", "axis_gains", "axis_potential", "gain_law_step", "gain_law_lyapunov"]


class GainLawParams(AdaptiveParams):
    k: list[PositiveReal] = Field(..., min_length=1, description="control gains k_i of eq. 7")
    kappa_max: Optional[PositiveReal] = Field(
        None,
        description="cap on each κ_i; default 1/T (larger makes the sampled loop e ← (1−κT)e overshoot). "
        "Outside the envelope (|e_i| >= Δ_i) κ_i is held at this cap",
    )


class GainArrays(NamedTuple):
    """``adapt`` (the shared part), ``k (B, m)``, ``kappa_max (B,)``, ``tag`` the law's name."""

    adapt: AdaptiveArrays
    k: np.ndarray
    kappa_max: np.ndarray
    tag: ControllerTag


def check_gains(params: Any, dims: Dims, key: str = "k") -> None:
    if len(getattr(params, key)) != dims.m:
        raise ScenarioError(f"expected {dims.m} values (one per task axis), got {len(getattr(params, key))}", key=key)


def pack_gains(params: Sequence[GainLawParams], dims: Sequence[Dims]) -> tuple[np.ndarray, np.ndarray]:
    """``k (B, m)`` and ``kappa_max (B,)`` (default ``1/T``)."""
    k = np.array([par.k for par in params], dtype=float).reshape(len(params), dims[0].m)
    cap = np.array([par.kappa_max if par.kappa_max is not None else 1.0 / d.period for par, d in zip(params, dims)],
                   dtype=float)
    return k, cap


@njit(inline=True)
def weighted_drive(e: float, k: float, gain: float, bound: float, steady: float) -> float:
    """The drive ``(β/b)² κ e`` of eq. 12 with the funnel's weight (``ppc``, ``funnel_controller``):
    the derivative in ``e`` of a potential whose derivative in ``ξ = e/b`` is ``β² κ ξ``."""
    weight = steady / bound
    return (weight * weight * gain) * e


def _law(tag: Any) -> Any:
    """The registered law a tag names: a ``ControllerTag`` (Python) or its numba type."""
    return get_controller_class(getattr(tag, "controller", None) or tag.name)


def law_gain(tag: Any, e: float, k: float, bound: float) -> float:
    """``κ`` of the law named by ``tag`` (before the cap)."""
    return _law(tag).gain(e, k, bound)


def law_drive(tag: Any, e: float, k: float, gain: float, bound: float, steady: float) -> float:
    """The drive ``s`` of the law named by ``tag``."""
    return _law(tag).drive(e, k, gain, bound, steady)


def law_potential(tag: Any, e: float, k: float, bound: float, steady: float) -> float:
    """The barrier's term ``P`` of V of the law named by ``tag``."""
    return _law(tag).potential(e, k, bound, steady)


# numba requires a typing function and its implementation to have the same signature, annotations
# included: the overloads below are left unannotated (hence the type: ignore).
@overload(law_gain, inline="always")
def _compiled_gain(tag, e, k, bound):  # type: ignore[no-untyped-def]
    fn = _law(tag).gain

    def call(tag, e, k, bound):  # type: ignore[no-untyped-def]
        return fn(e, k, bound)

    return call


@overload(law_drive, inline="always")
def _compiled_drive(tag, e, k, gain, bound, steady):  # type: ignore[no-untyped-def]
    fn = _law(tag).drive

    def call(tag, e, k, gain, bound, steady):  # type: ignore[no-untyped-def]
        return fn(e, k, gain, bound, steady)

    return call


@overload(law_potential, inline="always")
def _compiled_potential(tag, e, k, bound, steady):  # type: ignore[no-untyped-def]
    fn = _law(tag).potential

    def call(tag, e, k, bound, steady):  # type: ignore[no-untyped-def]
        return fn(e, k, bound, steady)

    return call


@njit(inline=True)
def axis_gains(tag: Any, gains: np.ndarray, kappa_max: float, obs: Any, e: np.ndarray, kappa: np.ndarray,
               kappa_u: np.ndarray, drive: np.ndarray) -> None:
    """The law's gains per axis for the error ``e (m,)`` with its constants ``gains (m,)`` (``k``):
    ``kappa`` (logged, capped at
    ``kappa_max``), ``kappa_u = κ − ρ̇/ρ`` (command) and the adaptation's ``drive``."""
    for i in range(e.shape[0]):
        ei = e[i]
        bound = active_bound(ei, obs.upper[i], obs.lower[i])
        steady = active_bound(ei, obs.steady_upper[i], obs.steady_lower[i])
        gain = law_gain(tag, ei, gains[i], bound)
        if gain > kappa_max:
            gain = kappa_max
        kappa[i] = gain
        kappa_u[i] = gain - obs.log_rate[i]
        drive[i] = law_drive(tag, ei, gains[i], gain, bound, steady)


@njit(inline=True)
def axis_potential(tag: Any, gains: np.ndarray, gamma: np.ndarray, obs: Any, phi_used: np.ndarray, phi_true: np.ndarray) -> float:
    """V on the true error with the active bound (finite outside the envelope)."""
    v = 0.0
    for i in range(obs.e_true.shape[0]):
        e = obs.e_true[i]
        v += law_potential(tag, e, gains[i], active_bound(e, obs.upper[i], obs.lower[i]),
                           active_bound(e, obs.steady_upper[i], obs.steady_lower[i]))
    return v + estimate_potential(gamma, phi_used, phi_true)


@njit(inline=True)
def gain_law_step(par: Any, st: Any, b: int, k: int, t: float, obs: Any, work: Any, out: Any, ev: Any) -> int:
    e = law_error(par.adapt, st, b, k, obs, work.e_law)
    axis_gains(par.tag, par.k[b], par.kappa_max[b], obs, e, out.kappa, work.kappa_u, work.drive)
    conditioning = square_command(par.adapt, st, b, obs, e, work, work.kappa_u, out)
    return guarded_adapt(par.adapt, st, b, k, obs, e, conditioning, work, out, ev)


@njit(inline=True)
def gain_law_lyapunov(par: Any, st: Any, b: int, obs: Any, out: Any, phi_true: np.ndarray) -> float:
    return axis_potential(par.tag, par.k[b], par.adapt.gamma[b], obs, out.phi_used, phi_true)


class GainLaw(Controller):
    """A square adaptive law with a gain ``k`` per axis and its cap ``kappa_max``, given by its
    compiled ``gain``, ``drive`` and ``potential`` (see the module); a subclass sets ``name``,
    ``Params``, ``lyapunov_title`` and the three functions."""

    Params: ClassVar[type[GainLawParams]] = GainLawParams
    Arrays = GainArrays
    step = gain_law_step
    lyapunov = gain_law_lyapunov
    gain: ClassVar[Any]
    drive: ClassVar[Any]
    potential: ClassVar[Any]

    @classmethod
    def check(cls, params: Any, dims: Dims) -> None:
        check_adaptive(params, dims)
        check_gains(params, dims)

    @classmethod
    def pack(cls, params: Sequence[Any], dims: Sequence[Dims]) -> tuple[GainArrays, AdaptiveState]:
        adaptive, state = pack_adaptive(params, dims)
        k, cap = pack_gains(params, dims)
        return GainArrays(adaptive, k, cap, ControllerTag(cls.name)), state

    @classmethod
    def initial_check(cls, params: Any, dims: Dims, q0: np.ndarray) -> None:
        check_invertible_start(params, dims, q0, square=True)
