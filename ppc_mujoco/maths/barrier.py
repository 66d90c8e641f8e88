"""The prescribed-performance barrier (paper eqs. 7 and 14), per task axis, and the gains of
two rival laws built the same way (``ξ = e / b``, ``β`` the steady bound):

* the Bechlioulis–Rovithakis transformation ``ε = ln((1 + ξ)/(1 − ξ)) = 2 artanh ξ``, with
  the command ``κ e = (k b / 2) ε`` (``κ = k artanh(ξ)/ξ``, ``k`` at ``ξ = 0``), the
  potential ``(k β²/2) artanh² ξ = (k β²/8) ε²`` and the drive of its adaptive law
  ``s = k β² artanh(ξ) / (b (1 − ξ²))``;
* the funnel gain ``κ = k / (1 − |ξ|)`` (``= k b / (b − |e|)``: the gain ``1/(ρ − |e|)``
  scaled to ``k`` at ``e = 0``), with the potential ``k β² (−|ξ| − ln(1 − |ξ|))``.

For all three the potential's derivative along ``ė = −κe − Wφ̃`` is ``(drive)·(−κe − Wφ̃)``
with ``drive = (β/b)² κ e`` for eq. 7 and the funnel (``docs/rivals.md``).

``bound`` is the bound on the side the error is on (``Δ_i`` for the paper's constant
symmetric bounds; the active bound ``b_i(t)`` of a funnel, ``ppc_mujoco.maths.bounds``);
``steady`` is its value as t → ∞ (``β_i``; ``Δ_i`` again for constant bounds).

This is the one place the barrier gain is written: the kernels of every controller that
uses it, single runs, sweeps, studies and both engines all call ``barrier_gain``.
"""

from __future__ import annotations

import math

from .jit import njit

__all__ = ["RATIO_MAX", "FRACTION_MAX", "barrier_ratio", "barrier_gain", "barrier_potential", "bound_fraction",
           "log_error_gain", "log_error_drive", "log_error_potential", "funnel_gain", "funnel_potential"]

#: Largest value of ``e_i² / b_i²`` fed to the barrier. The pole is at 1 and ``tan`` is
#: periodic past it, so outside the envelope (``|e_i| ≥ b_i``, possible only when the
#: plant departs from the ideal) the ratio is held just below it: κ and V stay finite.
RATIO_MAX = 1.0 - 1e-9
#: Largest ``|ξ| = |e| / b`` fed to the log transformation and the funnel gain, for the same reason.
FRACTION_MAX = 1.0 - 1e-9


@njit
def barrier_ratio(e: float, bound: float) -> float:
    """``r = min(e² / b², RATIO_MAX)`` [-]: 0 on the desired path, just below 1 on the bound."""
    r = e / bound
    r = r * r
    return r if r < RATIO_MAX else RATIO_MAX


@njit
def barrier_gain(e: float, k: float, bound: float) -> float:
    """Eq. 7: ``κ = k (1 + tan²(π e² / (2 b²)))`` [1/s]; grows without bound as ``|e| → b``."""
    tan = math.tan(0.5 * math.pi * barrier_ratio(e, bound))
    return k * (1.0 + tan * tan)


@njit
def barrier_potential(e: float, k: float, bound: float, steady: float) -> float:
    """The barrier's term of V (eq. 14): ``(k β² / π) tan(π e² / (2 b²))`` [m²/s]."""
    return k * steady * steady / math.pi * math.tan(0.5 * math.pi * barrier_ratio(e, bound))


@njit
def bound_fraction(e: float, bound: float) -> float:
    """``ξ = e / b`` held inside ``±FRACTION_MAX`` [-]."""
    x = e / bound
    if x > FRACTION_MAX:
        return FRACTION_MAX
    if x < -FRACTION_MAX:
        return -FRACTION_MAX
    return x


@njit
def log_error_gain(e: float, k: float, bound: float) -> float:
    """``κ = k artanh(ξ) / ξ`` [1/s] (``k`` at ``ξ = 0``), so that ``κ e = (k b / 2) ε``."""
    x = bound_fraction(e, bound)
    if x == 0.0:
        return k
    return k * math.atanh(x) / x


@njit
def log_error_drive(e: float, k: float, bound: float, steady: float) -> float:
    """The drive of the log transformation's adaptive law, ``s = k β² artanh(ξ) / (b (1 − ξ²))``
    [m/s] (``(β/b)² k e`` near ``e = 0``)."""
    x = bound_fraction(e, bound)
    return k * steady * steady * math.atanh(x) / (bound * (1.0 - x * x))


@njit
def log_error_potential(e: float, k: float, bound: float, steady: float) -> float:
    """``(k β² / 2) artanh² ξ`` [m²/s]."""
    a = math.atanh(bound_fraction(e, bound))
    return 0.5 * k * steady * steady * a * a


@njit
def funnel_gain(e: float, k: float, bound: float) -> float:
    """``κ = k / (1 − |ξ|)`` [1/s]: ``k`` at ``e = 0``, without bound as ``|e| → b``."""
    return k / (1.0 - abs(bound_fraction(e, bound)))


@njit
def funnel_potential(e: float, k: float, bound: float, steady: float) -> float:
    """``k β² (−|ξ| − ln(1 − |ξ|))`` [m²/s], whose derivative in ``ξ`` is ``β² κ ξ``."""
    x = abs(bound_fraction(e, bound))
    return k * steady * steady * (-x - math.log1p(-x))
