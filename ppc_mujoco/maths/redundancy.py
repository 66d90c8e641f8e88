"""Null-space tasks for redundant arms (more joints than task coordinates), per joint.

``z = −k ∂H/∂q`` is projected on the null space of ``Ĵ`` by ``linalg.damped_least_squares``;
the argument is in ``docs/redundant.md``.
"""

from __future__ import annotations

import math

from .jit import njit

__all__ = ["joint_limit_gradient", "posture_gradient", "limit_step_bound"]


@njit
def joint_limit_gradient(q, lo, hi):
    """``∂H/∂q_i`` of the joint-limit criterion of Zghal, Dubey and Euler (1990),

        H(q) = Σ_i (q_max,i − q_min,i)² / (4 (q_max,i − q_i)(q_i − q_min,i)),

    which is 1 per joint at mid-range and grows without bound at either limit; 0 for a
    joint without finite limits. Descending it pushes the joint away from its nearer limit.
    """
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return 0.0
    span = hi - lo
    return span * span * (2.0 * q - hi - lo) / (4.0 * (hi - q) * (hi - q) * (q - lo) * (q - lo))


@njit
def posture_gradient(q, q_rest):
    """``∂H/∂q_i = q_i − q_rest,i`` of ``H = ½ ‖q − q_rest‖²``."""
    return q - q_rest


@njit
def limit_step_bound(z, q, lo, hi, period):
    """``z`` clipped so that one control period of it moves the joint at most its distance
    to the nearer limit, ``|z| ≤ min(q − lo, hi − q) / period``: the joint-limit gradient,
    which grows without bound at a limit, asks at most for the step that doubles the
    joint's distance from it (a start 3 mrad from a limit is pushed off it at 3 rad/s at
    1 ms, not at 10⁴ rad/s). ``z`` unchanged for a joint without finite limits or when
    ``period`` is not positive."""
    if not (math.isfinite(lo) and math.isfinite(hi)) or not period > 0.0:
        return z
    cap = max(min(q - lo, hi - q), 0.0) / period
    return max(-cap, min(cap, z))
