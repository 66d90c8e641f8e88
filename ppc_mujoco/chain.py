"""Read a serial chain's kinematic structure from a compiled MJCF model (``kinematics: mjcf``).

The chain is the path of bodies from the world to the end-effector site's body; its
joints (hinge or slide, in the order MuJoCo applies them) must be exactly the scenario's
joints, in that order. At the reference configuration (``qpos0``) the joint anchors
``A_1 … A_n`` and the site ``S`` give the link offsets ``d_0 = A_1`` (the base),
``d_k = A_{k+1} − A_k`` and ``d_n = S − A_n``. Each ``d_k`` (k ≥ 1) is split along the axis
``ω_k`` of the joint it starts at and across it; each non-zero piece is a candidate
parameter, its length unknown and its direction known:

* ``L{k}``: the part of ``d_k`` across ``ω_k``; ``h{k}``: the part along ``ω_k``.

A candidate whose regressor column (projected on the task axes) vanishes for every
``q`` and ``ζ`` cannot affect ``J``: it only shifts ``x`` by a constant, like the base
position. It is reported as unidentifiable and kept at the model's value in ``f``
(which the controller never uses), never estimated. Two candidates whose columns are
linearly dependent cannot be told apart: that model is refused.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from .errors import ModelError
from .kinematics import SerialChain

__all__ = ["ChainExtraction", "extract_chain", "chain_joints"]

#: Offsets shorter than this are treated as absent [m].
LENGTH_TOL = 1e-9
#: Random configurations used to decide identifiability (deterministic seed).
N_SAMPLES = 24
#: A regressor column smaller than this (relative to the largest) counts as zero.
ZERO_TOL = 1e-9


@dataclass(frozen=True)
class ChainExtraction:
    """What ``extract_chain`` found.

    Attributes:
      kinematics: the ``SerialChain`` the controller uses (no parameter values in it).
      phi: ``(p,)`` the model's values of the estimated parameters [m].
      unidentifiable: names and values [m] of the pieces not estimated.
    """

    kinematics: SerialChain
    phi: np.ndarray
    unidentifiable: tuple[tuple[str, float], ...]


def _name(model, obj, i: int) -> str:
    return mujoco.mj_id2name(model, obj, i) or f"<unnamed {i}>"


def chain_joints(model: mujoco.MjModel, site_id: int) -> list[int]:
    """Joint ids from the world to the site's body, in the order MuJoCo applies them."""
    bodies = []
    b = int(model.site_bodyid[site_id])
    while b != 0:
        bodies.append(b)
        b = int(model.body_parentid[b])
    joints = []
    for b in reversed(bodies):
        adr, num = int(model.body_jntadr[b]), int(model.body_jntnum[b])
        joints += list(range(adr, adr + num)) if adr >= 0 else []
    return joints


def extract_chain(model: mujoco.MjModel, site_id: int, joint_ids, task_axes) -> ChainExtraction:
    """The ``SerialChain`` from the world to ``site_id`` through ``joint_ids`` (in q order),
    observed on ``task_axes``. Raises ``ModelError`` when the chain's joints are not
    exactly the controlled ones or two parameters cannot be told apart."""
    joint_ids = [int(j) for j in joint_ids]
    task_axes = np.asarray(task_axes, dtype=int)
    chain = chain_joints(model, site_id)
    site = _name(model, mujoco.mjtObj.mjOBJ_SITE, site_id)
    jn = lambda j: _name(model, mujoco.mjtObj.mjOBJ_JOINT, j)  # noqa: E731
    if chain != joint_ids:
        extra = [jn(j) for j in chain if j not in joint_ids]
        missing = [jn(j) for j in joint_ids if j not in chain]
        why = []
        if extra:
            why.append(f"uncontrolled joints on the chain: {', '.join(extra)}")
        if missing:
            why.append(f"joints not on the chain to site {site!r}: {', '.join(missing)}")
        if not why:
            why.append(f"the chain's order is {', '.join(jn(j) for j in chain)}")
        raise ModelError(f"kinematics mjcf needs the controlled joints to be the chain world -> {site!r}: " + "; ".join(why))
    hinge, slide = int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)
    for j in chain:
        if int(model.jnt_type[j]) not in (hinge, slide):
            raise ModelError(f"joint {jn(j)!r} is neither a hinge nor a slide")

    data = mujoco.MjData(model)  # qpos = qpos0: the reference configuration
    mujoco.mj_kinematics(model, data)
    n = len(chain)
    is_slide = np.array([int(model.jnt_type[j]) == slide for j in chain])
    axes = np.array([data.xaxis[j] for j in chain], dtype=float)
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    q_ref = np.array([model.qpos0[model.jnt_qposadr[j]] for j in chain], dtype=float)
    points = np.array([data.xanchor[j] for j in chain] + [data.site_xpos[site_id]], dtype=float)

    # Candidates: (name, unit direction, level, length).
    cands: list[tuple[str, np.ndarray, int, float]] = []
    consts: list[tuple[str, np.ndarray, int]] = []
    if np.linalg.norm(points[0]) > LENGTH_TOL:
        consts.append(("base", points[0], 0))
    for k in range(1, n + 1):
        d = points[k] - points[k - 1]
        w = axes[k - 1]
        along = float(d @ w)
        across = d - along * w
        if np.linalg.norm(across) > LENGTH_TOL:
            cands.append((f"L{k}", across / np.linalg.norm(across), k, float(np.linalg.norm(across))))
        if abs(along) > LENGTH_TOL:
            cands.append((f"h{k}", w * np.sign(along), k, abs(along)))

    empty = SerialChain(
        n_joints=n, n_task=len(task_axes), param_names=tuple(c[0] for c in cands), is_slide=is_slide, axes=axes,
        q_ref=q_ref, param_dirs=np.array([c[1] for c in cands]).reshape(-1, 3),
        param_levels=np.array([c[2] for c in cands], dtype=int), const_vecs=np.zeros((0, 3)),
        const_levels=np.zeros(0, dtype=int), task_axes=task_axes,
    )
    rng = np.random.default_rng(0)
    q = q_ref + np.where(is_slide, rng.uniform(-1, 1, (N_SAMPLES, n)), rng.uniform(-np.pi, np.pi, (N_SAMPLES, n)))
    zeta = rng.normal(size=(N_SAMPLES, n))
    cols = empty.regressor(q, zeta).reshape(-1, len(cands))  # (samples * m, candidates)
    scale = max(float(np.abs(cols).max()) if cols.size else 0.0, 1e-300)
    kept: list[int] = []
    unident: list[tuple[str, float]] = [(c[0], float(np.linalg.norm(c[1]))) for c in consts]
    for i, (name, direction, level, length) in enumerate(cands):
        if np.linalg.norm(cols[:, i]) <= ZERO_TOL * scale * np.sqrt(len(cols)):
            consts.append((name, direction * length, level))
            unident.append((name, length))
            continue
        trial = cols[:, kept + [i]]
        sv = np.linalg.svd(trial, compute_uv=False)
        if sv[-1] <= 1e-7 * sv[0]:
            others = ", ".join(cands[k][0] for k in kept)
            raise ModelError(
                f"offset {name} ({length:g} m) of the chain to {site!r} cannot be told apart from {others}: "
                "their regressor columns are linearly dependent"
            )
        kept.append(i)

    notes = tuple(
        f"{name} = {value:.6g} m: cannot affect J (constant shift of x), kept at the model's value, not estimated"
        for name, value in unident
    )
    kin = SerialChain(
        n_joints=n, n_task=len(task_axes), param_names=tuple(cands[i][0] for i in kept), is_slide=is_slide,
        axes=axes, q_ref=q_ref, param_dirs=np.array([cands[i][1] for i in kept]).reshape(-1, 3),
        param_levels=np.array([cands[i][2] for i in kept], dtype=int),
        const_vecs=np.array([c[1] for c in consts]).reshape(-1, 3),
        const_levels=np.array([c[2] for c in consts], dtype=int), task_axes=task_axes, unidentifiable=notes,
    )
    return ChainExtraction(kin, np.array([cands[i][3] for i in kept]), tuple(unident))
