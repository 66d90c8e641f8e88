"""What the adaptive Jacobian controllers share: ``u = Ĵ⁻¹(ẋ_d + κ_u e)`` (eq. 6; a damped
pseudo-inverse for a redundant arm) with ``Ĵ = J(q; φ̂)`` (eq. 8) and the adaptive law
``dφ̂/dt = −Γ Wᵀ(q, u) s`` (eq. 12, with the drive ``s = κ_w e``; a law's own weighting
otherwise) over one control period; a guard for a singular ``Ĵ`` (stop, or hold the last
command) and the projection of ``φ̂`` onto a box (paper footnote 1). The controllers differ
in how they choose κ and the drive (``ppc``, ``constant_gain``, ``bechlioulis_rovithakis``,
``funnel_controller``) and in the inverse (``ppc_redundant``); each composes these pieces.

The robust modifications of adaptive control are options of every one of them (all off by
default, when the law is the paper's exactly):

* ``sigma`` (σ-modification): ``− σ Γ (φ̂ − φ_c)`` added to the law, a leak towards
  ``sigma_centre`` (default ``phi_hat0``);
* ``dead_zone``: axis i drives the adaptation only while ``|e_i| ≥ dead_zone · b_i``;
* ``normalise``: ``Γ / (1 + ‖W(q, u)‖²)`` in place of ``Γ``;
* ``phi_bounds``: the projection;
* ``freeze_near``: no adaptation at a step where some ``|e_i| ≥ freeze_near · b_i`` (near
  the barrier's pole, where one explicit-Euler step with a large κ can throw φ̂ far);
* ``adaptation_gain_max``: the drive limited to ``|s_i| ≤ adaptation_gain_max · |e_i|``
  (slowing the adaptation near the pole instead of stopping it);
* ``error_filter``: the law uses a first-order low-pass of the measured error (time
  constant τ, ``e_f ← e_f + (1 − e^(−T/τ)) (e − e_f)``, ``e_f = e`` at t = 0); the record's
  ``e`` stays the measured one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Literal, NamedTuple, Optional

import numpy as np
from pydantic import Field

from ..errors import ScenarioError
from ..maths.adaptation import adaptation_step, clip, regressor_norm2
from ..maths.bounds import active_bound
from ..maths.jit import njit
from ..maths.kinematics import chain_pose, jacobian, pose_jacobian, pose_regressor
from ..maths.linalg import damped_least_squares, determinant, gram, solve_pair
from ..reals import NonNegativeReal, PositiveReal, Real
from .base import ControllerParams, Dims
from .events import PHI_PROJECTED, PHI_RELEASED, SINGULAR_HOLD, SINGULAR_RELEASED, SINGULAR_STOP, emit

__all__ = [
    "AdaptiveParams", "AdaptiveArrays", "AdaptiveState", "check_adaptive", "pack_adaptive",
    "check_invertible_start", "estimate_potential", "law_error", "square_command", "redundant_command", "singular_guard", "adapt",
    "guarded_adapt",
    "parameter_error", "LAW", "HOLD", "STOP",
]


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
    sigma: NonNegativeReal = Field(
        0.0, description="σ-modification: the law gains -sigma Γ (φ̂ - sigma_centre), a leak of rate sigma Γ [1/(s Γ)]; 0: off")
    sigma_centre: Optional[list[Real]] = Field(
        None, min_length=1, description="where the σ-modification leaks φ̂ to [m]; default phi_hat0")
    dead_zone: NonNegativeReal = Field(
        0.0, lt=1, description="axis i drives the adaptation only while |e_i| >= dead_zone b_i (a fraction of its bound); 0: off")
    normalise: bool = Field(False, description="normalised gradient: Γ / (1 + |W(q, u)|²) in place of Γ")
    freeze_near: Optional[float] = Field(
        None, gt=0, le=1,
        description="no adaptation at a step where some |e_i| >= freeze_near b_i (a fraction of its bound); default: never")
    adaptation_gain_max: Optional[PositiveReal] = Field(
        None, description="the adaptation's drive limited to |s_i| <= adaptation_gain_max |e_i| [1/s]; default: no limit")
    error_filter: NonNegativeReal = Field(
        0.0, description="time constant [s] of a first-order low-pass of the measured error the law uses; 0: off")


class AdaptiveArrays(NamedTuple):
    """Per run (leading axis B): ``gamma phi_lo phi_hi sigma_centre (B, p)``, ``project hold
    normalise filtered (B,)`` bool, ``min_det sigma dead_zone freeze_near gain_max
    filter_alpha (B,)`` (``freeze_near gain_max`` inf when off); ``chain`` the structure Ĵ is
    built from (shared). The control period is the observation's (``obs.period``)."""

    chain: object
    gamma: np.ndarray
    phi_lo: np.ndarray
    phi_hi: np.ndarray
    project: np.ndarray
    min_det: np.ndarray
    hold: np.ndarray
    sigma: np.ndarray
    sigma_centre: np.ndarray
    dead_zone: np.ndarray
    normalise: np.ndarray
    freeze_near: np.ndarray
    gain_max: np.ndarray
    filtered: np.ndarray
    filter_alpha: np.ndarray


class AdaptiveState(NamedTuple):
    """Per run: ``phi_hat (B, p)`` the estimate for the next step, ``u_last (B, n)`` the last
    command, ``holding (B,)`` (Ĵ singular, command held), ``clipped (B, p)`` (held at a face),
    ``e_filtered (B, m)`` the filtered error (``error_filter``)."""

    phi_hat: np.ndarray
    u_last: np.ndarray
    holding: np.ndarray
    clipped: np.ndarray
    e_filtered: np.ndarray


def parameter_error(message: str, key: str) -> ScenarioError:
    return ScenarioError(message, key=key)


def check_adaptive(params: AdaptiveParams, dims: Dims) -> None:
    """Vector lengths against ``dims.p`` (when known) and the projection box."""
    if dims.p is None:
        return
    names = f" ({', '.join(dims.param_names)})" if dims.param_names else ""
    wanted = f"{dims.p} values{names}"
    keys = ("Gamma", "phi_hat0", "sigma_centre") if params.sigma_centre is not None else ("Gamma", "phi_hat0")
    for key in keys:
        if len(getattr(params, key)) != dims.p:
            raise parameter_error(f"expected {wanted}, got {len(getattr(params, key))}", key)
    if params.phi_bounds is not None:
        lo, hi = params.phi_bounds
        for side, values in (("lower", lo), ("upper", hi)):
            if len(values) != dims.p:
                raise parameter_error(f"expected [lower, upper] with {wanted} each, got {len(values)} {side}", "phi_bounds")
        for i, (lo_i, hi_i) in enumerate(zip(lo, hi)):
            if lo_i > hi_i:
                raise parameter_error(f"expected lower <= upper, got lower {lo_i:g} > upper {hi_i:g}", f"phi_bounds[0][{i}]")
        for i, (v, lo_i, hi_i) in enumerate(zip(params.phi_hat0, lo, hi)):
            if not lo_i <= v <= hi_i:
                raise parameter_error(f"expected a value inside phi_bounds [{lo_i:g}, {hi_i:g}], got {v:g}", f"phi_hat0[{i}]")


def pack_adaptive(params: Sequence[AdaptiveParams], dims: Sequence[Dims]) -> tuple[AdaptiveArrays, AdaptiveState]:
    d0 = dims[0]
    B, n, m, p = len(params), d0.n, d0.m, int(d0.p or 0)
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
        sigma=np.array([par.sigma for par in params], dtype=float),
        sigma_centre=np.array([par.sigma_centre if par.sigma_centre is not None else par.phi_hat0 for par in params],
                              dtype=float).reshape(B, p),
        dead_zone=np.array([par.dead_zone for par in params], dtype=float),
        normalise=np.array([par.normalise for par in params], dtype=np.bool_),
        freeze_near=np.array([par.freeze_near if par.freeze_near is not None else np.inf for par in params], dtype=float),
        gain_max=np.array([par.adaptation_gain_max if par.adaptation_gain_max is not None else np.inf for par in params],
                          dtype=float),
        filtered=np.array([par.error_filter > 0 for par in params], dtype=np.bool_),
        filter_alpha=np.array([-math.expm1(-d.period / par.error_filter) if par.error_filter > 0 else 1.0
                               for par, d in zip(params, dims)], dtype=float),
    )
    state = AdaptiveState(
        phi_hat=np.array([par.phi_hat0 for par in params], dtype=float).reshape(B, p),
        u_last=np.zeros((B, n)),
        holding=np.zeros(B, dtype=np.bool_),
        clipped=np.zeros((B, p), dtype=np.bool_),
        e_filtered=np.zeros((B, m)),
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
def estimate_potential(gamma: np.ndarray, phi_used: np.ndarray, phi_true: np.ndarray) -> float:
    """``½ φ̃ᵀ Γ⁻¹ φ̃`` with ``φ̃ = φ − φ̂`` (the estimate's term of V) [m²/s]."""
    a = 0.0
    for j in range(phi_used.shape[0]):
        f = phi_true[j] - phi_used[j]
        a += f * f / gamma[j]
    return 0.5 * a


@njit(inline=True)
def law_error(ad: Any, st: Any, b: int, k: int, obs: Any, e: np.ndarray) -> np.ndarray:
    """The error the law uses, into ``e (m,)``: the measured ``obs.e``, or with
    ``error_filter`` its first-order low-pass (started at the measured value at step 0)."""
    if not ad.filtered[b]:
        for i in range(e.shape[0]):
            e[i] = obs.e[i]
        return e
    f = st.e_filtered[b]
    alpha = ad.filter_alpha[b]
    for i in range(e.shape[0]):
        if k == 0:
            f[i] = obs.e[i]
        else:
            f[i] = f[i] + alpha * (obs.e[i] - f[i])
        e[i] = f[i]
    return e


@njit(inline=True)
def square_command(ad: Any, st: Any, b: int, obs: Any, e: np.ndarray, work: Any, kappa_u: np.ndarray, out: Any) -> float:
    """``u = Ĵ⁻¹(ẋ_d + κ_u e)`` (eq. 6) with ``Ĵ = J(q; φ̂)`` into ``out.u``, and its
    feedforward part ``Ĵ⁻¹ẋ_d`` into ``out.u_feedforward``; returns ``|det Ĵ|``."""
    chain_pose(ad.chain, obs.q, work.pose)
    pose_jacobian(ad.chain, work.pose, st.phi_hat[b], work.jac)
    for i in range(e.shape[0]):
        work.v[i] = obs.xdot_d[i] + kappa_u[i] * e[i]
    return abs(solve_pair(work.jac, work.v, obs.xdot_d, work.lu_n, out.u, out.u_feedforward))


@njit(inline=True)
def redundant_command(ad: Any, st: Any, b: int, obs: Any, e: np.ndarray, work: Any, kappa_u: np.ndarray, z: np.ndarray,
                      sigma_min: float, damping: float, out: Any) -> float:
    """``u = Ĵ⁺(ẋ_d + κ_u e) + (I − Ĵ⁺Ĵ) z`` with the damped pseudo-inverse into ``out.u``
    (and the same with ``e = 0`` into ``out.u_feedforward``); returns ``sqrt(det ĴĴᵀ)``.
    ``z (n,)``: the null-space task (zeros for none)."""
    chain_pose(ad.chain, obs.q, work.pose)
    pose_jacobian(ad.chain, work.pose, st.phi_hat[b], work.jac)
    gram(work.jac, work.a_m)
    det = determinant(work.a_m, work.lu_m)
    for i in range(e.shape[0]):
        work.v[i] = obs.xdot_d[i] + kappa_u[i] * e[i]
    damped_least_squares(work.jac, work.v, z, sigma_min, damping, work.a_m, work.w_m, work.lu_m, work.rhs, work.y, out.u)
    for i in range(e.shape[0]):
        work.v[i] = obs.xdot_d[i]
    damped_least_squares(work.jac, work.v, z, sigma_min, damping, work.a_m, work.w_m, work.lu_m, work.rhs, work.y,
                         out.u_feedforward)
    return math.sqrt(det) if det > 0.0 else 0.0


@njit(inline=True)
def singular_guard(ad: Any, st: Any, b: int, k: int, conditioning: float, u: np.ndarray, ev: Any) -> int:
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
def adapt(ad: Any, st: Any, b: int, k: int, obs: Any, e: np.ndarray, work: Any, drive: np.ndarray, out: Any, ev: Any) -> None:
    """After the command ``out.u``: log the estimate used, advance ``φ̂`` by eq. 12 with
    ``W(q, u)`` (at the pose of this step) and the drive ``drive (m,)`` (``κ_w e``), after the
    options (freeze near the pole, dead zone, limit on the adaptation gain, normalisation,
    σ-modification; ``e (m,)`` the error the law used); project it onto the box (events when a
    component starts or stops being held at a face); keep ``u`` as the last command."""
    phi = st.phi_hat[b]
    for j in range(phi.shape[0]):
        out.phi_used[j] = phi[j]
    pose_regressor(ad.chain, work.pose, out.u, work.w)
    freeze = ad.freeze_near[b]
    dead = ad.dead_zone[b]
    cap = ad.gain_max[b]
    frozen = False
    if freeze <= 1.0:
        for i in range(e.shape[0]):
            if abs(e[i]) >= freeze * active_bound(e[i], obs.upper[i], obs.lower[i]):
                frozen = True
    for i in range(e.shape[0]):
        if frozen or (dead > 0.0 and abs(e[i]) < dead * active_bound(e[i], obs.upper[i], obs.lower[i])):
            drive[i] = 0.0
        elif abs(drive[i]) > cap * abs(e[i]):
            drive[i] = cap * e[i]
    scale = 1.0 / (1.0 + regressor_norm2(work.w)) if ad.normalise[b] else 1.0
    adaptation_step(phi, work.w, drive, ad.gamma[b], obs.period[0], scale, ad.sigma[b], ad.sigma_centre[b], work.phi_next)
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


@njit(inline=True)
def guarded_adapt(ad: Any, st: Any, b: int, k: int, obs: Any, e: np.ndarray, conditioning: float, work: Any, out: Any, ev: Any) -> int:
    """The end of every adaptive law's step, once its command ``out.u`` is made with the
    given ``conditioning``: the singular guard (1: the run stops), then the estimate's update
    with the law's drive ``work.drive`` (0: the step is done)."""
    if singular_guard(ad, st, b, k, conditioning, out.u, ev) == STOP:
        return 1
    adapt(ad, st, b, k, obs, e, work, work.drive, out, ev)
    return 0
