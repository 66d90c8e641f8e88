"""A funnel controller (Ilchmann's gain ``1/(ρ − |e|)``) on the paper's adaptive Jacobian, a
rival of eq. 7 on the same scenarios:

    κ_i = k_i b_i / (b_i − |e_i|) = k_i / (1 − |ξ_i|)             (k_i at e = 0), capped at kappa_max
    u   = Ĵ⁻¹ (ẋ_d + (κ − ρ̇/ρ) e)
    dφ̂/dt = −Γ Wᵀ(q, u) (β/b)² κ e
    V   = Σ_i k_i β_i² (−|ξ_i| − ln(1 − |ξ_i|)) + ½ φ̃ᵀ Γ⁻¹ φ̃

``ξ_i = e_i / b_i`` with the active bound ``b_i``. The barrier term's derivative in ``ξ`` is
``β² κ ξ``, exactly as for eq. 14, so under ideal kinematics ``dV/dt = −Σ (β/b)² κ² e² ≤ 0``
for constant bounds, and V grows without bound on the funnel's edge (a log barrier). The gain
grows like ``(b − |e|)⁻¹`` near the bound, more gently than eq. 7's ``(b − |e|)⁻²``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..maths.barrier import funnel_gain, funnel_potential
from ..maths.bounds import active_bound
from ..maths.jit import njit
from .adaptive import (
    AdaptiveArrays,
    estimate_potential,
    guarded_adapt,
    law_error,
    square_command,
)
from .base import register_controller
from .ppc import GainPerAxisController, PPCParams

__all__ = ["FunnelControllerParams", "FunnelControllerArrays", "FunnelController", "funnel_gains"]


class FunnelControllerParams(PPCParams):
    """The ``ppc`` block: ``k`` (the gain at ``e = 0``), ``kappa_max``, the adaptation and its options."""


class FunnelControllerArrays(NamedTuple):
    """``adapt`` (the shared part), ``k (B, m)``, ``kappa_max (B,)``."""

    adapt: AdaptiveArrays
    k: np.ndarray
    kappa_max: np.ndarray


@njit(inline=True)
def funnel_gains(k, kappa_max, obs, e, kappa, kappa_u, drive):
    """Per axis for the error ``e (m,)``: ``kappa = k / (1 − |ξ|)`` (logged, capped),
    ``kappa_u = κ − ρ̇/ρ`` (command) and the drive ``(β/b)² κ e``."""
    for i in range(e.shape[0]):
        ei = e[i]
        bound = active_bound(ei, obs.upper[i], obs.lower[i])
        steady = active_bound(ei, obs.steady_upper[i], obs.steady_lower[i])
        gain = funnel_gain(ei, k[i], bound)
        if gain > kappa_max:
            gain = kappa_max
        kappa[i] = gain
        kappa_u[i] = gain - obs.rate[i]
        weight = steady / bound
        drive[i] = (weight * weight * gain) * ei


@njit(inline=True)
def funnel_step(par, st, b, k, t, obs, work, out, ev):
    e = law_error(par.adapt, st, b, k, obs, work.e_law)
    funnel_gains(par.k[b], par.kappa_max[b], obs, e, out.kappa, work.kappa_u, work.drive)
    conditioning = square_command(par.adapt, st, b, obs, e, work, work.kappa_u, out)
    return guarded_adapt(par.adapt, st, b, k, obs, e, conditioning, work, out, ev)


@njit(inline=True)
def funnel_lyapunov(par, st, b, obs, out, phi_true):
    v = 0.0
    for i in range(obs.e_true.shape[0]):
        e = obs.e_true[i]
        v += funnel_potential(e, par.k[b, i], active_bound(e, obs.upper[i], obs.lower[i]),
                              active_bound(e, obs.steady_upper[i], obs.steady_lower[i]))
    return v + estimate_potential(par.adapt.gamma[b], out.phi_used, phi_true)


@register_controller
class FunnelController(GainPerAxisController):
    """``u = Ĵ⁻¹(ẋ_d + κe)`` with the funnel gain ``κ = k b / (b − |e|)`` (see the module)."""

    name = "funnel_controller"
    Params = FunnelControllerParams
    Arrays = FunnelControllerArrays
    step = funnel_step
    lyapunov = funnel_lyapunov
    lyapunov_title = "V = Σ k β² (−|ξ| − ln(1 − |ξ|)) + ½ φ̃ᵀΓ⁻¹φ̃"

