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

from ..maths.barrier import log_error_drive, log_error_gain, log_error_potential
from ..maths.jit import njit
from .base import register_controller
from .gain_law import GainLaw
from .ppc import PPCParams

__all__ = ["BechlioulisRovithakisParams", "BechlioulisRovithakis", "br_drive"]


class BechlioulisRovithakisParams(PPCParams):
    """The ``ppc`` block: ``k`` (the gain at ``e = 0``), ``kappa_max``, the adaptation and its options."""


@njit(inline=True)
def br_drive(e: float, k: float, gain: float, bound: float, steady: float) -> float:
    """The drive ``s`` of the log transformation (the derivative of its own barrier, not ``κ e``)."""
    return log_error_drive(e, k, bound, steady)


@register_controller
class BechlioulisRovithakis(GainLaw):
    """``u = Ĵ⁻¹(ẋ_d + (k b/2) ε)`` with ``ε = ln((1 + e/b)/(1 − e/b))`` (see the module)."""

    name = "bechlioulis_rovithakis"
    Params = BechlioulisRovithakisParams
    gain = log_error_gain
    drive = br_drive
    potential = log_error_potential
    lyapunov_title = "V = Σ k β² ε² / 8 + ½ φ̃ᵀΓ⁻¹φ̃"
