"""The paper's adaptive prescribed-performance controller (eqs. 6, 7, 12, 14).

    κ_i = k_i (1 + tan²(π e_i² / (2 b_i²)))           eq. 7, capped at kappa_max
    u   = Ĵ⁻¹ (ẋ_d + (κ − ρ̇/ρ) e)                      eq. 6
    dφ̂/dt = −Γ Wᵀ(q, u) (β/b)² κ e                    eq. 12
    V   = Σ_i (k_i β_i² / π) tan(π e_i² / (2 b_i²)) + ½ φ̃ᵀ Γ⁻¹ φ̃    eq. 14

``b_i`` is the active bound (the one on the side of ``e_i``) and ``β_i`` its steady value.
For the paper's constant symmetric bounds ``b = β = Δ`` and ``ρ̇/ρ = 0``, so these are the
paper's equations exactly; for a time-varying or asymmetric funnel (``docs/funnel.md``) the
``ρ̇/ρ`` term follows the funnel and the weight ``(β/b)²`` keeps ``dV/dt = −Σ(β/b)²κ²e² ≤ 0``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple, Optional

import numpy as np
from pydantic import Field

from ..errors import ScenarioError
from ..maths.barrier import barrier_gain, barrier_potential
from ..maths.bounds import active_bound
from ..maths.jit import njit
from ..numbers import PositiveReal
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
from .base import Controller, Dims, register_controller

__all__ = ["PPCParams", "PPCArrays", "PPC", "GainPerAxisController", "barrier_gains", "barrier_gains_of", "barrier_lyapunov", "check_gains",
           "pack_barrier"]


class PPCParams(AdaptiveParams):
    k: list[PositiveReal] = Field(..., min_length=1, description="control gains k_i of eq. 7")
    kappa_max: Optional[PositiveReal] = Field(
        None,
        description="cap on each κ_i; default 1/T (larger makes the sampled loop e ← (1−κT)e overshoot). "
        "Outside the envelope (|e_i| >= Δ_i) κ_i is held at this cap",
    )


class PPCArrays(NamedTuple):
    """``adapt`` (the shared part), ``k (B, m)``, ``kappa_max (B,)``."""

    adapt: AdaptiveArrays
    k: np.ndarray
    kappa_max: np.ndarray


def check_gains(params, dims: Dims, key: str = "k") -> None:
    if len(getattr(params, key)) != dims.m:
        raise ScenarioError(f"expected {dims.m} values (one per task axis), got {len(getattr(params, key))}", key=key)


def pack_barrier(params: Sequence[PPCParams], dims: Sequence[Dims]) -> tuple[np.ndarray, np.ndarray]:
    """``k (B, m)`` and ``kappa_max (B,)`` (default ``1/T``)."""
    k = np.array([par.k for par in params], dtype=float).reshape(len(params), dims[0].m)
    cap = np.array([par.kappa_max if par.kappa_max is not None else 1.0 / d.period for par, d in zip(params, dims)],
                   dtype=float)
    return k, cap


@njit(inline=True)
def barrier_gains_of(k, kappa_max, obs, e, kappa, kappa_u, drive):
    """The gains of eq. 7 per axis for the error ``e (m,)``: ``kappa`` (logged), ``kappa_u =
    κ − ρ̇/ρ`` (command) and the adaptation's drive ``(β/b)² κ e``."""
    for i in range(e.shape[0]):
        ei = e[i]
        bound = active_bound(ei, obs.upper[i], obs.lower[i])
        steady = active_bound(ei, obs.steady_upper[i], obs.steady_lower[i])
        gain = barrier_gain(ei, k[i], bound)
        if gain > kappa_max:
            gain = kappa_max
        kappa[i] = gain
        kappa_u[i] = gain - obs.rate[i]
        weight = steady / bound
        drive[i] = (weight * weight * gain) * ei


@njit(inline=True)
def barrier_gains(k, kappa_max, obs, kappa, kappa_u, kappa_w):
    """The gains of eq. 7 per axis at the measured error: ``kappa`` (logged), ``kappa_u =
    κ − ρ̇/ρ`` (command) and ``kappa_w = (β/b)² κ`` (adaptation: its drive is ``kappa_w e``).
    For a caller that wants ``kappa_w`` itself (the tests of the funnel's weight); the laws
    call ``barrier_gains_of``, which gives the drive directly."""
    barrier_gains_of(k, kappa_max, obs, obs.e, kappa, kappa_u, kappa_w)
    for i in range(obs.e.shape[0]):
        e = obs.e[i]
        bound = active_bound(e, obs.upper[i], obs.lower[i])
        weight = active_bound(e, obs.steady_upper[i], obs.steady_lower[i]) / bound
        kappa_w[i] = weight * weight * kappa[i]


@njit(inline=True)
def barrier_lyapunov(k, gamma, obs, phi_used, phi_true):
    """Eq. 14 on the true error, with the active bound (finite outside the envelope)."""
    v = 0.0
    for i in range(obs.e_true.shape[0]):
        e = obs.e_true[i]
        v += barrier_potential(e, k[i], active_bound(e, obs.upper[i], obs.lower[i]),
                               active_bound(e, obs.steady_upper[i], obs.steady_lower[i]))
    return v + estimate_potential(gamma, phi_used, phi_true)


@njit(inline=True)
def ppc_step(par, st, b, k, t, obs, work, out, ev):
    e = law_error(par.adapt, st, b, k, obs, work.e_law)
    barrier_gains_of(par.k[b], par.kappa_max[b], obs, e, out.kappa, work.kappa_u, work.drive)
    conditioning = square_command(par.adapt, st, b, obs, e, work, work.kappa_u, out)
    return guarded_adapt(par.adapt, st, b, k, obs, e, conditioning, work, out, ev)


@njit(inline=True)
def ppc_lyapunov(par, st, b, obs, out, phi_true):
    return barrier_lyapunov(par.k[b], par.adapt.gamma[b], obs, out.phi_used, phi_true)


class GainPerAxisController(Controller):
    """The square adaptive laws with a gain ``k`` per axis and its cap ``kappa_max`` (``ppc`` and
    the rivals that replace only its gain, ``funnel_controller`` and ``bechlioulis_rovithakis``):
    their parameters checked, packed into ``Arrays(adapt, k, kappa_max)`` and their start checked
    the same way. A subclass sets ``name``, ``Params``, ``Arrays``, ``step`` and ``lyapunov``."""

    @classmethod
    def check(cls, params, dims):
        check_adaptive(params, dims)
        check_gains(params, dims)

    @classmethod
    def pack(cls, params, dims) -> tuple[NamedTuple, AdaptiveState]:
        adaptive, state = pack_adaptive(params, dims)
        k, cap = pack_barrier(params, dims)
        return cls.Arrays(adaptive, k, cap), state

    @classmethod
    def initial_check(cls, params, dims, q0):
        check_invertible_start(params, dims, q0, square=True)


@register_controller
class PPC(GainPerAxisController):
    """``u = Ĵ⁻¹(ẋ_d + κe)`` with the barrier gain of eq. 7 (see the module)."""

    name = "ppc"
    Params = PPCParams
    Arrays = PPCArrays
    step = ppc_step
    lyapunov = ppc_lyapunov
    lyapunov_title = "V (eq. 14)"

