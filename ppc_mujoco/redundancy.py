"""Redundant arms (more joints than task coordinates): the damped pseudo-inverse, the
null-space projector and null-space tasks, as pure functions vectorised over leading
batch axes. Used by ``controllers/ppc_redundant.py``; the argument is in
``docs/redundant.md``.

Shapes: ``j`` ``(..., m, n)`` with ``m < n``; ``q`` and the tasks ``(..., n)``; joint
limits ``(n, 2)`` [rad or m].
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "damped_pseudo_inverse",
    "null_space_projector",
    "joint_limit_gradient",
    "posture_gradient",
]


def damped_pseudo_inverse(j: np.ndarray, sigma_min: float, damping: float) -> tuple[np.ndarray, np.ndarray]:
    """``J⁺`` ``(..., n, m)`` and the damping ``λ²`` used ``(...,)``.

    Variable damping (Nakamura–Hanafusa, Maciejewski–Klein): with ``σ`` the smallest
    singular value of ``J``, ``λ² = (1 − (σ/σ_min)²) damping²`` when ``σ < σ_min`` and 0
    otherwise, and ``J⁺ = V diag(σ_k / (σ_k² + λ²)) Uᵀ``. Away from singularities this is
    the exact Moore–Penrose inverse, so ``J J⁺ = I``.
    """
    u, s, vt = np.linalg.svd(j, full_matrices=False)  # u (..., m, m), s (..., m), vt (..., m, n)
    low = s[..., -1]
    lam2 = np.where(low < sigma_min, (1.0 - (low / sigma_min) ** 2) * damping**2, 0.0)
    inv = s / (s**2 + lam2[..., None])
    return np.einsum("...kn,...k,...mk->...nm", vt, inv, u), lam2


def null_space_projector(j: np.ndarray, j_pinv: np.ndarray) -> np.ndarray:
    """``I − J⁺ J`` ``(..., n, n)``: joint motions that leave ``J q̇`` unchanged (exactly when λ = 0)."""
    n = j.shape[-1]
    return np.eye(n) - j_pinv @ j


def joint_limit_gradient(q: np.ndarray, joint_range: np.ndarray) -> np.ndarray:
    """``∂H/∂q`` ``(..., n)`` of the joint-limit criterion of Zghal, Dubey and Euler (1990),

        H(q) = Σ_i (q_max,i − q_min,i)² / (4 (q_max,i − q_i)(q_i − q_min,i)),

    which is 1 per joint at mid-range and grows without bound at either limit. Joints
    without finite limits contribute 0. Descending it (``z = −k ∂H/∂q``) pushes each joint
    away from its nearer limit, the harder the closer it is.
    """
    q = np.asarray(q, dtype=float)
    lo, hi = np.asarray(joint_range, dtype=float).T
    finite = np.isfinite(lo) & np.isfinite(hi)
    lo_f, hi_f = np.where(finite, lo, -1.0), np.where(finite, hi, 1.0)
    grad = (hi_f - lo_f) ** 2 * (2 * q - hi_f - lo_f) / (4 * (hi_f - q) ** 2 * (q - lo_f) ** 2)
    return np.where(finite, grad, 0.0)


def posture_gradient(q: np.ndarray, q_rest: np.ndarray) -> np.ndarray:
    """``∂H/∂q = q − q_rest`` of ``H = ½ ‖q − q_rest‖²``."""
    return np.asarray(q, dtype=float) - np.asarray(q_rest, dtype=float)
