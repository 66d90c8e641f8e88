"""The prescribed-performance law for redundant arms (``n`` joints > ``m`` task coordinates):

    u = Ĵ⁺ (ẋ_d + (κ − ρ̇/ρ) e) + (I − Ĵ⁺ Ĵ) z,      dφ̂/dt = −Γ Wᵀ(q, u) (β/b)² κ e,

with ``Ĵ⁺`` the damped pseudo-inverse (exact away from singularities) and ``z = −k_null ∂H/∂q``
a null-space task (joint-limit avoidance or a rest posture; the joint-limit gradient bounded
so that one control period of it moves a joint at most its distance to the nearer limit,
``maths.redundancy.limit_step_bound``). Where ``Ĵ Ĵ⁺ = I`` the
null-space term does not reach the task (``Ĵ (I − Ĵ⁺Ĵ) = 0``), ``Ĵ u = ẋ_d + κe`` exactly as
for eq. 6, and the paper's Lyapunov argument holds unchanged (``docs/redundant.md``).
The gains, the adaptation and V are those of ``ppc``.
"""

from __future__ import annotations

from typing import Literal, NamedTuple, Optional

import numpy as np
from pydantic import Field, model_validator

from ..errors import ScenarioError
from ..maths.jit import njit
from ..maths.redundancy import joint_limit_gradient, limit_step_bound, posture_gradient
from .adaptive import (
    AdaptiveArrays,
    AdaptiveState,
    check_adaptive,
    check_invertible_start,
    guarded_adapt,
    law_error,
    pack_adaptive,
    redundant_command,
)
from .base import Controller, register_controller
from .ppc import PPCParams, barrier_gains_of, barrier_lyapunov, check_gains, pack_barrier

__all__ = ["RedundantPPCParams", "RedundantPPCArrays", "RedundantPPC"]

NULL_SPACE = ("none", "joint_limits", "posture")


class RedundantPPCParams(PPCParams):
    null_space: Literal["joint_limits", "posture", "none"] = Field(
        "joint_limits", description="null-space task: avoid the MJCF joint limits, return to q_rest, or none")
    null_gain: float = Field(1.0, ge=0, description="k_null in z = -k_null dH/dq [1/s]")
    q_rest: Optional[list[float]] = Field(None, description="rest posture for null_space: posture [rad]; default mid-range")
    sigma_min: float = Field(0.02, gt=0, description="damping starts when the smallest singular value of Ĵ is below this [m]")
    damping: float = Field(0.05, ge=0, description="largest damping λ of the pseudo-inverse [m]")

    @model_validator(mode="after")
    def _rest(self):
        if self.null_space != "posture" and self.q_rest is not None:
            raise ValueError("q_rest is only used with null_space: posture")
        return self


class RedundantPPCArrays(NamedTuple):
    """``adapt``, ``k (B, m)``, ``kappa_max (B,)`` as ``ppc``; ``null_space (B,)`` (index in
    ``NULL_SPACE``), ``null_gain sigma_min damping (B,)``, ``q_rest joint_lo joint_hi (B, n)``
    (the control period is the observation's, ``obs.period``)."""

    adapt: AdaptiveArrays
    k: np.ndarray
    kappa_max: np.ndarray
    null_space: np.ndarray
    null_gain: np.ndarray
    q_rest: np.ndarray
    joint_lo: np.ndarray
    joint_hi: np.ndarray
    sigma_min: np.ndarray
    damping: np.ndarray


@njit(inline=True)
def redundant_step(par, st, b, k, t, obs, work, out, ev):
    e = law_error(par.adapt, st, b, k, obs, work.e_law)
    barrier_gains_of(par.k[b], par.kappa_max[b], obs, e, out.kappa, work.kappa_u, work.drive)
    mode = par.null_space[b]
    for j in range(obs.q.shape[0]):
        if mode == 1:
            lo, hi = par.joint_lo[b, j], par.joint_hi[b, j]
            work.z[j] = limit_step_bound(-par.null_gain[b] * joint_limit_gradient(obs.q[j], lo, hi), obs.q[j], lo, hi,
                                         obs.period[0])
        elif mode == 2:
            work.z[j] = -par.null_gain[b] * posture_gradient(obs.q[j], par.q_rest[b, j])
        else:
            work.z[j] = 0.0
    conditioning = redundant_command(par.adapt, st, b, obs, e, work, work.kappa_u, work.z, par.sigma_min[b],
                                     par.damping[b], out)
    return guarded_adapt(par.adapt, st, b, k, obs, e, conditioning, work, out, ev)


@njit(inline=True)
def redundant_lyapunov(par, st, b, obs, out, phi_true):
    return barrier_lyapunov(par.k[b], par.adapt.gamma[b], obs, out.phi_used, phi_true)


@register_controller
class RedundantPPC(Controller):
    """``ppc`` with ``Ĵ⁺`` in place of ``Ĵ⁻¹`` and a null-space task (see the module)."""

    name = "ppc_redundant"
    Params = RedundantPPCParams
    Arrays = RedundantPPCArrays
    step = redundant_step
    lyapunov = redundant_lyapunov
    lyapunov_title = "V (eq. 14)"
    square = False

    @classmethod
    def check(cls, params, dims):
        check_adaptive(params, dims)
        check_gains(params, dims)
        if params.q_rest is not None and len(params.q_rest) != dims.n:
            raise ScenarioError(f"expected {dims.n} values (one per joint), got {len(params.q_rest)}", key="q_rest")
        if dims.joint_range is not None and params.null_space == "joint_limits":
            if not np.any(np.all(np.isfinite(dims.joint_range), axis=1)):
                raise ScenarioError("null_space: joint_limits needs joints with a range in the MJCF (none has one)",
                                    key="null_space")

    @classmethod
    def pack(cls, params, dims) -> tuple[RedundantPPCArrays, AdaptiveState]:
        adaptive, state = pack_adaptive(params, dims)
        k, cap = pack_barrier(params, dims)
        B, n = len(params), dims[0].n
        lo, hi, rest = np.full((B, n), -np.inf), np.full((B, n), np.inf), np.zeros((B, n))
        for b, (par, d) in enumerate(zip(params, dims)):
            rng = d.joint_range if d.joint_range is not None else np.tile([-np.inf, np.inf], (n, 1))
            lo[b], hi[b] = rng[:, 0], rng[:, 1]
            finite = np.all(np.isfinite(rng), axis=1)
            mid = np.where(finite, np.where(finite[:, None], rng, 0.0).mean(axis=1), 0.0)  # no inf - inf for unlimited joints
            rest[b] = par.q_rest if par.q_rest is not None else mid
        return RedundantPPCArrays(
            adaptive, k, cap,
            null_space=np.array([NULL_SPACE.index(par.null_space) for par in params], dtype=np.int64),
            null_gain=np.array([par.null_gain for par in params], dtype=float),
            q_rest=rest, joint_lo=lo, joint_hi=hi,
            sigma_min=np.array([par.sigma_min for par in params], dtype=float),
            damping=np.array([par.damping for par in params], dtype=float),
        ), state

    @classmethod
    def initial_check(cls, params, dims, q0):
        check_invertible_start(params, dims, q0, square=False)
        if params.null_space == "joint_limits" and dims.joint_range is not None:
            lo, hi = dims.joint_range.T
            bad = np.flatnonzero(~((q0 > lo) & (q0 < hi)) & np.isfinite(lo))
            if bad.size:
                i = int(bad[0])
                raise ScenarioError(f"q0[{i}] = {q0[i]:g} is not strictly inside the joint range [{lo[i]:g}, {hi[i]:g}]",
                                    key="q0")
