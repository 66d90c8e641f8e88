"""The paper's baseline (Fig. 1): the same law and adaptation with κ constant."""

from __future__ import annotations

import numpy as np
from pydantic import Field

from ..errors import ScenarioError
from ..laws import lyapunov_constant_gain
from ..validation import PositiveReal
from .adaptive import AdaptiveJacobianController, AdaptiveParams
from .base import ControlContext, register_controller


class ConstantGainParams(AdaptiveParams):
    kappa: list[PositiveReal] = Field(..., min_length=1, description="constant diagonal of κ [1/s]")


@register_controller
class ConstantGainController(AdaptiveJacobianController):
    """``u = Ĵ⁻¹(ẋ_d + κe)``, ``dφ̂/dt = −Γ Wᵀ κ e`` with ``κ = diag(kappa)`` fixed."""

    name = "constant_gain"
    Params = ConstantGainParams
    params: ConstantGainParams

    def __init__(self, params: ConstantGainParams, context: ControlContext):
        super().__init__(params, context)
        self.kappa = np.asarray(params.kappa, dtype=float)

    @classmethod
    def check_context(cls, params: ConstantGainParams, context: ControlContext) -> None:
        super().check_context(params, context)
        if len(params.kappa) != context.n_task:
            raise ScenarioError(f"expected {context.n_task} values (one per task axis), got {len(params.kappa)}", key="kappa")

    def gain(self, e):
        return self.kappa

    def fused_law(self):
        return self._fused(False, self.kappa, float("inf"))

    def lyapunov(self, e, phi):
        return float(lyapunov_constant_gain(e, np.asarray(phi) - self._phi_used, self.kappa, self.gamma))
