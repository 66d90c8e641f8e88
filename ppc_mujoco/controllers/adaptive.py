"""What the paper's two controllers share: ``u = Ĵ⁻¹(ẋ_d + κe)`` with the adaptive
law ``dφ̂/dt = −Γ Wᵀ(q, u) κ e``; they differ only in how κ is chosen."""

from __future__ import annotations

from typing import Optional

import numpy as np
from pydantic import Field, model_validator

from ..errors import ControllerFault
from ..kinematics import get_kinematics, registered_kinematics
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
    min_det: float = Field(1e-9, ge=0, description="stop when |det Ĵ| falls below this [m²]")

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
        self.kin = get_kinematics(params.kinematics)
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
        kin = get_kinematics(params.kinematics)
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

    def initial_check(self, q: np.ndarray, x: np.ndarray, x_d: np.ndarray) -> None:
        det = float(np.linalg.det(self.kin.jacobian(q, self.phi_hat0)))
        if abs(det) <= self.params.min_det:
            raise ValueError(
                f"the estimated Jacobian is singular at q(0) with phi_hat0 = {list(self.phi_hat0)} "
                f"(|det Ĵ| = {abs(det):.3g} <= min_det = {self.params.min_det:g})"
            )

    def compute(self, t, q, x, x_d, xdot_d):
        e = x_d - x
        kappa = self.gain(e)
        j_hat = self.kin.jacobian(q, self.phi_hat)
        det = float(np.linalg.det(j_hat))
        if not abs(det) > self.params.min_det:
            raise ControllerFault(
                "singular_jacobian",
                f"estimated Jacobian singular at t = {t:.4f} s: |det Ĵ| = {abs(det):.3g} <= min_det {self.params.min_det:g}",
            )
        u = control_law(j_hat, xdot_d, kappa, e)
        self._kappa = kappa
        self._phi_used = self.phi_hat
        # Explicit Euler over the control period: φ̂(t+T) = φ̂(t) + T dφ̂/dt (eq. 12).
        w = self.kin.regressor(q, u)
        phi_next = self.phi_hat + self.context.period * adaptation_rate(w, kappa, e, self.gamma)
        if self.phi_lo is not None:
            phi_next = np.clip(phi_next, self.phi_lo, self.phi_hi)
        self.phi_hat = phi_next
        return u

    def _fused(self, barrier: bool, k: np.ndarray, kappa_max: float):
        if self.params.kinematics != "planar_two_link":
            return None
        from ..fused import TwoLinkLaw

        box = {}
        if self.phi_lo is not None:
            box = dict(lo1=float(self.phi_lo[0]), lo2=float(self.phi_lo[1]), hi1=float(self.phi_hi[0]), hi2=float(self.phi_hi[1]))
        d = self.context.delta
        return TwoLinkLaw(
            barrier=barrier, k1=float(k[0]), k2=float(k[1]), d1=float(d[0]), d2=float(d[1]),
            g1=float(self.gamma[0]), g2=float(self.gamma[1]), kappa_max=float(kappa_max),
            period=float(self.context.period), min_det=float(self.params.min_det), **box,
        )

    def set_state(self, phi_hat: np.ndarray, phi_used: np.ndarray, kappa: np.ndarray) -> None:
        """Take over the state a fused loop reached (``phi_hat`` next, the ones last used)."""
        self.phi_hat = np.asarray(phi_hat, dtype=float)
        self._phi_used = np.asarray(phi_used, dtype=float)
        self._kappa = np.asarray(kappa, dtype=float)

    def signals(self) -> dict[str, np.ndarray]:
        return {"kappa": self._kappa, "phi_hat": self._phi_used}
