"""Kinematic models: forward map f(q; φ), Jacobian J(q; φ) and regressor W(q, ζ).

Every function is pure and vectorised over leading batch axes: ``q`` has shape
``(..., n)``, ``phi`` ``(..., p)``, and the results carry the same leading axes. The
same code therefore serves a single run, the ideal engine and batches of runs.

The defining identity (paper eq. 3, Property 1) is ``J(q; φ) ζ == W(q, ζ) φ`` for every
``ζ``; the estimated Jacobian is ``Ĵ(q) = J(q; φ̂)`` (eq. 8).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar, Optional

import numpy as np

from .errors import RegistryError

if TYPE_CHECKING:  # pragma: no cover
    from .model import Arm

__all__ = [
    "KinematicModel",
    "PlanarTwoLink",
    "SerialChain",
    "rotation_about",
    "get_kinematics",
    "kinematics_needs_model",
    "register_kinematics",
    "registered_kinematics",
]


class KinematicModel:
    """A linearly parameterised arm: the structure is known, the parameters φ are not.

    Attributes:
      n_joints: number of joint coordinates ``n``.
      n_task: number of task coordinates (``n`` for a non-redundant arm).
      param_names: names of the ``p`` parameters in φ, in order.
    """

    name: ClassVar[str]
    #: True when the structure is read from the scenario's compiled model
    #: (``from_arm(arm)``); False when it is fixed (``cls()``).
    needs_model: ClassVar[bool] = False
    n_joints: int
    n_task: int
    param_names: tuple[str, ...]

    @classmethod
    def from_arm(cls, arm: "Arm") -> "KinematicModel":
        """Build the model from a compiled arm (only when ``needs_model``)."""
        raise NotImplementedError

    @property
    def n_params(self) -> int:
        return len(self.param_names)

    def forward(self, q: np.ndarray, phi: np.ndarray) -> np.ndarray:
        """``x = f(q; φ)``: q ``(..., n)`` [rad], φ ``(..., p)`` [m] -> ``(..., n_task)`` [m]."""
        raise NotImplementedError

    def jacobian(self, q: np.ndarray, phi: np.ndarray) -> np.ndarray:
        """``J(q; φ) = ∂f/∂q``: ``(..., n_task, n)``."""
        raise NotImplementedError

    def regressor(self, q: np.ndarray, zeta: np.ndarray) -> np.ndarray:
        """``W(q, ζ)`` with ``J(q; φ) ζ = W(q, ζ) φ``: ζ ``(..., n)`` -> ``(..., n_task, p)``."""
        raise NotImplementedError


_REGISTRY: dict[str, type[KinematicModel]] = {}


def register_kinematics(cls: type[KinematicModel]) -> type[KinematicModel]:
    """Class decorator: make a kinematic model available by its ``name``."""
    _REGISTRY[cls.name] = cls
    return cls


def registered_kinematics() -> list[str]:
    return sorted(_REGISTRY)


def kinematics_needs_model(name: str) -> bool:
    """Whether the kinematics registered as ``name`` is built from the scenario's model."""
    return _kinematics_class(name).needs_model


def _kinematics_class(name: str) -> type[KinematicModel]:
    try:
        return _REGISTRY[name]
    except KeyError:
        raise RegistryError(
            f"unknown kinematics {name!r}; registered: {', '.join(registered_kinematics())}"
        ) from None


def get_kinematics(name: str, arm: Optional["Arm"] = None) -> KinematicModel:
    """Instantiate the kinematic model registered as ``name``; one that is read from the
    model (``needs_model``, e.g. ``mjcf``) is built from ``arm``."""
    cls = _kinematics_class(name)
    if cls.needs_model:
        if arm is None:
            raise RegistryError(f"kinematics {name!r} is built from the scenario's compiled model; pass the Arm")
        return cls.from_arm(arm)
    return cls()


@register_kinematics
@dataclass(frozen=True)
class PlanarTwoLink(KinematicModel):
    """The paper's planar two-link arm, eqs. 23-26, with φ = (L1, L2).

    ``x = (L1 c1 + L2 c12, L1 s1 + L2 s12)``, the shoulder at the origin, both joints
    turning about the plane's normal.
    """

    name: ClassVar[str] = "planar_two_link"
    n_joints: int = 2
    n_task: int = 2
    param_names: tuple[str, ...] = ("L1", "L2")

    def forward(self, q: np.ndarray, phi: np.ndarray) -> np.ndarray:
        """Eq. 23."""
        q = np.asarray(q, dtype=float)
        phi = np.asarray(phi, dtype=float)
        q1 = q[..., 0]
        q12 = q[..., 0] + q[..., 1]
        l1, l2 = phi[..., 0], phi[..., 1]
        return np.stack(
            [l1 * np.cos(q1) + l2 * np.cos(q12), l1 * np.sin(q1) + l2 * np.sin(q12)],
            axis=-1,
        )

    def jacobian(self, q: np.ndarray, phi: np.ndarray) -> np.ndarray:
        """Eq. 24."""
        q = np.asarray(q, dtype=float)
        phi = np.asarray(phi, dtype=float)
        q1 = q[..., 0]
        q12 = q[..., 0] + q[..., 1]
        l1, l2 = phi[..., 0], phi[..., 1]
        s1, c1, s12, c12 = np.sin(q1), np.cos(q1), np.sin(q12), np.cos(q12)
        row0 = np.stack([-l1 * s1 - l2 * s12, -l2 * s12], axis=-1)
        row1 = np.stack([l1 * c1 + l2 * c12, l2 * c12], axis=-1)
        return np.stack([row0, row1], axis=-2)  # (..., 2, 2)

    def regressor(self, q: np.ndarray, zeta: np.ndarray) -> np.ndarray:
        """Eq. 26: ``W(q, ζ) = [[-s1 ζ1, -s12 (ζ1+ζ2)], [c1 ζ1, c12 (ζ1+ζ2)]]``."""
        q = np.asarray(q, dtype=float)
        zeta = np.asarray(zeta, dtype=float)
        q1 = q[..., 0]
        q12 = q[..., 0] + q[..., 1]
        z1 = zeta[..., 0]
        z12 = zeta[..., 0] + zeta[..., 1]
        row0 = np.stack([-np.sin(q1) * z1, -np.sin(q12) * z12], axis=-1)
        row1 = np.stack([np.cos(q1) * z1, np.cos(q12) * z12], axis=-1)
        return np.stack([row0, row1], axis=-2)  # (..., 2, p=2)


def _skew(w: np.ndarray) -> np.ndarray:
    """``[w]×`` ``(..., 3, 3)`` of ``w`` ``(..., 3)``."""
    z = np.zeros(w.shape[:-1])
    return np.stack(
        [
            np.stack([z, -w[..., 2], w[..., 1]], axis=-1),
            np.stack([w[..., 2], z, -w[..., 0]], axis=-1),
            np.stack([-w[..., 1], w[..., 0], z], axis=-1),
        ],
        axis=-2,
    )


def rotation_about(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rodrigues: rotation by ``angle`` ``(...,)`` [rad] about the unit ``axis`` ``(..., 3)``;
    ``(..., 3, 3)``."""
    k = _skew(np.asarray(axis, dtype=float))
    return _rodrigues(k, k @ k, angle)


def _rodrigues(k: np.ndarray, k2: np.ndarray, angle) -> np.ndarray:
    angle = np.asarray(angle, dtype=float)[..., None, None]
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * k2


_C1, _C2 = [1, 2, 0], [2, 0, 1]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a × b`` over the last axis (broadcasting; faster than ``np.cross`` for small arrays)."""
    return a[..., _C1] * b[..., _C2] - a[..., _C2] * b[..., _C1]


@register_kinematics
@dataclass(frozen=True, eq=False)
class SerialChain(KinematicModel):
    """Any serial chain of hinge and slide joints ending in a site, read from its MJCF
    (``kinematics: mjcf``); build it with ``from_arm`` (see ``ppc_mujoco.chain``).

    Product of exponentials about the reference configuration ``q_ref`` (MuJoCo's
    ``qpos0``): with ``θ = q − q_ref``, ``R_j = Rot(ω_j, θ_j)`` (identity for a slide) and
    ``Rc_k = R_1 ⋯ R_k``, the site is

        x = P ( Σ_p φ_p Rc_{k_p} d̂_p  +  Σ_c Rc_{k_c} c_c  +  Σ_{slide i} θ_i Rc_{i−1} ω_i )

    with ``P`` the task-axis selection. The unknown parameters ``φ_p`` are the lengths of
    the link offsets along directions ``d̂_p`` known from the model (the adaptive-Jacobian
    assumption); ``c_c`` are offsets that cannot enter ``J`` (the base position, offsets
    along the axes that turn them), kept at the model's values and listed in
    ``unidentifiable``. The velocity of a term is ``Ω_k × (Rc_k d)`` with the link's
    angular velocity ``Ω_k = Σ_{hinge j ≤ k} ζ_j a_j``, ``a_j = Rc_{j−1} ω_j``, so
    ``W(q, ζ)[:, p] = P (Ω_{k_p}(ζ) × Rc_{k_p} d̂_p)`` and ``J(q; φ) − J(q; φ') = W(q, ·)(φ − φ')``;
    for a chain of hinges ``J(q; φ) ζ = W(q, ζ) φ`` exactly (eq. 3).

    Attributes:
      is_slide: ``(n,)`` joint kinds.
      axes: ``(n, 3)`` unit joint axes at ``q_ref`` (world frame).
      q_ref: ``(n,)`` reference joint positions [rad or m].
      param_dirs, param_levels: ``(p, 3)`` unit directions, ``(p,)`` joints that turn each.
      const_vecs, const_levels: ``(c, 3)`` [m] fixed offsets, ``(c,)``.
      task_axes: ``(m,)`` site coordinates that form x.
      unidentifiable: one sentence per offset not estimated.
    """

    name: ClassVar[str] = "mjcf"
    needs_model: ClassVar[bool] = True
    n_joints: int
    n_task: int
    param_names: tuple[str, ...]
    is_slide: np.ndarray
    axes: np.ndarray
    q_ref: np.ndarray
    param_dirs: np.ndarray
    param_levels: np.ndarray
    const_vecs: np.ndarray
    const_levels: np.ndarray
    task_axes: np.ndarray
    unidentifiable: tuple[str, ...] = ()

    def __post_init__(self):
        k = _skew(np.asarray(self.axes, dtype=float))
        object.__setattr__(self, "_k", k)
        object.__setattr__(self, "_k2", k @ k)

    @classmethod
    def from_arm(cls, arm: "Arm") -> "SerialChain":
        from .chain import extract_chain

        return extract_chain(arm.model, arm.site_id, arm.joint_ids, arm.task_axes).kinematics

    # -- pieces, all (..., ·) over the batch axes of q ------------------------------
    def _frames(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``Rc (..., n+1, 3, 3)``, ``a (..., n, 3)`` world joint axes, ``θ (..., n)``."""
        theta = np.asarray(q, dtype=float) - self.q_ref
        rot = _rodrigues(self._k, self._k2, np.where(self.is_slide, 0.0, theta))  # (..., n, 3, 3)
        rc = [np.zeros(theta.shape[:-1] + (3, 3)) + np.eye(3)]
        for j in range(self.n_joints):
            rc.append(rc[-1] @ rot[..., j, :, :])
        rc = np.stack(rc, axis=-3)
        a = np.einsum("...jab,jb->...ja", rc[..., :-1, :, :], self.axes)
        a = np.where(self.is_slide[:, None], 0.0, a)
        return rc, a, theta

    def _terms(self, rc: np.ndarray, vecs: np.ndarray, levels: np.ndarray) -> np.ndarray:
        """``Rc_{k_t} v_t``: ``(..., T, 3)``."""
        return np.einsum("...tab,tb->...ta", rc[..., levels, :, :], vecs)

    def _turned(self, a: np.ndarray, v: np.ndarray, levels: np.ndarray) -> np.ndarray:
        """``[j < k_t] a_j × v_t``: ``(..., n, T, 3)``, the velocity of term t per unit ζ_j."""
        mask = np.arange(self.n_joints)[:, None] < levels[None, :]
        return _cross(a[..., :, None, :], v[..., None, :, :]) * mask[..., None]

    def _slides(self, rc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Slide directions ``Rc_{i−1} ω_i`` ``(..., s, 3)`` and their joint indices ``(s,)``."""
        idx = np.flatnonzero(self.is_slide)
        return self._terms(rc, self.axes[idx], idx), idx

    # -- the model ---------------------------------------------------------------
    def forward(self, q: np.ndarray, phi: np.ndarray) -> np.ndarray:
        rc, a, theta = self._frames(q)
        phi = np.asarray(phi, dtype=float)
        x = np.einsum("...p,...pa->...a", phi, self._terms(rc, self.param_dirs, self.param_levels))
        x = x + self._terms(rc, self.const_vecs, self.const_levels).sum(axis=-2)
        sv, idx = self._slides(rc)
        x = x + np.einsum("...s,...sa->...a", theta[..., idx], sv)
        return x[..., self.task_axes]

    def jacobian(self, q: np.ndarray, phi: np.ndarray) -> np.ndarray:
        rc, a, theta = self._frames(q)
        phi = np.asarray(phi, dtype=float)
        vp = self._terms(rc, self.param_dirs, self.param_levels)
        j = np.einsum("...p,...jpa->...aj", phi, self._turned(a, vp, self.param_levels))
        vc = self._terms(rc, self.const_vecs, self.const_levels)
        j = j + self._turned(a, vc, self.const_levels).sum(axis=-2).swapaxes(-1, -2)
        sv, idx = self._slides(rc)
        if idx.size:
            j = j + np.einsum("...s,...jsa->...aj", theta[..., idx], self._turned(a, sv, idx))
            j[..., :, idx] += sv.swapaxes(-1, -2)
        return j[..., self.task_axes, :]

    def regressor(self, q: np.ndarray, zeta: np.ndarray) -> np.ndarray:
        rc, a, _ = self._frames(q)
        zeta = np.asarray(zeta, dtype=float)
        vp = self._terms(rc, self.param_dirs, self.param_levels)
        w = np.einsum("...j,...jpa->...ap", zeta, self._turned(a, vp, self.param_levels))
        return w[..., self.task_axes, :]
