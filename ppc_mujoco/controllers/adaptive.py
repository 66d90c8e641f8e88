"""What the paper's two controllers share: ``u = Ĵ⁻¹(ẋ_d + κe)`` with the adaptive
law ``dφ̂/dt = −Γ Wᵀ(q, u) κ e``; they differ only in how κ is chosen."""

from __future__ import annotations

from typing import Optional

import numpy as np
from pydantic import Field, model_validator

from ..errors import ControllerFault
from ..kinematics import get_kinematics, kinematics_needs_model, registered_kinematics
from ..laws import adaptation_rate, control_law
from .base import ControlContext, Controller, ControllerParams

PositiveVec = list[float]


class AdaptiveParams(ControllerParams):
    kinematics: str = Field("planar_two_link", description="kinematic structure Ĵ is built from")
    Gamma: list[float] = Field(..., min_length=1, description="adaptation gains, diagonal of Γ")
    phi_hat0: list[float] = Field(..., min_length=1, description="initial estimate φ̂(0) [m]")
    phi_bounds: Optional[tuple[list[float], list[float]]] = Field(
        None, description="[lower, upper]: project φ̂ onto this box after each update (paper footnote 1)"
    )
    min_det: float = Field(1e-9, ge=0, description="stop when |det Ĵ| (sqrt det ĴĴᵀ if redundant) falls below this")

    @model_validator(mode="after")
    def _check(self):
        if any(g <= 0 for g in self.Gamma):
            raise ValueError(f"Gamma must be positive, got {self.Gamma}")
        if self.kinematics not in registered_kinematics():
            raise ValueError(
                f"unknown kinematics {self.kinematics!r}; registered: {', '.join(registered_kinematics())}"
            )
        if self.phi_bounds is not None:
            lo, hi = self.phi_bounds
            if len(lo) != len(hi) or any(a > b for a, b in zip(lo, hi)):
                raise ValueError("phi_bounds must be [lower, upper] of equal length with lower <= upper")
        return self


class AdaptiveJacobianController(Controller):
    """Shared core; subclasses define ``gain(e)`` and ``lyapunov``."""

    params: AdaptiveParams

    def __init__(self, params: AdaptiveParams, context: ControlContext):
        super().__init__(params, context)
        self.kin = _kinematics(params, context)
        self.gamma = np.asarray(params.Gamma, dtype=float)
        self.phi_hat0 = np.asarray(params.phi_hat0, dtype=float)
        if params.phi_bounds is not None:
            self.phi_lo = np.asarray(params.phi_bounds[0], dtype=float)
            self.phi_hi = np.asarray(params.phi_bounds[1], dtype=float)
        else:
            self.phi_lo = self.phi_hi = None
        self.reset()

    @classmethod
    def check_context(cls, params: AdaptiveParams, context: ControlContext) -> None:
        if context.kinematics is None and kinematics_needs_model(params.kinematics):
            return  # checked again by the engine once the model is compiled
        kin = _kinematics(params, context)
        if kin.n_joints != context.n_joints:
            raise ValueError(
                f"kinematics {kin.name!r} has {kin.n_joints} joints, the scenario names {context.n_joints}"
            )
        if kin.n_task != context.n_task:
            raise ValueError(f"kinematics {kin.name!r} has {kin.n_task} task coordinates, the scenario {context.n_task}")
        for key in ("Gamma", "phi_hat0"):
            if len(getattr(params, key)) != kin.n_params:
                raise ValueError(f"{key} needs {kin.n_params} values ({', '.join(kin.param_names)}), got {len(getattr(params, key))}")
        if params.phi_bounds is not None and len(params.phi_bounds[0]) != kin.n_params:
            raise ValueError(f"phi_bounds needs {kin.n_params} values per bound")

    def reset(self) -> None:
        self.phi_hat = self.phi_hat0.copy()
        n = self.context.n_task
        self._kappa = np.zeros(n)
        self._phi_used = self.phi_hat.copy()

    def gain(self, e: np.ndarray) -> np.ndarray:
        """Diagonal of κ ``(n,)`` for the error ``e``."""
        raise NotImplementedError

    def gains(self, t: float, e: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(κ, κ_u, κ_w)``: the logged gain, the one in ``u = Ĵ⁻¹(ẋ_d + κ_u e)`` and the
        one in ``dφ̂/dt = −Γ Wᵀ κ_w e``; all κ for the paper's laws (see ``PPCController``
        for a time-varying bound)."""
        kappa = self.gain(e)
        return kappa, kappa, kappa

    def command(self, q: np.ndarray, j_hat: np.ndarray, xdot_d: np.ndarray, kappa_u: np.ndarray, e: np.ndarray) -> np.ndarray:
        """Eq. 6: ``u = Ĵ⁻¹(ẋ_d + κ_u e)``."""
        return control_law(j_hat, xdot_d, kappa_u, e)

    def conditioning(self, j_hat: np.ndarray) -> float:
        """``|det Ĵ|``, or ``sqrt(det ĴĴᵀ)`` for a non-square Ĵ (0 at a singularity)."""
        if j_hat.shape[-1] == j_hat.shape[-2]:
            return abs(float(np.linalg.det(j_hat)))
        return float(np.sqrt(max(np.linalg.det(j_hat @ j_hat.T), 0.0)))

    def initial_check(self, q: np.ndarray, x: np.ndarray, x_d: np.ndarray) -> None:
        det = self.conditioning(self.kin.jacobian(q, self.phi_hat0))
        if det <= self.params.min_det:
            raise ValueError(
                f"the estimated Jacobian is singular at q(0) with phi_hat0 = {list(self.phi_hat0)} "
                f"(|det Ĵ| = {det:.3g} <= min_det = {self.params.min_det:g})"
            )

    def compute(self, t, q, x, x_d, xdot_d):
        e = x_d - x
        kappa, kappa_u, kappa_w = self.gains(t, e)
        j_hat = self.kin.jacobian(q, self.phi_hat)
        det = self.conditioning(j_hat)
        if not det > self.params.min_det:
            raise ControllerFault(
                "singular_jacobian",
                f"estimated Jacobian singular at t = {t:.4f} s: |det Ĵ| = {det:.3g} <= min_det {self.params.min_det:g}",
            )
        u = self.command(q, j_hat, xdot_d, kappa_u, e)
        self._kappa = kappa
        self._phi_used = self.phi_hat
        # Explicit Euler over the control period: φ̂(t+T) = φ̂(t) + T dφ̂/dt (eq. 12).
        w = self.kin.regressor(q, u)
        phi_next = self.phi_hat + self.context.period * adaptation_rate(w, kappa_w, e, self.gamma)
        if self.phi_lo is not None:
            phi_next = np.clip(phi_next, self.phi_lo, self.phi_hi)
        self.phi_hat = phi_next
        return u

    def signals(self) -> dict[str, np.ndarray]:
        return {"kappa": self._kappa, "phi_hat": self._phi_used}


def _kinematics(params: AdaptiveParams, context: ControlContext):
    """The context's model-built kinematics if the engine supplied one, else the named one."""
    if context.kinematics is not None:
        return context.kinematics
    return get_kinematics(params.kinematics)
