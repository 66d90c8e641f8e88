"""The paper's adaptive prescribed-performance controller (eqs. 6, 7, 12)."""

from __future__ import annotations

from typing import Optional

import numpy as np
from pydantic import Field

from ..errors import ScenarioError
from ..funnel import active_bound, lyapunov_funnel
from ..laws import barrier_gain, barrier_ratio, lyapunov_ppc
from ..validation import PositiveReal
from .adaptive import AdaptiveJacobianController, AdaptiveParams
from .base import ControlContext, register_controller


class PPCParams(AdaptiveParams):
    k: list[PositiveReal] = Field(..., min_length=1, description="control gains k_i of eq. 7")
    kappa_max: Optional[PositiveReal] = Field(
        None,
        description="cap on each κ_i; default 1/T (larger makes the sampled loop e ← (1−κT)e overshoot). "
        "Outside the envelope (|e_i| >= Δ_i) κ_i is held at this cap",
    )


@register_controller
class PPCController(AdaptiveJacobianController):
    """``u = Ĵ⁻¹(ẋ_d + κe)`` with ``κ_i = k_i (1 + tan²(π e_i² / (2Δ_i²)))`` (eq. 7).

    With time-varying or asymmetric bounds (``ppc_mujoco.funnel``, derivation in
    ``docs/funnel.md``) Δ_i becomes the active bound ``b_i(t)``, the command gains the
    funnel's rate, ``u = Ĵ⁻¹(ẋ_d + (κ − ρ̇/ρ) e)``, and the adaptation is weighted by
    ``(β/b)²``; for constant symmetric bounds this is exactly the paper's law.
    """

    name = "ppc"
    Params = PPCParams
    params: PPCParams

    def __init__(self, params: PPCParams, context: ControlContext):
        super().__init__(params, context)
        self.k = np.asarray(params.k, dtype=float)
        self.delta = np.asarray(context.delta, dtype=float)
        self.bounds = context.performance
        self.paper_bounds = not self.bounds.time_varying and self.bounds.symmetric
        self.kappa_max = params.kappa_max if params.kappa_max is not None else 1.0 / context.period
        self._t = 0.0

    @classmethod
    def check_context(cls, params: PPCParams, context: ControlContext) -> None:
        super().check_context(params, context)
        if len(params.k) != context.n_task:
            raise ScenarioError(f"expected {context.n_task} values (one per task axis), got {len(params.k)}", key="k")

    def _active(self, t: float, e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The active bound ``b(t)`` and its steady value ``β`` on the side of each ``e_i``."""
        bd = self.bounds
        b = active_bound(e, bd.upper_at(t), bd.lower_at(t))
        beta = active_bound(e, bd.rho_inf, bd.lower * bd.rho_inf)
        return b, beta

    def initial_check(self, q, x, x_d):
        e = x_d - x
        b, _ = self._active(0.0, e)
        r = barrier_ratio(e, b)
        bad = np.flatnonzero(r >= 1.0)
        if bad.size:
            i = int(bad[0])
            side = f"the bound bounds.Delta[{i}]" if self.paper_bounds else (
                f"the upper bound [{i}]" if e[i] >= 0 else f"the lower bound [{i}]"
            )
            raise ScenarioError(
                f"|e_{i + 1}(0)| = {abs(e[i]):.6g} m is not inside {side} = {b[i]:g} m "
                f"(outside by {abs(e[i]) - b[i]:.3g} m): the barrier gain of eq. 7 is undefined; "
                "start closer to x_d(0) or widen the bound",
                key="q0",
            )
        super().initial_check(q, x, x_d)

    def gain(self, e):
        return np.minimum(barrier_gain(e, self.k, self.delta), self.kappa_max)

    def gains(self, t, e):
        self._t = t
        if self.paper_bounds:
            return super().gains(t, e)
        b, beta = self._active(t, e)
        kappa = np.minimum(barrier_gain(e, self.k, b), self.kappa_max)
        return kappa, kappa - self.bounds.rate_at(t), (beta / b) ** 2 * kappa

    def fused_law(self):
        if not self.paper_bounds:  # a funnel or asymmetric bound: the general path
            return None
        return self._fused(True, self.k, self.kappa_max)

    def lyapunov(self, e, phi):
        phi_tilde = np.asarray(phi) - self._phi_used
        if self.paper_bounds:
            return float(lyapunov_ppc(e, phi_tilde, self.k, self.delta, self.gamma))
        b, beta = self._active(self._t, e)
        return float(lyapunov_funnel(e, phi_tilde, self.k, b, beta, self.gamma))
