"""The prescribed-performance law for redundant arms (``n`` joints > ``m`` task coordinates):

    u = Ĵ⁺ (ẋ_d + κ e) + (I − Ĵ⁺ Ĵ) z,      dφ̂/dt = −Γ Wᵀ(q, u) κ e,

with ``Ĵ⁺`` the damped pseudo-inverse (exact away from singularities) and ``z = −k_null ∂H/∂q``
a null-space task (joint-limit avoidance or a rest posture). Where ``Ĵ Ĵ⁺ = I`` the
null-space term does not reach the task (``Ĵ (I − Ĵ⁺Ĵ) = 0``), ``Ĵ u = ẋ_d + κe`` exactly as
for eq. 6, and the paper's Lyapunov argument holds unchanged (``docs/redundant.md``).
Time-varying and asymmetric bounds work as for ``ppc``.
"""

from __future__ import annotations

from typing import Literal, Optional

import numpy as np
from pydantic import Field, model_validator

from ..redundancy import damped_pseudo_inverse, joint_limit_gradient, null_space_projector, posture_gradient
from .base import ControlContext, register_controller
from .ppc import PPCController, PPCParams


class RedundantPPCParams(PPCParams):
    null_space: Literal["joint_limits", "posture", "none"] = Field(
        "joint_limits", description="null-space task: avoid the MJCF joint limits, return to q_rest, or none"
    )
    null_gain: float = Field(1.0, ge=0, description="k_null in z = -k_null dH/dq [1/s]")
    q_rest: Optional[list[float]] = Field(None, description="rest posture for null_space: posture [rad]; default mid-range")
    sigma_min: float = Field(0.02, gt=0, description="damping starts when the smallest singular value of Ĵ is below this [m]")
    damping: float = Field(0.05, ge=0, description="largest damping λ of the pseudo-inverse [m]")

    @model_validator(mode="after")
    def _rest(self):
        if self.null_space != "posture" and self.q_rest is not None:
            raise ValueError("q_rest is only used with null_space: posture")
        return self


@register_controller
class RedundantPPCController(PPCController):
    """``ppc`` with ``Ĵ⁺`` in place of ``Ĵ⁻¹`` and a null-space task (see the module)."""

    name = "ppc_redundant"
    Params = RedundantPPCParams
    params: RedundantPPCParams

    def __init__(self, params: RedundantPPCParams, context: ControlContext):
        super().__init__(params, context)
        rng = context.joint_range if context.joint_range is not None else np.tile([-np.inf, np.inf], (context.n_joints, 1))
        self.joint_range = np.asarray(rng, dtype=float)
        if params.q_rest is not None:
            self.q_rest = np.asarray(params.q_rest, dtype=float)
        else:
            mid = self.joint_range.mean(axis=1)
            self.q_rest = np.where(np.isfinite(mid), mid, 0.0)
        self.lambda2 = 0.0

    @classmethod
    def check_context(cls, params: RedundantPPCParams, context: ControlContext) -> None:
        super().check_context(params, context)
        if params.q_rest is not None and len(params.q_rest) != context.n_joints:
            raise ValueError(f"q_rest needs {context.n_joints} values, got {len(params.q_rest)}")
        if context.joint_range is not None and params.null_space == "joint_limits":
            if not np.any(np.all(np.isfinite(context.joint_range), axis=1)):
                raise ValueError("null_space: joint_limits needs joints with a range in the MJCF (none has one)")

    def initial_check(self, q, x, x_d):
        super().initial_check(q, x, x_d)
        if self.params.null_space == "joint_limits":
            lo, hi = self.joint_range.T
            bad = np.flatnonzero(~((q > lo) & (q < hi)) & np.isfinite(lo))
            if bad.size:
                i = int(bad[0])
                raise ValueError(f"q0[{i}] = {q[i]:g} is not strictly inside the joint range [{lo[i]:g}, {hi[i]:g}]")

    def null_task(self, q: np.ndarray) -> np.ndarray:
        """``z`` ``(n,)`` [rad/s]."""
        if self.params.null_space == "joint_limits":
            return -self.params.null_gain * joint_limit_gradient(q, self.joint_range)
        if self.params.null_space == "posture":
            return -self.params.null_gain * posture_gradient(q, self.q_rest)
        return np.zeros(len(q))

    def command(self, q, j_hat, xdot_d, kappa_u, e):
        j_pinv, lam2 = damped_pseudo_inverse(j_hat, self.params.sigma_min, self.params.damping)
        self.lambda2 = float(lam2)
        u = j_pinv @ (xdot_d + kappa_u * e)
        if self.params.null_space != "none":
            u = u + null_space_projector(j_hat, j_pinv) @ self.null_task(q)
        return u
