"""Time-varying and asymmetric performance bounds (Bechlioulis–Rovithakis funnels).

The bound on ``e_i`` is ``−δ_i ρ_i(t) < e_i < ρ_i(t)`` with the performance function

    ρ_i(t) = (ρ0_i − ρ∞_i) e^(−l_i t) + ρ∞_i,

and the paper's constant ``Δ_i`` is the case ``ρ0 = ρ∞ = Δ``, ``δ = 1``. The law that keeps
the barrier argument (derivation in ``docs/funnel.md``): with the active bound
``b_i = ρ_i`` if ``e_i ≥ 0`` else ``δ_i ρ_i`` and ``β_i`` the same at ``t → ∞``,

    κ_i = k_i (1 + tan²(π e_i² / (2 b_i²)))            (eq. 7 with Δ_i → b_i(t))
    u   = Ĵ⁻¹ (ẋ_d + (κ − ρ̇/ρ) e)                       (the ρ̇/ρ term follows the funnel)
    dφ̂/dt = −Γ Wᵀ(q, u) (β/b)² κ e
    V   = Σ_i (k_i β_i² / π) tan(π e_i² / (2 b_i²)) + ½ φ̃ᵀ Γ⁻¹ φ̃,   dV/dt = −Σ_i (β_i/b_i)² κ_i² e_i² ≤ 0.

Shapes: ``t`` ``(...,)`` [s]; ``e`` and the bounds ``(..., m)`` [m]; everything broadcasts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .laws import RATIO_MAX, barrier_ratio

__all__ = [
    "PerformanceBounds",
    "performance_function",
    "performance_rate",
    "active_bound",
    "lyapunov_funnel",
]


def performance_function(t, rho0, rho_inf, l) -> np.ndarray:
    """``ρ(t) = (ρ0 − ρ∞) e^(−l t) + ρ∞`` [m]: ``t`` ``(...,)``, the rest ``(m,)`` -> ``(..., m)``."""
    t = np.asarray(t, dtype=float)[..., None]
    return (np.asarray(rho0) - np.asarray(rho_inf)) * np.exp(-np.asarray(l) * t) + np.asarray(rho_inf)


def performance_rate(t, rho0, rho_inf, l) -> np.ndarray:
    """``ρ̇/ρ`` [1/s] ``(..., m)``: ≤ 0 for a shrinking funnel, 0 for a constant bound."""
    t = np.asarray(t, dtype=float)[..., None]
    decay = (np.asarray(rho0) - np.asarray(rho_inf)) * np.exp(-np.asarray(l) * t)
    return -np.asarray(l) * decay / (decay + np.asarray(rho_inf))


def active_bound(e, upper, lower) -> np.ndarray:
    """The bound on the side ``e`` is on: ``upper`` where ``e ≥ 0``, else ``lower`` (both > 0)."""
    return np.where(np.asarray(e) >= 0, upper, lower)


def lyapunov_funnel(e, phi_tilde, k, bound, beta, gamma) -> np.ndarray:
    """``V = Σ_i (k_i β_i² / π) tan(π e_i² / (2 b_i²)) + ½ φ̃ᵀ Γ⁻¹ φ̃`` with ``b`` the active
    bound at this instant and ``β`` its steady value; eq. 14 when ``b = β = Δ``. Infinite
    outside the funnel."""
    r = barrier_ratio(e, bound)
    beta = np.asarray(beta)
    barrier = np.where(r < 1.0, np.asarray(k) * beta**2 / np.pi * np.tan(0.5 * np.pi * np.minimum(r, RATIO_MAX)), np.inf)
    return barrier.sum(axis=-1) + 0.5 * np.sum(np.asarray(phi_tilde) ** 2 / np.asarray(gamma), axis=-1)


@dataclass(frozen=True, eq=False)
class PerformanceBounds:
    """``−lower_i ρ_i(t) < e_i < ρ_i(t)`` for each task coordinate.

    Attributes:
      rho0, rho_inf: ``(m,)`` bound at t = 0 and as t → ∞ [m], both > 0.
      rate: ``(m,)`` decay rate ``l`` [1/s], ≥ 0.
      lower: ``(m,)`` the factor ``δ`` of the lower bound (1: symmetric).
    """

    rho0: np.ndarray
    rho_inf: np.ndarray
    rate: np.ndarray
    lower: np.ndarray

    @classmethod
    def constant(cls, delta, lower=None) -> "PerformanceBounds":
        """The paper's ``|e_i| < Δ_i`` (or ``−δ_i Δ_i < e_i < Δ_i``)."""
        delta = np.asarray(delta, dtype=float)
        low = np.ones_like(delta) if lower is None else np.asarray(lower, dtype=float)
        return cls(delta, delta, np.zeros_like(delta), low)

    @property
    def time_varying(self) -> bool:
        return bool(np.any((self.rho0 != self.rho_inf) & (self.rate > 0)))

    @property
    def symmetric(self) -> bool:
        return bool(np.all(self.lower == 1.0))

    def upper_at(self, t) -> np.ndarray:
        """``ρ(t)`` ``(..., m)`` [m]."""
        if not self.time_varying:
            return np.broadcast_to(self.rho0, np.shape(t) + self.rho0.shape).copy()
        return performance_function(t, self.rho0, self.rho_inf, self.rate)

    def lower_at(self, t) -> np.ndarray:
        """``δ ρ(t)`` ``(..., m)`` [m], the magnitude of the lower bound."""
        return self.lower * self.upper_at(t)

    def rate_at(self, t) -> np.ndarray:
        """``ρ̇/ρ`` ``(..., m)`` [1/s]."""
        if not self.time_varying:
            return np.zeros(np.shape(t) + self.rho0.shape)
        return performance_rate(t, self.rho0, self.rho_inf, self.rate)

    def describe(self) -> str:
        def v(a):
            return "[" + ", ".join(f"{x:g}" for x in a) + "]"

        if not self.time_varying:
            text = f"|e_i| < Delta = {v(self.rho0)} m" if self.symmetric else f"-{v(self.lower)} Delta < e < Delta = {v(self.rho0)} m"
        else:
            text = f"rho(t) = (rho0 - rho_inf) exp(-l t) + rho_inf, rho0 = {v(self.rho0)}, rho_inf = {v(self.rho_inf)} m, l = {v(self.rate)} 1/s"
            if not self.symmetric:
                text += f", lower = -{v(self.lower)} rho"
        return text
