"""What the adaptive Jacobian controllers share: ``u = Ĵ⁻¹(ẋ_d + κ_u e)`` (eq. 6; a damped
pseudo-inverse for a redundant arm) with ``Ĵ = J(q; φ̂)`` (eq. 8) and the adaptive law
``dφ̂/dt = −Γ Wᵀ(q, u) κ_w e`` (eq. 12) over one control period; a guard for a singular
``Ĵ`` (stop, or hold the last command) and the projection of ``φ̂`` onto a box (paper
footnote 1). The controllers differ only in how they choose κ (``ppc``, ``constant_gain``)
and in the inverse (``ppc_redundant``); each composes these pieces in its own step.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal, NamedTuple, Optional

import numpy as np
from pydantic import Field

from ..errors import ScenarioError
from ..maths.adaptation import adaptation_step, clip
from ..maths.jit import njit
from ..maths.kinematics import chain_pose, jacobian, pose_jacobian, pose_regressor
from ..maths.linalg import damped_least_squares, determinant, gram, solve
from ..numbers import NonNegativeReal, PositiveReal, Real
from .base import ControllerParams, Dims
from .events import PHI_PROJECTED, PHI_RELEASED, SINGULAR_HOLD, SINGULAR_RELEASED, SINGULAR_STOP, emit

__all__ = [
    "KINEMATICS", "AdaptiveParams", "AdaptiveArrays", "AdaptiveState", "check_adaptive", "pack_adaptive",
    "check_invertible_start", "square_command", "redundant_command", "singular_guard", "adapt", "parameter_error",
    "LAW", "HOLD", "STOP",
]

#: Kinematic structures the estimate enters: the paper's arm (eqs. 23–26) or the chain read from the MJCF.
KINEMATICS = ("planar_two_link", "mjcf")


class AdaptiveParams(ControllerParams):
    kinematics: Literal["planar_two_link", "mjcf"] = Field(
        "planar_two_link", description="kinematic structure Ĵ is built from: the paper's arm or the chain read from the MJCF")
    Gamma: list[PositiveReal] = Field(..., min_length=1, description="adaptation gains, diagonal of Γ")
    phi_hat0: list[Real] = Field(..., min_length=1, description="initial estimate φ̂(0) [m]")
    phi_bounds: Optional[list[list[Real]]] = Field(
        None, min_length=2, max_length=2,
        description="[lower, upper]: project φ̂ onto this box after each update (paper footnote 1); "
        "an event is logged when a component starts or stops being held at a bound",
    )
    min_det: NonNegativeReal = Field(
        1e-9, description="|det Ĵ| (sqrt det ĴĴᵀ if redundant) at or below this counts as singular [m²]")
    singular: Literal["stop", "hold"] = Field(
        "stop", description="when Ĵ is singular: stop the run, or hold the last finite command until it is invertible again")


class AdaptiveArrays(NamedTuple):
    """Per run (leading axis B): ``gamma phi_lo phi_hi (B, p)``, ``project hold (B,)`` bool,
    ``min_det period (B,)``; ``chain`` the structure Ĵ is built from (shared)."""

    chain: object
    gamma: np.ndarray
    phi_lo: np.ndarray
    phi_hi: np.ndarray
    project: np.ndarray
    min_det: np.ndarray
    hold: np.ndarray
    period: np.ndarray


class AdaptiveState(NamedTuple):
    """Per run: ``phi_hat (B, p)`` the estimate for the next step, ``u_last (B, n)`` the last
    command, ``holding (B,)`` (Ĵ singular, command held), ``clipped (B, p)`` (held at a face)."""

    phi_hat: np.ndarray
    u_last: np.ndarray
    holding: np.ndarray
    clipped: np.ndarray


def parameter_error(message: str, key: str) -> ScenarioError:
    return ScenarioError(message, key=key)


def check_adaptive(params: AdaptiveParams, dims: Dims) -> None:
    """Vector lengths against ``dims.p`` (when known) and the projection box."""
    if dims.p is None:
        return
    names = f" ({', '.join(dims.param_names)})" if dims.param_names else ""
    wanted = f"{dims.p} values{names}"
    for key in ("Gamma", "phi_hat0"):
        if len(getattr(params, key)) != dims.p:
            raise parameter_error(f"expected {wanted}, got {len(getattr(params, key))}", key)
    if params.phi_bounds is not None:
        lo, hi = params.phi_bounds
        for side, values in (("lower", lo), ("upper", hi)):
            if len(values) != dims.p:
                raise parameter_error(f"expected [lower, upper] with {wanted} each, got {len(values)} {side}", "phi_bounds")
        for i, (a, b) in enumerate(zip(lo, hi)):
            if a > b:
                raise parameter_error(f"expected lower <= upper, got lower {a:g} > upper {b:g}", f"phi_bounds[0][{i}]")
        for i, (v, a, b) in enumerate(zip(params.phi_hat0, lo, hi)):
            if not a <= v <= b:
                raise parameter_error(f"expected a value inside phi_bounds [{a:g}, {b:g}], got {v:g}", f"phi_hat0[{i}]")


def pack_adaptive(params: Sequence[AdaptiveParams], dims: Sequence[Dims]) -> tuple[AdaptiveArrays, AdaptiveState]:
    d0 = dims[0]
    B, n, p = len(params), d0.n, int(d0.p or 0)
    lo = np.full((B, p), -np.inf)
    hi = np.full((B, p), np.inf)
    project = np.zeros(B, dtype=np.bool_)
    for b, par in enumerate(params):
        if par.phi_bounds is not None:
            lo[b], hi[b] = par.phi_bounds
            project[b] = True
    arrays = AdaptiveArrays(
        chain=d0.chain,
        gamma=np.array([par.Gamma for par in params], dtype=float).reshape(B, p),
        phi_lo=lo, phi_hi=hi, project=project,
        min_det=np.array([par.min_det for par in params], dtype=float),
        hold=np.array([par.singular == "hold" for par in params], dtype=np.bool_),
        period=np.array([d.period for d in dims], dtype=float),
    )
    state = AdaptiveState(
        phi_hat=np.array([par.phi_hat0 for par in params], dtype=float).reshape(B, p),
        u_last=np.zeros((B, n)),
        holding=np.zeros(B, dtype=np.bool_),
        clipped=np.zeros((B, p), dtype=np.bool_),
    )
    return arrays, state


def check_invertible_start(params: AdaptiveParams, dims: Dims, q0: np.ndarray, square: bool) -> None:
    """Refuse an estimate for which ``Ĵ`` is singular at ``q0``."""
    jac = jacobian(dims.chain, np.asarray(q0, dtype=float), np.asarray(params.phi_hat0, dtype=float))
    if square:
        det = abs(determinant(jac, np.zeros((dims.n, dims.n))))
    else:
        a = np.zeros((dims.m, dims.m))
        gram(jac, a)
        det = math.sqrt(max(determinant(a, np.zeros((dims.m, dims.m))), 0.0))
    if det <= params.min_det:
        raise ScenarioError(
            f"expected an estimate for which Ĵ is invertible at q0 = {np.asarray(q0).tolist()}, "
            f"got phi_hat0 = {list(params.phi_hat0)} (|det Ĵ| = {det:.3g} <= min_det = {params.min_det:g})",
            key="controller.phi_hat0",
        )


# -- compiled pieces ------------------------------------------------------------------------

#: What ``singular_guard`` decided: apply the law's command, hold the last one, stop the run.
LAW, HOLD, STOP = 0, 1, 2


@njit(inline=True)
def square_command(ad, st, b, obs, work, kappa_u, u):
    """``u = Ĵ⁻¹(ẋ_d + κ_u e)`` (eq. 6) with ``Ĵ = J(q; φ̂)``; returns ``|det Ĵ|``."""
    chain_pose(ad.chain, obs.q, work.pose)
    pose_jacobian(ad.chain, work.pose, st.phi_hat[b], work.jac)
    for i in range(obs.e.shape[0]):
        work.v[i] = obs.xdot_d[i] + kappa_u[i] * obs.e[i]
    return abs(solve(work.jac, work.v, work.lu_n, u))


@njit(inline=True)
def redundant_command(ad, st, b, obs, work, kappa_u, z, sigma_min, damping, u):
    """``u = Ĵ⁺(ẋ_d + κ_u e) + (I − Ĵ⁺Ĵ) z`` with the damped pseudo-inverse; returns
    ``sqrt(det ĴĴᵀ)``. ``z (n,)``: the null-space task (zeros for none)."""
    chain_pose(ad.chain, obs.q, work.pose)
    pose_jacobian(ad.chain, work.pose, st.phi_hat[b], work.jac)
    gram(work.jac, work.a_m)
    det = determinant(work.a_m, work.lu_m)
    for i in range(obs.e.shape[0]):
        work.v[i] = obs.xdot_d[i] + kappa_u[i] * obs.e[i]
    damped_least_squares(work.jac, work.v, z, sigma_min, damping, work.a_m, work.w_m, work.lu_m, work.rhs, work.y, u)
    return math.sqrt(det) if det > 0.0 else 0.0


@njit(inline=True)
def singular_guard(ad, st, b, k, conditioning, u, ev):
    """``LAW`` when ``conditioning > min_det``; otherwise ``HOLD`` (``u`` replaced by the last
    command; an event when the hold starts) or ``STOP`` (an event). The end of a hold is an
    event too."""
    if conditioning > ad.min_det[b]:
        if st.holding[b]:
            st.holding[b] = False
            emit(ev, b, SINGULAR_RELEASED, k, 0, conditioning, ad.min_det[b])
        return LAW
    if not ad.hold[b]:
        emit(ev, b, SINGULAR_STOP, k, 0, conditioning, ad.min_det[b])
        return STOP
    if not st.holding[b]:
        st.holding[b] = True
        emit(ev, b, SINGULAR_HOLD, k, 0, conditioning, ad.min_det[b])
    for j in range(u.shape[0]):
        u[j] = st.u_last[b, j]
    return HOLD


@njit(inline=True)
def adapt(ad, st, b, k, obs, work, kappa_w, out, ev):
    """After the command ``out.u``: log the estimate used, advance ``φ̂`` by eq. 12 with
    ``W(q, u)`` (at the pose of this step), project it onto the box (events when a component
    starts or stops being held at a face), keep ``u`` as the last command."""
    phi = st.phi_hat[b]
    for j in range(phi.shape[0]):
        out.phi_used[j] = phi[j]
    pose_regressor(ad.chain, work.pose, out.u, work.w)
    adaptation_step(phi, work.w, kappa_w, obs.e, ad.gamma[b], ad.period[b], work.phi_next)
    for j in range(phi.shape[0]):
        wanted = work.phi_next[j]
        if ad.project[b]:
            lo = ad.phi_lo[b, j]
            hi = ad.phi_hi[b, j]
            held = wanted < lo or wanted > hi
            if held and not st.clipped[b, j]:
                emit(ev, b, PHI_PROJECTED, k, j, lo if wanted < lo else hi, wanted)
            elif st.clipped[b, j] and not held:
                emit(ev, b, PHI_RELEASED, k, j, wanted, 0.0)
            st.clipped[b, j] = held
            wanted = clip(wanted, lo, hi)
        phi[j] = wanted
    for j in range(out.u.shape[0]):
        st.u_last[b, j] = out.u[j]
