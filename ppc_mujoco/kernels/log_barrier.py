"""The log barrier Lyapunov function of Tee, Ge and Tay (Automatica 45, 2009) on the paper's
adaptive Jacobian, a rival of eq. 7 on the same scenarios:

    κ_i = k_i / (1 − ξ_i²) = k_i b_i² / (b_i² − e_i²)             (k_i at e = 0), capped at kappa_max
    u   = Ĵ⁻¹ (ẋ_d + (κ − ρ̇/ρ) e)
    dφ̂/dt = −Γ Wᵀ(q, u) (β/b)² κ e
    V   = Σ_i (k_i β_i² / 2) ln(1 / (1 − ξ_i²)) + ½ φ̃ᵀ Γ⁻¹ φ̃

``ξ_i = e_i / b_i`` with the active bound ``b_i``. The barrier term's derivative in ``ξ`` is
``k β² ξ / (1 − ξ²) = β² κ ξ``, as for eq. 14 and the funnel gain, so under ideal kinematics
``dV/dt = −Σ (β/b)² κ² e² ≤ 0`` for constant bounds and V grows without bound on the edge.
The gain grows like ``(b − |e|)⁻¹`` near the bound (eq. 7: ``(b − |e|)⁻²``), smoothly through
``e = 0`` (the funnel gain has a kink there).

This file is the whole law: its formulas, its parameter block and its registration.
"""

from __future__ import annotations

import math

from ..maths.barrier import bound_fraction
from ..maths.jit import njit
from .base import register_controller
from .gain_law import GainLaw, weighted_drive
from .ppc import PPCParams

__all__ = ["LogBarrierParams", "LogBarrier", "log_barrier_gain", "log_barrier_potential"]


class LogBarrierParams(PPCParams):
    """The ``ppc`` block: ``k`` (the gain at ``e = 0``), ``kappa_max``, the adaptation and its options."""


@njit
def log_barrier_gain(e: float, k: float, bound: float) -> float:
    """``κ = k / (1 − ξ²)`` [1/s]: ``k`` at ``e = 0``, without bound as ``|e| → b``."""
    x = bound_fraction(e, bound)
    return k / (1.0 - x * x)


@njit
def log_barrier_potential(e: float, k: float, bound: float, steady: float) -> float:
    """``(k β² / 2) ln(1 / (1 − ξ²))`` [m²/s], whose derivative in ``ξ`` is ``β² κ ξ``."""
    x = bound_fraction(e, bound)
    return -0.5 * k * steady * steady * math.log1p(-x * x)


@register_controller
class LogBarrier(GainLaw):
    """``u = Ĵ⁻¹(ẋ_d + κe)`` with ``κ = k / (1 − (e/b)²)`` (see the module)."""

    name = "log_barrier"
    Params = LogBarrierParams
    gain = log_barrier_gain
    drive = weighted_drive
    potential = log_barrier_potential
    lyapunov_title = "V = Σ (k β²/2) ln(1/(1 − ξ²)) + ½ φ̃ᵀΓ⁻¹φ̃"
