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

from ..maths.barrier import funnel_gain, funnel_potential
from .base import register_controller
from .gain_law import GainLaw, weighted_drive
from .ppc import PPCParams

__all__ = ["FunnelControllerParams", "FunnelController"]


class FunnelControllerParams(PPCParams):
    """The ``ppc`` block: ``k`` (the gain at ``e = 0``), ``kappa_max``, the adaptation and its options."""


@register_controller
class FunnelController(GainLaw):
    """``u = Ĵ⁻¹(ẋ_d + κe)`` with the funnel gain ``κ = k b / (b − |e|)`` (see the module)."""

    name = "funnel_controller"
    Params = FunnelControllerParams
    gain = funnel_gain
    drive = weighted_drive
    potential = funnel_potential
    lyapunov_title = "V = Σ k β² (−|ξ| − ln(1 − |ξ|)) + ½ φ̃ᵀΓ⁻¹φ̃"
