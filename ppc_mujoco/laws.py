"""The paper's control and adaptation laws as pure functions (eqs. 6, 7, 12, 14).

Shapes: ``e``, ``k``, ``delta`` are ``(..., n)``; matrices carry trailing ``(n, n)``
or ``(n, p)`` axes; every function broadcasts over leading batch axes.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "barrier_ratio",
    "barrier_gain",
    "control_law",
    "adaptation_rate",
    "lyapunov_ppc",
    "lyapunov_constant_gain",
]

#: Largest value of ``e_i² / Δ_i²`` fed to the barrier; beyond it the gain is held
#: (the barrier's pole is at 1 and ``tan`` is periodic past it).
RATIO_MAX = 1.0 - 1e-9


def barrier_ratio(e: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """``r_i = e_i² / Δ_i²`` [-]: 0 on the desired path, 1 on the bound."""
    return (np.asarray(e) / np.asarray(delta)) ** 2


def barrier_gain(e: np.ndarray, k: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """Eq. 7: ``κ_i = k_i (1 + tan²(π e_i² / (2 Δ_i²)))``, the diagonal of κ ``(..., n)``.

    Grows without bound as ``|e_i| → Δ_i``. For ``|e_i| ≥ Δ_i`` (outside the envelope,
    where the formula has no meaning) the ratio is held just below the pole, so the
    value stays finite; callers cap it further (see ``PPCController``).
    """
    r = np.minimum(barrier_ratio(e, delta), RATIO_MAX)
    return np.asarray(k) * (1.0 + np.tan(0.5 * np.pi * r) ** 2)


def control_law(j_hat: np.ndarray, xdot_d: np.ndarray, kappa: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Eq. 6: ``u = Ĵ⁻¹ (ẋ_d + κ e)`` [rad/s]; ``j_hat`` ``(..., n, n)``, κ its diagonal."""
    rhs = np.asarray(xdot_d) + np.asarray(kappa) * np.asarray(e)
    return np.linalg.solve(j_hat, rhs[..., None])[..., 0]


def adaptation_rate(w: np.ndarray, kappa: np.ndarray, e: np.ndarray, gamma: np.ndarray) -> np.ndarray:
    """Eq. 12: ``dφ̂/dt = −Γ Wᵀ(q, u) κ e`` ``(..., p)``; ``w`` ``(..., n, p)``, Γ its diagonal ``(..., p)``."""
    ke = np.asarray(kappa) * np.asarray(e)
    return -np.asarray(gamma) * np.einsum("...ip,...i->...p", w, ke)


def lyapunov_ppc(e: np.ndarray, phi_tilde: np.ndarray, k: np.ndarray, delta: np.ndarray, gamma: np.ndarray) -> np.ndarray:
    """Eq. 14: ``V = Σ_i (Δ_i² k_i / π) tan(π e_i² / (2 Δ_i²)) + ½ φ̃ᵀ Γ⁻¹ φ̃``.

    ``phi_tilde = φ − φ̂`` needs the true parameters: the engine, not the controller,
    evaluates it for the log. Outside the envelope (``|e_i| ≥ Δ_i``, where V is not
    defined) the ratio is held at ``RATIO_MAX`` as in ``barrier_gain``: the value stays
    finite (about ``6.4e8 k_i Δ_i² / π`` per axis outside), never inf or NaN.
    """
    delta = np.asarray(delta)
    r = np.minimum(barrier_ratio(e, delta), RATIO_MAX)
    barrier = np.asarray(k) * delta**2 / np.pi * np.tan(0.5 * np.pi * r)
    return barrier.sum(axis=-1) + 0.5 * np.sum(np.asarray(phi_tilde) ** 2 / np.asarray(gamma), axis=-1)


def lyapunov_constant_gain(e: np.ndarray, phi_tilde: np.ndarray, kappa: np.ndarray, gamma: np.ndarray) -> np.ndarray:
    """Lyapunov function of the constant-gain law: ``V = ½ eᵀ κ e + ½ φ̃ᵀ Γ⁻¹ φ̃``.

    With κ constant and diagonal and ``dφ̂/dt = −Γ Wᵀ κ e`` it gives
    ``dV/dt = −eᵀ κ² e`` under ideal kinematics, as eq. 19 does for the barrier.
    """
    e = np.asarray(e)
    return 0.5 * np.sum(np.asarray(kappa) * e**2, axis=-1) + 0.5 * np.sum(np.asarray(phi_tilde) ** 2 / np.asarray(gamma), axis=-1)
