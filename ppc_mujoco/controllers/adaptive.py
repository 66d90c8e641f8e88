"""What the paper's two controllers share: ``u = Ĵ⁻¹(ẋ_d + κe)`` with the adaptive
law ``dφ̂/dt = −Γ Wᵀ(q, u) κ e``; they differ only in how κ is chosen."""

from __future__ import annotations

from typing import Literal, Optional

import numpy as np
from pydantic import Field, field_validator

from ..errors import ControllerFault, ScenarioError
from ..kinematics import get_kinematics, kinematics_needs_model, registered_kinematics
from ..laws import adaptation_rate, control_law
from ..validation import NonNegativeReal, PositiveReal, Real, suggest
from .base import ControlContext, Controller, ControllerParams


class AdaptiveParams(ControllerParams):
    kinematics: str = Field("planar_two_link", description="kinematic structure Ĵ is built from")
    Gamma: list[PositiveReal] = Field(..., min_length=1, description="adaptation gains, diagonal of Γ")
    phi_hat0: list[Real] = Field(..., min_length=1, description="initial estimate φ̂(0) [m]")
    phi_bounds: Optional[list[list[Real]]] = Field(
        None,
        min_length=2,
        max_length=2,
        description="[lower, upper]: project φ̂ onto this box after each update (paper footnote 1); "
        "an event is logged when a component starts or stops being held at a bound",
    )
    min_det: NonNegativeReal = Field(
        1e-9, description="|det Ĵ| (sqrt det ĴĴᵀ if redundant) at or below this counts as singular [m²]"
    )
    singular: Literal["stop", "hold"] = Field(
        "stop",
        description="when Ĵ is singular: stop the run, or hold the last finite command until it is invertible again",
    )

    @field_validator("kinematics")
    @classmethod
    def _known(cls, name: str) -> str:
        if name not in registered_kinematics():
            raise ValueError(
                f"unknown kinematics {name!r}{suggest(name, registered_kinematics())} "
                f"(registered: {', '.join(registered_kinematics())})"
            )
        return name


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
            raise ScenarioError(
                f"{kin.name!r} has {kin.n_joints} joints, the scenario's joints list names {context.n_joints}",
                key="kinematics",
            )
        if kin.n_task != context.n_task:
            raise ScenarioError(
                f"{kin.name!r} has {kin.n_task} task coordinates, the scenario's task_axes {context.n_task}",
                key="kinematics",
            )
        wanted = f"{kin.n_params} values ({', '.join(kin.param_names)})"
        for key in ("Gamma", "phi_hat0"):
            if len(getattr(params, key)) != kin.n_params:
                raise ScenarioError(f"expected {wanted}, got {len(getattr(params, key))}", key=key)
        if params.phi_bounds is not None:
            lo, hi = params.phi_bounds
            for side, values in (("lower", lo), ("upper", hi)):
                if len(values) != kin.n_params:
                    raise ScenarioError(f"expected [lower, upper] with {wanted} each, got {len(values)} {side}", key="phi_bounds")
            for i, (a, b) in enumerate(zip(lo, hi)):
                if a > b:
                    raise ScenarioError(f"expected lower <= upper, got lower {a:g} > upper {b:g}", key=f"phi_bounds[0][{i}]")
            for i, (v, a, b) in enumerate(zip(params.phi_hat0, lo, hi)):
                if not a <= v <= b:
                    raise ScenarioError(f"expected a value inside phi_bounds [{a:g}, {b:g}], got {v:g}", key=f"phi_hat0[{i}]")

    def reset(self) -> None:
        self.phi_hat = self.phi_hat0.copy()
        n = self.context.n_task
        self._kappa = np.zeros(n)
        self._phi_used = self.phi_hat.copy()
        self._u_last = np.zeros(self.context.n_joints)
        self._holding = False  # Ĵ singular, last command held (singular: hold)
        self._clipped = np.zeros(len(self.phi_hat0), dtype=bool)  # components held at a phi_bounds face
        self.pending_events.clear()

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
            raise ScenarioError(
                f"expected an estimate for which Ĵ is invertible at q0 = {np.asarray(q).tolist()}, "
                f"got phi_hat0 = {self.phi_hat0.tolist()} (|det Ĵ| = {det:.3g} <= min_det = {self.params.min_det:g})",
                key="controller.phi_hat0",
            )

    def compute(self, t, q, x, x_d, xdot_d):
        e = x_d - x
        kappa, kappa_u, kappa_w = self.gains(t, e)
        j_hat = self.kin.jacobian(q, self.phi_hat)
        det = self.conditioning(j_hat)
        if det > self.params.min_det:
            u = self.command(q, j_hat, xdot_d, kappa_u, e)
            if self._holding:
                self._holding = False
                self.pending_events.append(
                    ("singular_released", f"|det Ĵ| = {abs(det):.3g} > min_det again at t = {t:.4f} s; the law resumes")
                )
        else:
            u = self._singular(t, det)
        self._kappa = kappa
        self._phi_used = self.phi_hat
        self._u_last = u
        # Explicit Euler over the control period: φ̂(t+T) = φ̂(t) + T dφ̂/dt (eq. 12).
        w = self.kin.regressor(q, u)
        phi_next = self.phi_hat + self.context.period * adaptation_rate(w, kappa_w, e, self.gamma)
        if self.phi_lo is not None:
            phi_next = self._project(t, phi_next)
        self.phi_hat = phi_next
        return u

    def _singular(self, t: float, det: float) -> np.ndarray:
        """The command when ``|det Ĵ| <= min_det``: stop (``ControllerFault``) or hold."""
        what = f"|det Ĵ| = {abs(det):.3g} <= min_det {self.params.min_det:g} at t = {t:.4f} s"
        if self.params.singular == "stop":
            raise ControllerFault("singular_jacobian", f"estimated Jacobian singular: {what}")
        if not self._holding:
            self._holding = True
            self.pending_events.append(
                ("singular_jacobian", f"estimated Jacobian singular: {what}; holding the last command u = {np.round(self._u_last, 6).tolist()}")
            )
        return self._u_last

    def _project(self, t: float, phi: np.ndarray) -> np.ndarray:
        """Paper footnote 1: φ̂ projected onto ``[phi_lo, phi_hi]``; an event when a
        component starts or stops being held at a face of the box."""
        clipped = (phi < self.phi_lo) | (phi > self.phi_hi)
        if np.any(clipped != self._clipped):
            names = self.kin.param_names
            for j in np.flatnonzero(clipped & ~self._clipped):
                side, bound = ("lower", self.phi_lo[j]) if phi[j] < self.phi_lo[j] else ("upper", self.phi_hi[j])
                self.pending_events.append(
                    ("phi_projected", f"estimate {names[j]} held at its {side} bound {bound:g} (update wanted {phi[j]:.5g}) at t = {t:.4f} s")
                )
            for j in np.flatnonzero(~clipped & self._clipped):
                self.pending_events.append(("phi_released", f"estimate {names[j]} = {phi[j]:.5g} back inside phi_bounds at t = {t:.4f} s"))
            self._clipped = clipped
        return np.clip(phi, self.phi_lo, self.phi_hi)

    def _fused(self, barrier: bool, k: np.ndarray, kappa_max: float):
        # The fused path covers the paper's plain case only; everything else (events of the
        # projection, singular hold, model-built kinematics) runs through compute().
        if (self.params.kinematics != "planar_two_link" or self.context.kinematics is not None
                or self.phi_lo is not None or self.params.singular != "stop"
                or self.context.performance.time_varying or not self.context.performance.symmetric):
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


def _kinematics(params: AdaptiveParams, context: ControlContext):
    """The context's model-built kinematics if the engine supplied one, else the named one."""
    if context.kinematics is not None:
        return context.kinematics
    return get_kinematics(params.kinematics)
