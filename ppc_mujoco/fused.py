"""The paper's laws for the planar two-link arm, fused into one function of scalar
components: ``u = Ĵ⁻¹(ẋ_d + κe)`` (eq. 6), κ (eq. 7 or constant), one explicit-Euler step
of ``dφ̂/dt = −Γ Wᵀ κ e`` (eq. 12) and V (eq. 14) in a single pass.

The same code serves a single run and a batch of runs: ``step`` takes its operands
either as Python floats (``SCALAR``: ``math`` functions, no NumPy call per step) or as
NumPy arrays with a leading batch axis ``(B,)`` (``ARRAY``). Only ``+ − × ÷``, ``sin``,
``cos``, ``min`` and ``max`` are used (``tan = sin / cos``), which IEEE arithmetic gives
identically on floats and arrays, so a batch of runs reproduces single runs bit for bit
(tested; it requires NumPy's float64 ``sin``/``cos`` to equal ``math``'s, as on the
machines this package is tested on). Against the general path of ``laws.py`` (LAPACK
solve, ``np.tan``) it agrees to rounding (≈1e-16 relative; tested).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from .laws import RATIO_MAX

__all__ = ["TwoLinkLaw", "Ops", "SCALAR", "ARRAY", "step"]

_HALF_PI = 0.5 * np.pi


@dataclass(frozen=True)
class Ops:
    """The few non-arithmetic operations ``step`` needs, for floats or for arrays."""

    sin: Any
    cos: Any
    minimum: Any
    maximum: Any
    where: Any


SCALAR = Ops(math.sin, math.cos, min, max, lambda c, a, b: a if c else b)
ARRAY = Ops(np.sin, np.cos, np.minimum, np.maximum, np.where)


@dataclass(frozen=True)
class TwoLinkLaw:
    """Parameters of the adaptive Jacobian law on ``planar_two_link``, component by
    component; each is a float (one run) or an array ``(B,)`` (a batch).

    Attributes:
      barrier: True for the PPC gain of eq. 7 (``k``), False for constant κ (``k`` is κ).
      k1, k2: ``k_i`` of eq. 7 [1/s], or the constant κ_i [1/s].
      d1, d2: performance bounds Δ_i [m].
      g1, g2: adaptation gains Γ_i.
      kappa_max: cap on κ_i [1/s] (PPC only).
      period: control period T [s].
      min_det: the run stops when ``|det Ĵ| <= min_det`` [m²].
      lo1, lo2, hi1, hi2: projection box of φ̂ [m], or None.
    """

    barrier: bool
    k1: Any
    k2: Any
    d1: Any
    d2: Any
    g1: Any
    g2: Any
    kappa_max: Any
    period: Any
    min_det: Any
    lo1: Optional[Any] = None
    lo2: Optional[Any] = None
    hi1: Optional[Any] = None
    hi2: Optional[Any] = None


def step(ops: Ops, law: TwoLinkLaw, q1, q2, x1, x2, xd1, xd2, vd1, vd2, p1, p2, t1=None, t2=None):
    """One control step.

    Args:
      q1, q2: joint angles [rad]; x1, x2: measured position [m]; xd1, xd2, vd1, vd2: desired
        position [m] and velocity [m/s]; p1, p2: the estimate φ̂ in use [m]; t1, t2: the
        true lengths [m] for V, or None to skip V.

    Returns:
      ``(u1, u2, kappa1, kappa2, p1_next, p2_next, det, V)``: the command [rad/s], the gains,
      φ̂ after the update, ``det Ĵ`` [m²] (the caller stops when ``|det| <= min_det``; the
      other outputs are then meaningless) and V (None when ``t1`` is None).
    """
    e1 = xd1 - x1
    e2 = xd2 - x2
    s1, c1 = ops.sin(q1), ops.cos(q1)
    q12 = q1 + q2
    s12, c12 = ops.sin(q12), ops.cos(q12)
    if law.barrier:  # eq. 7, ratio held below the pole, then capped
        r1 = e1 / law.d1
        r1 = ops.minimum(r1 * r1, RATIO_MAX)
        r2 = e2 / law.d2
        r2 = ops.minimum(r2 * r2, RATIO_MAX)
        a1 = _HALF_PI * r1
        a2 = _HALF_PI * r2
        tan1 = ops.sin(a1) / ops.cos(a1)
        tan2 = ops.sin(a2) / ops.cos(a2)
        kappa1 = ops.minimum(law.k1 * (1.0 + tan1 * tan1), law.kappa_max)
        kappa2 = ops.minimum(law.k2 * (1.0 + tan2 * tan2), law.kappa_max)
    else:
        kappa1 = law.k1 + 0.0 * e1  # broadcast to the batch
        kappa2 = law.k2 + 0.0 * e2
    # Ĵ = J(q; φ̂) (eq. 24) and u = Ĵ⁻¹ (ẋ_d + κ e) by the 2×2 inverse.
    j00 = -p1 * s1 - p2 * s12
    j01 = -p2 * s12
    j10 = p1 * c1 + p2 * c12
    j11 = p2 * c12
    det = j00 * j11 - j01 * j10
    ke1 = kappa1 * e1
    ke2 = kappa2 * e2
    b1 = vd1 + ke1
    b2 = vd2 + ke2
    u1 = (j11 * b1 - j01 * b2) / det
    u2 = (j00 * b2 - j10 * b1) / det
    # φ̂ ← φ̂ + T (−Γ Wᵀ κ e) with W(q, u) of eq. 26.
    z12 = u1 + u2
    n1 = p1 + law.period * (-law.g1 * ((-s1 * u1) * ke1 + (c1 * u1) * ke2))
    n2 = p2 + law.period * (-law.g2 * ((-s12 * z12) * ke1 + (c12 * z12) * ke2))
    if law.lo1 is not None:
        n1 = ops.minimum(ops.maximum(n1, law.lo1), law.hi1)
        n2 = ops.minimum(ops.maximum(n2, law.lo2), law.hi2)
    v = None
    if t1 is not None:
        f1 = t1 - p1
        f2 = t2 - p2
        adapt = 0.5 * (f1 * f1 / law.g1 + f2 * f2 / law.g2)
        if law.barrier:  # eq. 14; outside the envelope the ratio is held at RATIO_MAX (finite), as in laws.py
            b_1 = law.k1 * (law.d1 * law.d1) / np.pi * tan1
            b_2 = law.k2 * (law.d2 * law.d2) / np.pi * tan2
            v = (b_1 + b_2) + adapt
        else:
            v = 0.5 * (kappa1 * (e1 * e1) + kappa2 * (e2 * e2)) + adapt
    return u1, u2, kappa1, kappa2, n1, n2, det, v
