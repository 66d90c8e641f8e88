"""The adaptive law (paper eq. 12) advanced over one control period, and the projection of
the estimate onto a box (the paper's footnote 1)."""

from __future__ import annotations

from .jit import njit

__all__ = ["adaptation_step", "clip"]


@njit
def adaptation_step(phi, w, kappa, e, gamma, period, out):
    """Explicit Euler over the control period T of ``dφ̂/dt = −Γ Wᵀ(q, u) κ e`` (eq. 12):
    ``out (p,) = φ̂ + T (−Γ Wᵀ κ e)`` for ``phi gamma (p,)``, ``w (m, p)``, ``kappa e (m,)``."""
    m, p = w.shape
    for j in range(p):
        s = 0.0
        for i in range(m):
            s += w[i, j] * (kappa[i] * e[i])
        out[j] = phi[j] + period * (-gamma[j] * s)


@njit
def clip(value, lower, upper):
    """``value`` held inside ``[lower, upper]``."""
    if value < lower:
        return lower
    if value > upper:
        return upper
    return value
