"""The paper's baseline (Fig. 1): the same law and adaptation with κ constant,

    u = Ĵ⁻¹(ẋ_d + κ e),   dφ̂/dt = −Γ Wᵀ(q, u) κ e,   V = ½ eᵀκe + ½ φ̃ᵀΓ⁻¹φ̃,

whose derivative under ideal kinematics is ``−eᵀκ²e``, as eq. 19 is for the barrier.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from pydantic import Field

from ..maths.jit import njit
from ..reals import PositiveReal
from .adaptive import (
    AdaptiveArrays,
    AdaptiveParams,
    AdaptiveState,
    check_adaptive,
    check_invertible_start,
    guarded_adapt,
    law_error,
    pack_adaptive,
    square_command,
)
from .base import Controller, Dims, register_controller
from .gain_law import check_gains

__all__ = ["ConstantGainParams", "ConstantGainArrays", "ConstantGain"]


class ConstantGainParams(AdaptiveParams):
    kappa: list[PositiveReal] = Field(..., min_length=1, description="constant diagonal of κ [1/s]")


class ConstantGainArrays(NamedTuple):
    """``adapt`` (the shared part), ``kappa (B, m)``."""

    adapt: AdaptiveArrays
    kappa: np.ndarray


@njit(inline=True)
def constant_gain_step(par: Any, st: Any, b: int, k: int, t: float, obs: Any, work: Any, out: Any, ev: Any) -> int:
    e = law_error(par.adapt, st, b, k, obs, work.e_law)
    for i in range(e.shape[0]):
        out.kappa[i] = par.kappa[b, i]
        work.drive[i] = par.kappa[b, i] * e[i]
    conditioning = square_command(par.adapt, st, b, obs, e, work, out.kappa, out)
    return guarded_adapt(par.adapt, st, b, k, obs, e, conditioning, work, out, ev)


@njit(inline=True)
def constant_gain_lyapunov(par: Any, st: Any, b: int, obs: Any, out: Any, phi_true: np.ndarray) -> float:
    v = 0.0
    for i in range(obs.e_true.shape[0]):
        e = obs.e_true[i]
        v += par.kappa[b, i] * (e * e)
    a = 0.0
    for j in range(out.phi_used.shape[0]):
        f = phi_true[j] - out.phi_used[j]
        a += f * f / par.adapt.gamma[b, j]
    return 0.5 * v + 0.5 * a


@register_controller
class ConstantGain(Controller):
    """``u = Ĵ⁻¹(ẋ_d + κe)``, ``dφ̂/dt = −Γ Wᵀ κ e`` with ``κ = diag(kappa)`` fixed."""

    name = "constant_gain"
    Params = ConstantGainParams
    Arrays = ConstantGainArrays
    step = constant_gain_step
    lyapunov = constant_gain_lyapunov
    lyapunov_title = "V = ½ eᵀκe + ½ φ̃ᵀΓ⁻¹φ̃"
    start_inside_bounds = False

    @classmethod
    def check(cls, params: Any, dims: Dims) -> None:
        check_adaptive(params, dims)
        check_gains(params, dims, "kappa")

    @classmethod
    def pack(cls, params: Sequence[Any], dims: Sequence[Dims]) -> tuple[ConstantGainArrays, AdaptiveState]:
        adaptive, state = pack_adaptive(params, dims)
        kappa = np.array([par.kappa for par in params], dtype=float).reshape(len(params), dims[0].m)
        return ConstantGainArrays(adaptive, kappa), state

    @classmethod
    def initial_check(cls, params: Any, dims: Dims, q0: np.ndarray) -> None:
        check_invertible_start(params, dims, q0, square=True)
