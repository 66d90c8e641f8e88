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

from typing import Any

import numpy as np

from ..maths.barrier import barrier_gain, barrier_potential
from ..maths.jit import njit
from .base import ControllerTag, register_controller
from .gain_law import GainLaw, GainLawParams, axis_gains, axis_potential, check_gains, weighted_drive
from .gain_law import pack_gains as pack_barrier

__all__ = ["PPCParams", "PPC", "barrier_gains_of", "barrier_lyapunov", "check_gains", "pack_barrier"]


class PPCParams(GainLawParams):
    # no docstring: the schema's description of the ppc block stays the one of its fields
    pass


#: The law's name as ``ppc_redundant`` (which shares its gains and V) passes it to the skeleton.
_PPC = ControllerTag("ppc")


@njit(inline=True)
def barrier_gains_of(gains: np.ndarray, kappa_max: float, obs: Any, e: np.ndarray, kappa: np.ndarray,
                     kappa_u: np.ndarray, drive: np.ndarray) -> None:
    """The gains of eq. 7 per axis for the error ``e (m,)``: ``kappa`` (logged), ``kappa_u =
    κ − ρ̇/ρ`` (command) and the adaptation's drive ``(β/b)² κ e``."""
    axis_gains(_PPC, gains, kappa_max, obs, e, kappa, kappa_u, drive)


@njit(inline=True)
def barrier_lyapunov(gains: np.ndarray, gamma: np.ndarray, obs: Any, phi_used: np.ndarray, phi_true: np.ndarray) -> float:
    """Eq. 14 on the true error, with the active bound (finite outside the envelope)."""
    return axis_potential(_PPC, gains, gamma, obs, phi_used, phi_true)


@register_controller
class PPC(GainLaw):
    """``u = Ĵ⁻¹(ẋ_d + κe)`` with the barrier gain of eq. 7 (see the module)."""

    name = "ppc"
    Params = PPCParams
    gain = barrier_gain
    drive = weighted_drive
    potential = barrier_potential
    lyapunov_title = "V (eq. 14)"
