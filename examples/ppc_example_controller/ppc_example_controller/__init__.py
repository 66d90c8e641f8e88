"""An example third-party controller for ppc-mujoco: resolved-rate control with a fixed
*nominal* Jacobian, no adaptation and no barrier,

    u = J(q; φ_nom)⁺ (ẋ_d + K e),

the textbook baseline the adaptive law improves on. It lives outside the package and is
found through the entry point ``ppc_mujoco.controllers`` in this directory's
pyproject.toml; a scenario uses it as ``controller: {name: nominal_jacobian, ...}``.

A controller is a parameter block (``Params``), the arrays its compiled step reads
(``Arrays``, leading axis: the runs of a batch), a ``pack`` from the one to the other, and
the step itself, compiled with numba and written once for a single run and a batch; the
engine's loop calls it every control step (see ``ppc_mujoco.kernels.base``).
"""

from __future__ import annotations

import math
from typing import Literal, NamedTuple

import numpy as np
from pydantic import Field

from ppc_mujoco.kernels import Controller, ControllerParams
from ppc_mujoco.maths.jit import njit
from ppc_mujoco.maths.kinematics import Chain, chain_pose, pose_jacobian
from ppc_mujoco.maths.linalg import damped_least_squares
from ppc_mujoco.reals import Real

__all__ = ["NominalJacobian", "NominalJacobianParams", "NominalJacobianArrays"]


class NominalJacobianParams(ControllerParams):
    kinematics: Literal["planar_two_link", "mjcf"] = Field("planar_two_link", description="kinematic structure J is built from")
    phi_nominal: list[Real] = Field(..., min_length=1, description="the believed parameters φ_nom [m]")
    K: list[Real] = Field(..., min_length=1, description="diagonal feedback gain [1/s]")


class NominalJacobianArrays(NamedTuple):
    """``chain`` (shared), ``phi (B, p)`` the believed parameters, ``K (B, m)`` the gains."""

    chain: Chain
    phi: np.ndarray
    K: np.ndarray


class NoState(NamedTuple):
    """The law keeps nothing from one step to the next."""

    none: np.ndarray


@njit
def nominal_step(par, st, b, k, t, obs, work, out, ev):
    chain_pose(par.chain, obs.q, work.pose)
    pose_jacobian(par.chain, work.pose, par.phi[b], work.jac)
    for i in range(obs.e.shape[0]):
        out.kappa[i] = par.K[b, i]
        work.v[i] = obs.xdot_d[i] + par.K[b, i] * obs.e[i]
    for j in range(obs.q.shape[0]):
        work.z[j] = 0.0
    for j in range(par.phi.shape[1]):
        out.phi_used[j] = par.phi[b, j]
    damped_least_squares(work.jac, work.v, work.z, 0.0, 0.0, work.a_m, work.w_m, work.lu_m, work.rhs, work.y, out.u)
    return 0


@njit
def nominal_lyapunov(par, st, b, obs, out, phi_true):
    return math.nan  # no Lyapunov function


class NominalJacobian(Controller):
    """``u = J(q; φ_nom)⁺ (ẋ_d + K e)``."""

    name = "nominal_jacobian"
    Params = NominalJacobianParams
    Arrays = NominalJacobianArrays
    step = nominal_step
    lyapunov = nominal_lyapunov
    square = None  # the pseudo-inverse serves square and redundant arms
    start_inside_bounds = False

    @classmethod
    def check(cls, params, dims):
        if len(params.K) != dims.m:
            raise ValueError(f"K needs {dims.m} values, got {len(params.K)}")
        if dims.p is not None and len(params.phi_nominal) != dims.p:
            raise ValueError(f"phi_nominal needs {dims.p} values ({', '.join(dims.param_names)})")

    @classmethod
    def pack(cls, params, dims):
        B = len(params)
        arrays = NominalJacobianArrays(dims[0].chain, np.array([p.phi_nominal for p in params], dtype=float).reshape(B, -1),
                                       np.array([p.K for p in params], dtype=float).reshape(B, -1))
        return arrays, NoState(np.zeros(B))
