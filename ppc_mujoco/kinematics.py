"""Kinematic models: forward map f(q; φ), Jacobian J(q; φ) and regressor W(q, ζ).

Every function is pure and vectorised over leading batch axes: ``q`` has shape
``(..., n)``, ``phi`` ``(..., p)``, and the results carry the same leading axes. The
same code therefore serves a single run, the ideal engine and batches of runs.

The defining identity (paper eq. 3, Property 1) is ``J(q; φ) ζ == W(q, ζ) φ`` for every
``ζ``; the estimated Jacobian is ``Ĵ(q) = J(q; φ̂)`` (eq. 8).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, ClassVar

import numpy as np

from .errors import RegistryError

__all__ = [
    "KinematicModel",
    "PlanarTwoLink",
    "get_kinematics",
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
    n_joints: int
    n_task: int
    param_names: tuple[str, ...]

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


_REGISTRY: dict[str, Callable[[], KinematicModel]] = {}


def register_kinematics(cls: type[KinematicModel]) -> type[KinematicModel]:
    """Class decorator: make a kinematic model available by its ``name``."""
    _REGISTRY[cls.name] = cls
    return cls


def registered_kinematics() -> list[str]:
    return sorted(_REGISTRY)


def get_kinematics(name: str) -> KinematicModel:
    """Instantiate the kinematic model registered as ``name``."""
    try:
        return _REGISTRY[name]()
    except KeyError:
        raise RegistryError(
            f"unknown kinematics {name!r}; registered: {', '.join(registered_kinematics())}"
        ) from None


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
