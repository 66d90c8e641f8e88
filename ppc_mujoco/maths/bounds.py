"""Performance bounds per task axis: the constant ``|e| < Δ`` of the paper and the
time-varying, asymmetric funnel of Bechlioulis and Rovithakis (``docs/funnel.md``).

The bound is ``−δ ρ(t) < e < ρ(t)`` with the performance function

    ρ(t) = (ρ0 − ρ∞) e^(−l t) + ρ∞;

the paper's constant ``Δ`` is ``ρ0 = ρ∞ = Δ``, ``l = 0``, ``δ = 1``, for which
``ρ(t) = Δ`` and ``ρ̇/ρ = 0`` exactly. The active bound is the one on the side ``e`` is on.
"""

from __future__ import annotations

import math

from .jit import njit

__all__ = ["bound_and_rate", "upper_bound", "bound_rate", "steady_bound", "active_bound", "bound_ratio"]


@njit(inline=True)
def bound_and_rate(t: float, rho0: float, rho_inf: float, rate: float) -> tuple[float, float]:
    """``(ρ(t), ρ̇(t) / ρ(t))`` from one ``exp``: ``(ρ0, 0)`` when ``l = 0`` (the bound does not
    shrink); the rate ≤ 0 for a shrinking funnel."""
    if rate == 0.0:
        return rho0, 0.0
    decay = (rho0 - rho_inf) * math.exp(-rate * t)
    upper = decay + rho_inf
    return upper, -rate * decay / upper


@njit
def upper_bound(t: float, rho0: float, rho_inf: float, rate: float) -> float:
    """``ρ(t)`` [m] (``ρ0`` for all t when ``l = 0``: the bound does not shrink)."""
    return bound_and_rate(t, rho0, rho_inf, rate)[0]


@njit
def bound_rate(t: float, rho0: float, rho_inf: float, rate: float) -> float:
    """``ρ̇(t) / ρ(t)`` [1/s]: ≤ 0 for a shrinking funnel, 0 for a constant bound."""
    return bound_and_rate(t, rho0, rho_inf, rate)[1]


@njit(inline=True)
def steady_bound(rho0: float, rho_inf: float, rate: float) -> float:
    """``ρ(t → ∞)`` [m]: ``ρ∞`` for a funnel that shrinks (``l > 0``), ``ρ0`` for one that does not."""
    return rho_inf if rate > 0.0 else rho0


@njit(inline=True)
def active_bound(e: float, upper: float, lower: float) -> float:
    """The bound on the side of ``e``: ``upper`` where ``e ≥ 0``, else ``lower`` (magnitudes)."""
    return upper if e >= 0.0 else lower


@njit(inline=True)
def bound_ratio(e: float, upper: float, lower: float) -> float:
    """``e / upper`` for ``e ≥ 0``, ``−e / lower`` below: 1 on the bound, > 1 outside."""
    return e / upper if e >= 0.0 else -e / lower
