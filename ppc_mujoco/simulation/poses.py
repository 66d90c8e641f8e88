"""Body and site poses at many joint configurations (for drawing the arm), compiled:
``mj_kinematics`` per configuration on one ``MjData``, the results copied out, each body's in
the world frame or in another body's (its parent's, for ROS 2's ``/tf``)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Optional

import mujoco
import numpy as np

from ..maths.jit import njit
from .natives import mj_kinematics

__all__ = ["PoseSampler"]


@njit(inline=True)
def _in_frame(xpos: Any, xquat: Any, b: int, f: int, r: int, k: int, out_pos: Any, out_quat: Any) -> None:
    """Body ``b``'s pose in body ``f``'s frame into ``out_pos[r, k]``, ``out_quat[r, k]`` (w x y z):
    with ``p`` = ``f``'s quaternion conjugated, ``p ⊗ (xpos_b − xpos_f) ⊗ p*`` (as ``v + w t + u × t``,
    ``t = 2 u × v``) and ``p ⊗ xquat_b``, the operations in the order NumPy's vectorised form
    of the same formulas makes them (the same bits)."""
    w, ux, uy, uz = xquat[f, 0], -xquat[f, 1], -xquat[f, 2], -xquat[f, 3]
    vx, vy, vz = xpos[b, 0] - xpos[f, 0], xpos[b, 1] - xpos[f, 1], xpos[b, 2] - xpos[f, 2]
    tx, ty, tz = 2.0 * (uy * vz - uz * vy), 2.0 * (uz * vx - ux * vz), 2.0 * (ux * vy - uy * vx)
    out_pos[r, k, 0] = vx + w * tx + (uy * tz - uz * ty)
    out_pos[r, k, 1] = vy + w * ty + (uz * tx - ux * tz)
    out_pos[r, k, 2] = vz + w * tz + (ux * ty - uy * tx)
    bw, bx, by, bz = xquat[b, 0], xquat[b, 1], xquat[b, 2], xquat[b, 3]
    out_quat[r, k, 0] = w * bw - ux * bx - uy * by - uz * bz
    out_quat[r, k, 1] = w * bx + ux * bw + uy * bz - uz * by
    out_quat[r, k, 2] = w * by - ux * bz + uy * bw + uz * bx
    out_quat[r, k, 3] = w * bz + ux * by - uy * bx + uz * bw


@njit
def _poses(model: Any, data: Any, qpos: Any, xpos: Any, xquat: Any, site_xpos: Any, qpos0: Any, qpos_adr: Any,
           q: np.ndarray, bodies: Any, frames: Any, site: int, out_pos: Any, out_quat: Any, out_site: Any) -> None:
    for r in range(q.shape[0]):
        for i in range(qpos0.shape[0]):
            qpos[i] = qpos0[i]
        for j in range(qpos_adr.shape[0]):
            qpos[qpos_adr[j]] = q[r, j]
        mj_kinematics(model, data)
        for k in range(bodies.shape[0]):
            if frames[k] >= 0:
                _in_frame(xpos, xquat, bodies[k], frames[k], r, k, out_pos, out_quat)
                continue
            for a in range(3):
                out_pos[r, k, a] = xpos[bodies[k], a]
            for a in range(4):
                out_quat[r, k, a] = xquat[bodies[k], a]
        for a in range(3):
            out_site[r, a] = site_xpos[site, a]


class PoseSampler:
    """Poses of ``bodies`` and of ``site`` of ``model`` at rows of joint angles (the joints at
    ``qpos_adr``; every other joint at ``qpos_start``, the run's start state, or else the
    model's ``qpos0``; the mocap bodies at ``mocap_start``, ``(mocap_pos, mocap_quat)`` of the
    start state, or else the model's); owns its ``MjData``. A body's pose is in the world frame, or
    with ``frames`` (a body id per body, ``-1`` for the world) in that body's frame."""

    def __init__(self, model: mujoco.MjModel, qpos_adr: np.ndarray, bodies: Sequence[int] | np.ndarray, site: int,
                 qpos_start: Optional[np.ndarray] = None, frames: Optional[Sequence[int] | np.ndarray] = None,
                 mocap_start: Optional[tuple[np.ndarray, np.ndarray]] = None):
        self.model = model
        self.qpos_start = np.ascontiguousarray(model.qpos0 if qpos_start is None else qpos_start, dtype=float)
        self.data = mujoco.MjData(model)
        if mocap_start is not None:  # the mocap bodies where the start state has them (a keyframe's mpos, mquat)
            self.data.mocap_pos[:], self.data.mocap_quat[:] = mocap_start
        self.qpos_adr = np.ascontiguousarray(qpos_adr, dtype=np.int64)
        self.bodies = np.ascontiguousarray(bodies, dtype=np.int64)
        self.frames = np.full(len(self.bodies), -1, np.int64) if frames is None else np.ascontiguousarray(frames, np.int64)
        self.site = int(site)
        # the compiled sampler indexes MuJoCo's arrays by these without bounds checks
        if self.qpos_start.shape != (model.nq,):
            raise ValueError(f"PoseSampler: qpos_start has shape {self.qpos_start.shape}, the model's qpos ({model.nq},)")
        for name, ids, low, high in (("qpos_adr", self.qpos_adr, 0, model.nq), ("bodies", self.bodies, 0, model.nbody),
                                     ("frames", self.frames, -1, model.nbody)):
            if ids.ndim != 1 or (ids.size and (ids.min() < low or ids.max() >= high)):
                raise ValueError(f"PoseSampler: {name} must be ids in [{low}, {high}), got {ids.tolist()}")
        if len(self.frames) != len(self.bodies):
            raise ValueError(f"PoseSampler: {len(self.frames)} frames for {len(self.bodies)} bodies (one frame a body)")
        if not 0 <= self.site < model.nsite:
            raise ValueError(f"PoseSampler: site {self.site} is not a site id of the model ({model.nsite} sites)")

    def __call__(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(R, n)`` joint angles -> positions ``(R, nb, 3)``, quaternions ``(R, nb, 4)`` (w, x, y, z)
        of the bodies (in their ``frames``) and the site position ``(R, 3)``, from ``mj_kinematics``."""
        q = np.ascontiguousarray(q, dtype=float)
        if q.ndim != 2 or q.shape[1] != len(self.qpos_adr):
            raise ValueError(f"PoseSampler: joint angles of shape {q.shape}, expected (rows, {len(self.qpos_adr)})")
        rows = len(q)
        pos, quat, site = np.zeros((rows, len(self.bodies), 3)), np.zeros((rows, len(self.bodies), 4)), np.zeros((rows, 3))
        d = self.data
        _poses(self.model._address, d._address, d.qpos, d.xpos, d.xquat, d.site_xpos, self.qpos_start, self.qpos_adr, q,
               self.bodies, self.frames, self.site, pos, quat, site)
        return pos, quat, site
