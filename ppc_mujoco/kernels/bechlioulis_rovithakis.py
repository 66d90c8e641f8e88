"""The Bechlioulis–Rovithakis prescribed-performance law with the log error transformation,
on the paper's adaptive Jacobian (a rival of eq. 7 on the same scenarios):

    ξ_i = e_i / b_i,   ε_i = ln((1 + ξ_i) / (1 − ξ_i))              the transformed error
    u   = Ĵ⁻¹ (ẋ_d + (k b / 2) ε − (ρ̇/ρ) e)                         i.e. κ_i = k_i artanh(ξ_i)/ξ_i
    dφ̂/dt = −Γ Wᵀ(q, u) s,   s_i = k_i β_i² artanh(ξ_i) / (b_i (1 − ξ_i²))
    V   = Σ_i (k_i β_i² / 8) ε_i² + ½ φ̃ᵀ Γ⁻¹ φ̃

``b_i`` is the active bound, ``β_i`` its steady value (``Δ_i`` for the paper's bounds). The
gain is scaled so that near ``e = 0`` the law is the paper's (``κ → k``, ``s → (β/b)² k e``);
it differs near the bound, where ``κ e`` grows like ``ln(1/(b − |e|))`` (eq. 7: like
``(b − |e|)⁻²``). Under ideal kinematics ``ė = −κe − Wφ̃ + (ρ̇/ρ) e``, so
``dV/dt = −Σ s_i κ_i e_i ≤ 0`` for constant bounds: V is a barrier (``ε → ∞`` on the
bound) and the bound holds. ``κ`` is capped at ``kappa_max`` (default 1/T), as for ``ppc``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..maths.barrier import log_error_drive, log_error_gain, log_error_potential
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

__all__ = ["BechlioulisRovithakisParams", "BechlioulisRovithakisArrays", "BechlioulisRovithakis", "log_error_gains"]


class BechlioulisRovithakisParams(PPCParams):
    """The ``ppc`` block: ``k`` (the gain at ``e = 0``), ``kappa_max``, the adaptation and its options."""


class BechlioulisRovithakisArrays(NamedTuple):
    """``adapt`` (the shared part), ``k (B, m)``, ``kappa_max (B,)``."""

    adapt: AdaptiveArrays
    k: np.ndarray
    kappa_max: np.ndarray


@njit(inline=True)
def log_error_gains(k, kappa_max, obs, e, kappa, kappa_u, drive):
    """Per axis for the error ``e (m,)``: ``kappa = k artanh(ξ)/ξ`` (logged, capped),
    ``kappa_u = κ − ρ̇/ρ`` (command) and the drive ``s`` of the adaptive law."""
    for i in range(e.shape[0]):
        ei = e[i]
        bound = active_bound(ei, obs.upper[i], obs.lower[i])
        steady = active_bound(ei, obs.steady_upper[i], obs.steady_lower[i])
        gain = log_error_gain(ei, k[i], bound)
        if gain > kappa_max:
            gain = kappa_max
        kappa[i] = gain
        kappa_u[i] = gain - obs.rate[i]
        drive[i] = log_error_drive(ei, k[i], bound, steady)


@njit(inline=True)
def br_step(par, st, b, k, t, obs, work, out, ev):
    e = law_error(par.adapt, st, b, k, obs, work.e_law)
    log_error_gains(par.k[b], par.kappa_max[b], obs, e, out.kappa, work.kappa_u, work.drive)
    conditioning = square_command(par.adapt, st, b, obs, e, work, work.kappa_u, out)
    return guarded_adapt(par.adapt, st, b, k, obs, e, conditioning, work, out, ev)


@njit(inline=True)
def br_lyapunov(par, st, b, obs, out, phi_true):
    v = 0.0
    for i in range(obs.e_true.shape[0]):
        e = obs.e_true[i]
        v += log_error_potential(e, par.k[b, i], active_bound(e, obs.upper[i], obs.lower[i]),
                                 active_bound(e, obs.steady_upper[i], obs.steady_lower[i]))
    return v + estimate_potential(par.adapt.gamma[b], out.phi_used, phi_true)


@register_controller
class BechlioulisRovithakis(GainPerAxisController):
    """``u = Ĵ⁻¹(ẋ_d + (k b/2) ε)`` with ``ε = ln((1 + e/b)/(1 − e/b))`` (see the module)."""

    name = "bechlioulis_rovithakis"
    Params = BechlioulisRovithakisParams
    Arrays = BechlioulisRovithakisArrays
    step = br_step
    lyapunov = br_lyapunov
    lyapunov_title = "V = Σ k β² ε² / 8 + ½ φ̃ᵀΓ⁻¹φ̃"

