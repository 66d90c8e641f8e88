"""The prescribed-performance barrier (paper eqs. 7 and 14), per task axis.

``bound`` is the bound on the side the error is on (``Δ_i`` for the paper's constant
symmetric bounds; the active bound ``b_i(t)`` of a funnel, ``ppc_mujoco.maths.bounds``);
``steady`` is its value as t → ∞ (``β_i``; ``Δ_i`` again for constant bounds).

This is the one place the barrier gain is written: the kernels of every controller that
uses it, single runs, sweeps, studies and both engines all call ``barrier_gain``.
"""

from __future__ import annotations

import math

from .jit import njit

__all__ = ["RATIO_MAX", "barrier_ratio", "barrier_gain", "barrier_potential"]

#: Largest value of ``e_i² / b_i²`` fed to the barrier. The pole is at 1 and ``tan`` is
#: periodic past it, so outside the envelope (``|e_i| ≥ b_i``, possible only when the
#: plant departs from the ideal) the ratio is held just below it: κ and V stay finite.
RATIO_MAX = 1.0 - 1e-9


@njit
def barrier_ratio(e, bound):
    """``r = min(e² / b², RATIO_MAX)`` [-]: 0 on the desired path, just below 1 on the bound."""
    r = e / bound
    r = r * r
    return r if r < RATIO_MAX else RATIO_MAX


@njit
def barrier_gain(e, k, bound):
    """Eq. 7: ``κ = k (1 + tan²(π e² / (2 b²)))`` [1/s]; grows without bound as ``|e| → b``."""
    tan = math.tan(0.5 * math.pi * barrier_ratio(e, bound))
    return k * (1.0 + tan * tan)


@njit
def barrier_potential(e, k, bound, steady):
    """The barrier's term of V (eq. 14): ``(k β² / π) tan(π e² / (2 b²))`` [m²/s]."""
    return k * steady * steady / math.pi * math.tan(0.5 * math.pi * barrier_ratio(e, bound))
