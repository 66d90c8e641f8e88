"""The paper's adaptive prescribed-performance controller (eqs. 6, 7, 12)."""

from __future__ import annotations

from typing import Optional

import numpy as np
from pydantic import Field, model_validator

from ..laws import barrier_gain, barrier_ratio, lyapunov_ppc
from .adaptive import AdaptiveJacobianController, AdaptiveParams
from .base import ControlContext, register_controller


class PPCParams(AdaptiveParams):
    k: list[float] = Field(..., min_length=1, description="control gains k_i of eq. 7")
    kappa_max: Optional[float] = Field(
        None,
        gt=0,
        description="cap on each κ_i; default 1/T (larger makes the sampled loop e ← (1−κT)e overshoot)",
    )

    @model_validator(mode="after")
    def _check_k(self):
        if any(v <= 0 for v in self.k):
            raise ValueError(f"k must be positive, got {self.k}")
        return self


@register_controller
class PPCController(AdaptiveJacobianController):
    """``u = Ĵ⁻¹(ẋ_d + κe)`` with ``κ_i = k_i (1 + tan²(π e_i² / (2Δ_i²)))`` (eq. 7)."""

    name = "ppc"
    Params = PPCParams
    params: PPCParams

    def __init__(self, params: PPCParams, context: ControlContext):
        super().__init__(params, context)
        self.k = np.asarray(params.k, dtype=float)
        self.delta = np.asarray(context.delta, dtype=float)
        self.kappa_max = params.kappa_max if params.kappa_max is not None else 1.0 / context.period

    @classmethod
    def check_context(cls, params: PPCParams, context: ControlContext) -> None:
        super().check_context(params, context)
        if len(params.k) != context.n_task:
            raise ValueError(f"k needs {context.n_task} values, got {len(params.k)}")

    def initial_check(self, q, x, x_d):
        e = x_d - x
        r = barrier_ratio(e, self.delta)
        bad = np.flatnonzero(r >= 1.0)
        if bad.size:
            i = int(bad[0])
            raise ValueError(
                f"|e_{i + 1}(0)| = {abs(e[i]):.6g} m is not inside the bound Delta[{i}] = {self.delta[i]:g} m "
                f"(by {abs(e[i]) - self.delta[i]:.3g} m): the barrier gain of eq. 7 is undefined; "
                "start closer to x_d(0) or widen the bound"
            )
        super().initial_check(q, x, x_d)

    def gain(self, e):
        return np.minimum(barrier_gain(e, self.k, self.delta), self.kappa_max)

    def fused_law(self):
        return self._fused(True, self.k, self.kappa_max)

    def lyapunov(self, e, phi):
        return float(lyapunov_ppc(e, np.asarray(phi) - self._phi_used, self.k, self.delta, self.gamma))
