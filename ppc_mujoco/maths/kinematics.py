"""Kinematics of a serial chain of hinge and slide joints, linear in its link lengths φ:
forward map ``x = f(q; φ)``, Jacobian ``J(q; φ) = ∂f/∂q`` and regressor ``W(q, ζ)`` with
``J(q; φ) ζ = W(q, ζ) φ`` (paper eq. 3, Property 1); ``Ĵ(q) = J(q; φ̂)`` (eq. 8).

Product of exponentials about the reference configuration ``q_ref``: with
``θ = q − q_ref``, ``R_j = Rot(ω_j, θ_j)`` (identity for a slide) and ``Rc_k = R_1 ⋯ R_k``,

    x = P ( Σ_p φ_p Rc_{k_p} d̂_p  +  Σ_c Rc_{k_c} c_c  +  Σ_{slide i} θ_i Rc_{i−1} ω_i ),

``P`` selecting the task axes. ``φ_p`` are the lengths of link offsets along directions
``d̂_p`` known from the model (the adaptive-Jacobian assumption); ``c_c`` are offsets that
cannot enter ``J`` (a base position, offsets along the axes that turn them). With the
world joint axes ``a_j = Rc_{j−1} ω_j`` (zero for a slide), the velocity of a term at level
``k`` is ``(Σ_{hinge j<k} ζ_j a_j) × (Rc_k d)``, so ``W(q, ζ)[:, p] = P Σ_{j<k_p} ζ_j a_j × Rc_{k_p} d̂_p``.

The paper's planar two-link arm (eqs. 23–26) is the chain ``planar_two_link()``: two
hinges about z at the origin, ``φ = (L1, L2)`` along x, task axes (x, y), which gives
``f = (L1 c1 + L2 c12, L1 s1 + L2 s12)``.

A ``Chain`` holds arrays only (it is an argument of compiled code); a ``Pose`` holds the
frames at one ``q``, computed once per control step and shared by ``J`` and ``W``.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from .jit import njit

__all__ = [
    "Chain", "Pose", "make_chain", "planar_two_link", "new_pose", "chain_pose", "pose_forward", "pose_jacobian",
    "pose_regressor", "forward", "jacobian", "regressor",
]


class Chain(NamedTuple):
    """A serial chain (``n`` joints, ``p`` estimated lengths, ``c`` fixed offsets, ``m`` task axes).

    Attributes:
      is_slide: ``(n,)`` joint kinds.
      axes: ``(n, 3)`` unit joint axes at ``q_ref`` (world frame); skew, skew2: ``(n, 3, 3)``
        ``[ω]×`` and ``[ω]×²``.
      q_ref: ``(n,)`` reference joint positions [rad or m].
      param_dirs, param_levels: ``(p, 3)`` unit directions, ``(p,)`` number of joints that turn each.
      const_vecs, const_levels: ``(c, 3)`` fixed offsets [m], ``(c,)``.
      task_axes: ``(m,)`` world coordinates that form x.
    """

    is_slide: np.ndarray
    axes: np.ndarray
    skew: np.ndarray
    skew2: np.ndarray
    q_ref: np.ndarray
    param_dirs: np.ndarray
    param_levels: np.ndarray
    const_vecs: np.ndarray
    const_levels: np.ndarray
    task_axes: np.ndarray


class Pose(NamedTuple):
    """Frames of a chain at one ``q``: ``rc (n+1, 3, 3)`` cumulative rotations, ``axis (n, 3)``
    world joint axes (zero for slides), ``theta (n,)``, and the terms ``vp (p, 3)``,
    ``vc (c, 3)``, ``vs (n, 3)`` (slide directions; zero for hinges) in the world frame."""

    rc: np.ndarray
    axis: np.ndarray
    theta: np.ndarray
    vp: np.ndarray
    vc: np.ndarray
    vs: np.ndarray


def _skew(w: np.ndarray) -> np.ndarray:
    out = np.zeros((len(w), 3, 3))
    out[:, 0, 1], out[:, 0, 2], out[:, 1, 2] = -w[:, 2], w[:, 1], -w[:, 0]
    out[:, 1, 0], out[:, 2, 0], out[:, 2, 1] = w[:, 2], -w[:, 1], w[:, 0]
    return out


def make_chain(is_slide: Any, axes: Any, q_ref: Any, param_dirs: Any, param_levels: Any, const_vecs: Any, const_levels: Any,
               task_axes: Any) -> Chain:
    """A ``Chain`` from its parts (skew matrices computed, dtypes fixed)."""
    axes = np.ascontiguousarray(axes, dtype=float).reshape(-1, 3)
    k = _skew(axes)
    return Chain(
        is_slide=np.ascontiguousarray(is_slide, dtype=np.bool_),
        axes=axes,
        skew=k,
        skew2=np.ascontiguousarray(k @ k),
        q_ref=np.ascontiguousarray(q_ref, dtype=float),
        param_dirs=np.ascontiguousarray(param_dirs, dtype=float).reshape(-1, 3),
        param_levels=np.ascontiguousarray(param_levels, dtype=np.int64),
        const_vecs=np.ascontiguousarray(const_vecs, dtype=float).reshape(-1, 3),
        const_levels=np.ascontiguousarray(const_levels, dtype=np.int64),
        task_axes=np.ascontiguousarray(task_axes, dtype=np.int64),
    )


def planar_two_link() -> Chain:
    """The paper's arm (eqs. 23–26): hinges about z at the origin, φ = (L1, L2) along x, x = (x, y)."""
    z = [0.0, 0.0, 1.0]
    return make_chain([False, False], [z, z], [0.0, 0.0], [[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]], [1, 2],
                      np.zeros((0, 3)), np.zeros(0), [0, 1])


@njit(allocates=True)
def new_pose(chain: Chain) -> Pose:
    """Scratch for ``chain_pose`` (allocates)."""
    n = chain.axes.shape[0]
    return Pose(np.zeros((n + 1, 3, 3)), np.zeros((n, 3)), np.zeros(n), np.zeros((chain.param_dirs.shape[0], 3)),
                np.zeros((chain.const_vecs.shape[0], 3)), np.zeros((n, 3)))


@njit
def _rotate(r: np.ndarray, v: np.ndarray, out: np.ndarray, row: int) -> None:
    """``out[row] = r v`` for ``r (3, 3)``, ``v (3,)``."""
    for i in range(3):
        out[row, i] = r[i, 0] * v[0] + r[i, 1] * v[1] + r[i, 2] * v[2]


@njit
def chain_pose(chain: Chain, q: np.ndarray, pose: Pose) -> None:
    """Fill ``pose`` with the frames at ``q (n,)``."""
    n = chain.axes.shape[0]
    rc = pose.rc
    for i in range(3):
        for j in range(3):
            rc[0, i, j] = 1.0 if i == j else 0.0
    for j in range(n):
        th = q[j] - chain.q_ref[j]
        pose.theta[j] = th
        if chain.is_slide[j]:
            for a in range(3):
                for b in range(3):
                    rc[j + 1, a, b] = rc[j, a, b]
                pose.axis[j, a] = 0.0
            _rotate(rc[j], chain.axes[j], pose.vs, j)
        else:
            s = math.sin(th)
            c1 = 1.0 - math.cos(th)
            k = chain.skew[j]
            k2 = chain.skew2[j]
            for a in range(3):
                for b in range(3):
                    acc = 0.0
                    for t in range(3):
                        rot = (1.0 if t == b else 0.0) + s * k[t, b] + c1 * k2[t, b]
                        acc += rc[j, a, t] * rot
                    rc[j + 1, a, b] = acc
                pose.vs[j, a] = 0.0
            _rotate(rc[j], chain.axes[j], pose.axis, j)
    for p in range(chain.param_dirs.shape[0]):
        _rotate(rc[chain.param_levels[p]], chain.param_dirs[p], pose.vp, p)
    for c in range(chain.const_vecs.shape[0]):
        _rotate(rc[chain.const_levels[c]], chain.const_vecs[c], pose.vc, c)


@njit
def _cross_row(a: np.ndarray, b: np.ndarray, i: int) -> float:
    """Component ``i`` of ``a × b`` (3-vectors)."""
    if i == 0:
        return a[1] * b[2] - a[2] * b[1]
    if i == 1:
        return a[2] * b[0] - a[0] * b[2]
    return a[0] * b[1] - a[1] * b[0]


@njit
def pose_forward(chain: Chain, pose: Pose, phi: np.ndarray, x: np.ndarray) -> None:
    """``x (m,) = f(q; φ)`` at the pose's ``q``, for ``phi (p,)`` [m]."""
    for r in range(chain.task_axes.shape[0]):
        i = chain.task_axes[r]
        s = 0.0
        for p in range(chain.param_dirs.shape[0]):
            s += phi[p] * pose.vp[p, i]
        for c in range(chain.const_vecs.shape[0]):
            s += pose.vc[c, i]
        for j in range(chain.axes.shape[0]):
            if chain.is_slide[j]:
                s += pose.theta[j] * pose.vs[j, i]
        x[r] = s


@njit
def pose_jacobian(chain: Chain, pose: Pose, phi: np.ndarray, jac: np.ndarray) -> None:
    """``jac (m, n) = J(q; φ)`` at the pose's ``q``."""
    n = chain.axes.shape[0]
    for r in range(chain.task_axes.shape[0]):
        i = chain.task_axes[r]
        for j in range(n):
            a = pose.axis[j]
            s = 0.0
            for p in range(chain.param_dirs.shape[0]):
                if j < chain.param_levels[p]:
                    s += phi[p] * _cross_row(a, pose.vp[p], i)
            for c in range(chain.const_vecs.shape[0]):
                if j < chain.const_levels[c]:
                    s += _cross_row(a, pose.vc[c], i)
            for t in range(j + 1, n):
                if chain.is_slide[t]:
                    s += pose.theta[t] * _cross_row(a, pose.vs[t], i)
            if chain.is_slide[j]:
                s += pose.vs[j, i]
            jac[r, j] = s


@njit
def pose_regressor(chain: Chain, pose: Pose, zeta: np.ndarray, w: np.ndarray) -> None:
    """``w (m, p) = W(q, ζ)`` at the pose's ``q``, for ``zeta (n,)``."""
    for r in range(chain.task_axes.shape[0]):
        i = chain.task_axes[r]
        for p in range(chain.param_dirs.shape[0]):
            s = 0.0
            for j in range(chain.param_levels[p]):
                s += zeta[j] * _cross_row(pose.axis[j], pose.vp[p], i)
            w[r, p] = s


@njit(allocates=True)
def forward(chain: Chain, q: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """``f(q; φ)`` ``(m,)`` (allocates; the kernels use ``chain_pose`` and ``pose_forward``)."""
    pose = new_pose(chain)
    chain_pose(chain, q, pose)
    x = np.zeros(chain.task_axes.shape[0])
    pose_forward(chain, pose, phi, x)
    return x


@njit(allocates=True)
def jacobian(chain: Chain, q: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """``J(q; φ)`` ``(m, n)`` (allocates)."""
    pose = new_pose(chain)
    chain_pose(chain, q, pose)
    jac = np.zeros((chain.task_axes.shape[0], chain.axes.shape[0]))
    pose_jacobian(chain, pose, phi, jac)
    return jac


@njit(allocates=True)
def regressor(chain: Chain, q: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """``W(q, ζ)`` ``(m, p)`` (allocates)."""
    pose = new_pose(chain)
    chain_pose(chain, q, pose)
    w = np.zeros((chain.task_axes.shape[0], chain.param_dirs.shape[0]))
    pose_regressor(chain, pose, zeta, w)
    return w
