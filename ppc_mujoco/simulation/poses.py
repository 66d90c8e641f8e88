"""Body and site poses at many joint configurations (for drawing the arm), compiled:
``mj_kinematics`` per configuration on one ``MjData``, the results copied out."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Optional

import mujoco
import numpy as np

from ..maths.jit import njit
from .natives import mj_kinematics

__all__ = ["PoseSampler"]


@njit
def _poses(model: Any, data: Any, qpos: Any, xpos: Any, xquat: Any, site_xpos: Any, qpos0: Any, qpos_adr: Any,
           q: np.ndarray, bodies: Any, site: int, out_pos: Any, out_quat: Any, out_site: Any) -> None:
    for r in range(q.shape[0]):
        for i in range(qpos0.shape[0]):
            qpos[i] = qpos0[i]
        for j in range(qpos_adr.shape[0]):
            qpos[qpos_adr[j]] = q[r, j]
        mj_kinematics(model, data)
        for k in range(bodies.shape[0]):
            for a in range(3):
                out_pos[r, k, a] = xpos[bodies[k], a]
            for a in range(4):
                out_quat[r, k, a] = xquat[bodies[k], a]
        for a in range(3):
            out_site[r, a] = site_xpos[site, a]


class PoseSampler:
    """Poses of ``bodies`` and of ``site`` of ``model`` at rows of joint angles (the joints at
    ``qpos_adr``; every other joint at ``qpos_start``, the run's start state, or else the
    model's ``qpos0``); owns its ``MjData``."""

    def __init__(self, model: mujoco.MjModel, qpos_adr: np.ndarray, bodies: Sequence[int] | np.ndarray, site: int,
                 qpos_start: Optional[np.ndarray] = None):
        self.model = model
        self.qpos_start = np.ascontiguousarray(model.qpos0 if qpos_start is None else qpos_start, dtype=float)
        self.data = mujoco.MjData(model)
        self.qpos_adr = np.ascontiguousarray(qpos_adr, dtype=np.int64)
        self.bodies = np.ascontiguousarray(bodies, dtype=np.int64)
        self.site = int(site)

    def __call__(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(R, n)`` joint angles -> positions ``(R, nb, 3)``, quaternions ``(R, nb, 4)`` (w, x, y, z)
        of the bodies and the site position ``(R, 3)``, as ``mj_kinematics`` gives them."""
        q = np.ascontiguousarray(q, dtype=float)
        rows = len(q)
        pos, quat, site = np.zeros((rows, len(self.bodies), 3)), np.zeros((rows, len(self.bodies), 4)), np.zeros((rows, 3))
        d = self.data
        _poses(self.model._address, d._address, d.qpos, d.xpos, d.xquat, d.site_xpos, self.qpos_start, self.qpos_adr, q,
               self.bodies, self.site, pos, quat, site)
        return pos, quat, site
