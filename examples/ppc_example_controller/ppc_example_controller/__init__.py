"""An example third-party controller for ppc-mujoco: resolved-rate control with a fixed
*nominal* Jacobian, no adaptation and no barrier,

    u = J(q; φ_nom)⁺ (ẋ_d + K e),

the textbook baseline the adaptive law improves on. It lives outside the package and is
found through the entry point ``ppc_mujoco.controllers`` in this directory's
pyproject.toml; a scenario uses it as ``controller: {name: nominal_jacobian, ...}``.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from ppc_mujoco.controllers import ControlContext, Controller, ControllerParams
from ppc_mujoco.kinematics import get_kinematics, kinematics_needs_model

__all__ = ["NominalJacobianController", "NominalJacobianParams"]


class NominalJacobianParams(ControllerParams):
    kinematics: str = Field("planar_two_link", description="kinematic structure (any registered name, mjcf included)")
    phi_nominal: list[float] = Field(..., min_length=1, description="the believed parameters φ_nom [m]")
    K: list[float] = Field(..., min_length=1, description="diagonal feedback gain [1/s]")


class NominalJacobianController(Controller):
    """``u = J(q; φ_nom)⁺ (ẋ_d + K e)``."""

    name = "nominal_jacobian"
    Params = NominalJacobianParams
    params: NominalJacobianParams

    def __init__(self, params: NominalJacobianParams, context: ControlContext):
        super().__init__(params, context)
        self.kin = context.kinematics if context.kinematics is not None else get_kinematics(params.kinematics)
        self.phi = np.asarray(params.phi_nominal, dtype=float)
        self.k = np.asarray(params.K, dtype=float)

    @classmethod
    def check_context(cls, params: NominalJacobianParams, context: ControlContext) -> None:
        if len(params.K) != context.n_task:
            raise ValueError(f"K needs {context.n_task} values, got {len(params.K)}")
        if context.kinematics is None and kinematics_needs_model(params.kinematics):
            return
        kin = context.kinematics if context.kinematics is not None else get_kinematics(params.kinematics)
        if len(params.phi_nominal) != kin.n_params:
            raise ValueError(f"phi_nominal needs {kin.n_params} values ({', '.join(kin.param_names)})")

    def reset(self) -> None:
        pass

    def compute(self, t, q, x, x_d, xdot_d):
        j = self.kin.jacobian(q, self.phi)
        return np.linalg.pinv(j) @ (xdot_d + self.k * (x_d - x))

    def signals(self):
        return {"kappa": self.k, "phi_hat": self.phi}
