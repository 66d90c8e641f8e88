"""Small dense linear algebra for the control laws (matrices of a few rows), compiled.

Written out because the matrices are tiny and a call must cost nanoseconds: LAPACK through
NumPy allocates and dispatches per call (about a microsecond each), and numba's
``np.linalg`` needs SciPy. Gaussian elimination with partial pivoting solves and gives the
determinant; cyclic Jacobi rotations give the smallest eigenvalue of a symmetric matrix.
Shapes are in the docstrings; every output is written into an array the caller owns.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import njit

__all__ = ["solve", "solve_pair", "determinant", "min_eigenvalue_sym", "damped_least_squares", "gram"]

#: Jacobi stops when the off-diagonal mass is below this fraction of the diagonal's.
JACOBI_TOL = 1e-30
JACOBI_SWEEPS = 60


@njit
def _eliminate(a: np.ndarray, lu: np.ndarray, x: np.ndarray, y: np.ndarray, sides: int) -> float:
    """Gaussian elimination with partial pivoting of ``a`` into ``lu``, and of the right-hand
    sides ``x`` (if ``sides ≥ 1``) and ``y`` (if ``sides = 2``) along with it; returns ``det a``."""
    n = a.shape[0]
    for i in range(n):
        for j in range(n):
            lu[i, j] = a[i, j]
    det = 1.0
    for c in range(n):
        piv = c
        big = abs(lu[c, c])
        for r in range(c + 1, n):
            if abs(lu[r, c]) > big:
                big = abs(lu[r, c])
                piv = r
        if piv != c:
            for j in range(n):
                tmp = lu[c, j]
                lu[c, j] = lu[piv, j]
                lu[piv, j] = tmp
            if sides >= 1:
                tmp = x[c]
                x[c] = x[piv]
                x[piv] = tmp
            if sides == 2:
                tmp = y[c]
                y[c] = y[piv]
                y[piv] = tmp
            det = -det
        d = lu[c, c]
        det *= d
        if d == 0.0:  # singular: the determinant is 0 (and a solution undefined)
            return 0.0
        for r in range(c + 1, n):
            f = lu[r, c] / d
            for j in range(c + 1, n):
                lu[r, j] -= f * lu[c, j]
            if sides >= 1:
                x[r] -= f * x[c]
            if sides == 2:
                y[r] -= f * y[c]
    return det


@njit
def _back_substitute(lu: np.ndarray, x: np.ndarray) -> None:
    """``x ← U⁻¹ x`` with the upper triangle ``U`` of ``lu``."""
    for i in range(x.shape[0] - 1, -1, -1):
        s = x[i]
        for j in range(i + 1, x.shape[0]):
            s -= lu[i, j] * x[j]
        x[i] = s / lu[i, i]


@njit
def solve(a: np.ndarray, b: np.ndarray, lu: np.ndarray, x: np.ndarray) -> float:
    """``x = a⁻¹ b`` for ``a (n, n)``, ``b (n,)``; returns ``det a``.

    ``lu (n, n)`` is scratch (``a`` is left unchanged), ``x (n,)`` receives the solution.
    When ``det a == 0`` the solution holds inf or NaN: test the determinant first.
    """
    for i in range(a.shape[0]):
        x[i] = b[i]
    det = _eliminate(a, lu, x, x, 1)
    _back_substitute(lu, x)
    return det


@njit
def solve_pair(a: np.ndarray, b: np.ndarray, c: np.ndarray, lu: np.ndarray, x: np.ndarray, y: np.ndarray) -> float:
    """``x = a⁻¹ b`` and ``y = a⁻¹ c`` from one elimination of ``a`` (each the same to the bit as
    ``solve``); returns ``det a``. ``lu`` scratch, as for ``solve``; ``x`` may be ``b`` or ``c``, and
    ``y`` may be ``b`` or ``c`` (each right-hand side is read before either result is written)."""
    for i in range(a.shape[0]):
        b_i, c_i = b[i], c[i]
        x[i] = b_i
        y[i] = c_i
    det = _eliminate(a, lu, x, y, 2)
    _back_substitute(lu, x)
    _back_substitute(lu, y)
    return det


@njit
def determinant(a: np.ndarray, lu: np.ndarray) -> float:
    """``det a`` of ``a (n, n)``; ``lu (n, n)`` is scratch."""
    return _eliminate(a, lu, lu[0], lu[0], 0)


@njit
def gram(j: np.ndarray, out: np.ndarray) -> None:
    """``out = j jᵀ`` ``(m, m)`` for ``j (m, n)``."""
    m, n = j.shape
    for r in range(m):
        for c in range(r, m):
            s = 0.0
            for k in range(n):
                s += j[r, k] * j[c, k]
            out[r, c] = s
            out[c, r] = s


@njit
def min_eigenvalue_sym(a: np.ndarray, w: np.ndarray) -> float:
    """Smallest eigenvalue of the symmetric ``a (m, m)`` by cyclic Jacobi rotations;
    ``w (m, m)`` is scratch."""
    m = a.shape[0]
    for i in range(m):
        for j in range(m):
            w[i, j] = a[i, j]
    for _ in range(JACOBI_SWEEPS):
        off = 0.0
        diag = 0.0
        for i in range(m):
            diag += w[i, i] * w[i, i]
            for j in range(i + 1, m):
                off += w[i, j] * w[i, j]
        if off <= JACOBI_TOL * diag or off == 0.0:
            break
        for p in range(m):
            for q in range(p + 1, m):
                apq = w[p, q]
                if apq == 0.0:
                    continue
                app = w[p, p]
                aqq = w[q, q]
                theta = (aqq - app) / (2.0 * apq)
                t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    t = -t
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(m):
                    if k != p and k != q:
                        akp = w[k, p]
                        akq = w[k, q]
                        w[k, p] = c * akp - s * akq
                        w[p, k] = w[k, p]
                        w[k, q] = s * akp + c * akq
                        w[q, k] = w[k, q]
                w[p, p] = app - t * apq
                w[q, q] = aqq + t * apq
                w[p, q] = 0.0
                w[q, p] = 0.0
    low = w[0, 0]
    for i in range(1, m):
        if w[i, i] < low:
            low = w[i, i]
    return low


@njit
def damped_least_squares(j: np.ndarray, v: np.ndarray, z: np.ndarray, sigma_min: float, damping: float, a: np.ndarray,
                         w: np.ndarray, lu: np.ndarray, rhs: np.ndarray, y: np.ndarray, u: np.ndarray) -> float:
    """``u = z + J⁺(v − J z)`` with the damped pseudo-inverse ``J⁺ = Jᵀ(JJᵀ + λ²I)⁻¹``;
    returns ``λ²``.

    ``j (m, n)`` with ``m ≤ n``, ``v (m,)``, ``z (n,)`` (zeros: no null-space motion).
    Variable damping (Nakamura–Hanafusa, Maciejewski–Klein): with ``σ`` the smallest
    singular value of ``J`` (``σ² = λ_min(JJᵀ)``), ``λ² = (1 − (σ/σ_min)²) damping²`` when
    ``σ < σ_min``, else 0; then ``J⁺ = V diag(σ_k/(σ_k² + λ²)) Uᵀ``, the exact Moore–Penrose
    inverse away from singularities (``J J⁺ = I``), and ``(I − J⁺J) z`` is the part of ``z``
    that does not move the task. Scratch: ``a w lu (m, m)``, ``rhs y (m,)``; out: ``u (n,)``.
    """
    m, n = j.shape
    gram(j, a)
    sigma2 = min_eigenvalue_sym(a, w)
    sigma = math.sqrt(sigma2) if sigma2 > 0.0 else 0.0
    lam2 = 0.0
    if sigma < sigma_min:
        ratio = sigma / sigma_min
        lam2 = (1.0 - ratio * ratio) * damping * damping
    for i in range(m):
        a[i, i] += lam2
        s = v[i]
        for k in range(n):
            s -= j[i, k] * z[k]
        rhs[i] = s
    solve(a, rhs, lu, y)
    for k in range(n):
        s = z[k]
        for i in range(m):
            s += j[i, k] * y[i]
        u[k] = s
    return lam2


