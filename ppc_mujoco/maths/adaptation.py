"""The adaptive law (paper eq. 12) advanced over one control period, with the robust
modifications of adaptive control as options, and the projection of the estimate onto a
box (the paper's footnote 1)."""

from __future__ import annotations

import numpy as np

from .jit import njit

__all__ = ["adaptation_step", "clip", "regressor_norm2"]


@njit
def adaptation_step(phi: np.ndarray, w: np.ndarray, drive: np.ndarray, gamma: np.ndarray, period: float, scale: float,
                    sigma: float, centre: np.ndarray, out: np.ndarray) -> None:
    """Explicit Euler over the control period T of

        dφ̂/dt = −scale Γ Wᵀ(q, u) s − σ Γ (φ̂ − φ_c)

    ``out (p,) = φ̂ + T dφ̂/dt`` for ``phi gamma centre (p,)``, ``w (m, p)``, the drive
    ``s (m,)`` [m/s] (``κ e`` for eq. 12; a law's own weighting otherwise), ``scale`` [-]
    (1, or the normalisation ``1 / (1 + ‖W‖²)``), ``sigma`` [1/(s·Γ)] the σ-modification
    (leakage towards ``centre``; 0: off, the paper's law exactly)."""
    m, p = w.shape
    for j in range(p):
        s = 0.0
        for i in range(m):
            s += w[i, j] * drive[i]
        rate = -(scale * gamma[j]) * s
        if sigma > 0.0:
            rate -= sigma * gamma[j] * (phi[j] - centre[j])
        out[j] = phi[j] + period * rate


@njit
def regressor_norm2(w: np.ndarray) -> float:
    """``‖W‖²`` (Frobenius) of ``w (m, p)`` [1/s²]."""
    s = 0.0
    for i in range(w.shape[0]):
        for j in range(w.shape[1]):
            s += w[i, j] * w[i, j]
    return s


@njit
def clip(value: float, lower: float, upper: float) -> float:
    """``value`` held inside ``[lower, upper]``."""
    if value < lower:
        return lower
    if value > upper:
        return upper
    return value
