"""The kinematic structure the controller's estimate enters, built from the compiled model:
``kinematics: mjcf`` reads the serial chain from the MJCF; ``planar_two_link`` is the paper's
arm (eqs. 23–26), whose true link lengths are read from the model. Either way the result is a
``maths.kinematics.Chain`` and the model's values of the parameters (for V and the report,
never for control).

``mjcf``:

The chain is the path of bodies from the world to the end-effector site's body; its
joints (hinge or slide, in the order MuJoCo applies them) must be exactly the scenario's
joints, in that order. At the reference configuration (``qpos0``) the joint anchors
``A_1 … A_n`` and the site ``S`` give the link offsets ``d_0 = A_1`` (the base),
``d_k = A_{k+1} − A_k`` and ``d_n = S − A_n``. Each ``d_k`` (k ≥ 1) is split along the axis
``ω_k`` of the joint it starts at and across it; each non-zero piece is a candidate
parameter, its length unknown and its direction known:

* ``L{k}``: the part of ``d_k`` across ``ω_k``; ``h{k}``: the part along ``ω_k``.

The parameters are ordered by k, ``L{k}`` before ``h{k}``. A candidate whose regressor
column (projected on the task axes) vanishes for every ``q`` and ``ζ`` cannot affect ``J``:
it only shifts ``x`` by a constant, like the base position. It is reported as
unidentifiable and kept at the model's value in ``f`` (which the controller never uses),
never estimated. A candidate whose column is a multiple ``c`` of an earlier parameter's
(the same world direction for every ``q``: e.g. ``h3`` along a joint axis that is parallel to
``L2``) cannot be told apart from it: only ``φ_k + c φ_i`` enters ``J``, so that sum is
estimated as one parameter named ``L2+h3`` (``L2-h3`` for ``c = −1``, ``L2+0.5*h3`` otherwise),
in the place of the first. In general a dependent column is a combination
``Σ β_k col_k`` of the columns kept before it (the base parameters of robot calibration,
found in the order above): each ``φ_k`` with ``β_k ≠ 0`` becomes ``φ_k + β_k φ_i``, named
e.g. ``L3+h4-0.5*h5`` and estimated as one parameter. A chain whose Jacobian cannot reach
every task axis (rank below the task dimension at every sampled pose) is refused.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..errors import ModelError
from ..maths.kinematics import Chain, forward, jacobian, make_chain, planar_two_link, regressor
from .model import Arm

__all__ = ["TaskAxisError", "ChainExtraction", "extract_chain", "chain_joints", "arm_kinematics", "planar_lengths"]

#: Offsets shorter than this are treated as absent [m].
LENGTH_TOL = 1e-9
#: Random configurations used to decide identifiability (deterministic seed).
N_SAMPLES = 24
#: A regressor column smaller than this (relative to the largest) counts as zero.
ZERO_TOL = 1e-9


class TaskAxisError(ModelError):
    """The joints cannot move the end effector along a task axis (the scenario's ``task_axes``)."""


@dataclass(frozen=True)
class ChainExtraction:
    """What ``extract_chain`` found.

    Attributes:
      chain: the ``Chain`` the controller uses (no parameter values in it).
      param_names: ``(p,)`` names of the estimated parameters (``L{k}`` before ``h{k}``, by k).
      phi: ``(p,)`` the model's values of the estimated parameters [m].
      unidentifiable: names and values [m] of the pieces not estimated.
      merged: names of the parameters that are sums of offsets that cannot be told apart.
    """

    chain: Chain
    param_names: tuple[str, ...]
    phi: np.ndarray
    unidentifiable: tuple[tuple[str, float], ...]
    merged: tuple[str, ...] = ()

    @property
    def merged_notes(self) -> tuple[str, ...]:
        """One sentence per parameter that is a sum of offsets."""
        return tuple(f"{name}: these offsets enter J only through their "
                     f"{'combination' if '*' in name else 'sum'}, estimated as one parameter" for name in self.merged)

    @property
    def notes(self) -> tuple[str, ...]:
        """One sentence per offset not estimated."""
        return tuple(
            f"{name} = {value:.6g} m: cannot affect J (constant shift of x), kept at the model's value, not estimated"
            for name, value in self.unidentifiable
        )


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


def extract_chain(model: mujoco.MjModel, site_id: int, joint_ids, task_axes, label: str = "") -> ChainExtraction:
    """The ``Chain`` from the world to ``site_id`` through ``joint_ids`` (in q order),
    observed on ``task_axes``. Raises ``ModelError`` when the chain's joints are not
    exactly the controlled ones or two parameters cannot be told apart; ``label`` names the
    end effector in messages (the scenario's, e.g. ``body 'hand'``; default: the site)."""
    joint_ids = [int(j) for j in joint_ids]
    task_axes = np.asarray(task_axes, dtype=int)
    on_chain = chain_joints(model, site_id)
    site = label or f"site {_name(model, mujoco.mjtObj.mjOBJ_SITE, site_id)!r}"
    jn = lambda j: _name(model, mujoco.mjtObj.mjOBJ_JOINT, j)  # noqa: E731
    if on_chain != joint_ids:
        extra = [jn(j) for j in on_chain if j not in joint_ids]
        missing = [jn(j) for j in joint_ids if j not in on_chain]
        why = []
        if extra:
            why.append(f"uncontrolled joints on the chain: {', '.join(extra)}")
        if missing:
            why.append(f"joints not on the chain to {site}: {', '.join(missing)}")
        if not why:
            why.append(f"the chain's order is {', '.join(jn(j) for j in on_chain)}")
        raise ModelError(f"kinematics mjcf needs the controlled joints to be the chain world -> {site}: " + "; ".join(why))
    hinge, slide = int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)
    for j in on_chain:
        if int(model.jnt_type[j]) not in (hinge, slide):
            raise ModelError(f"joint {jn(j)!r} is neither a hinge nor a slide")

    data = mujoco.MjData(model)  # qpos = qpos0: the reference configuration
    mujoco.mj_kinematics(model, data)
    n = len(on_chain)
    is_slide = np.array([int(model.jnt_type[j]) == slide for j in on_chain])
    axes = np.array([data.xaxis[j] for j in on_chain], dtype=float)
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    q_ref = np.array([model.qpos0[model.jnt_qposadr[j]] for j in on_chain], dtype=float)
    points = np.array([data.xanchor[j] for j in on_chain] + [data.site_xpos[site_id]], dtype=float)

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

    def chain_of(kept: list[int], consts) -> Chain:
        return make_chain(is_slide, axes, q_ref, np.array([cands[i][1] for i in kept]).reshape(-1, 3),
                          [cands[i][2] for i in kept], np.array([c[1] for c in consts]).reshape(-1, 3),
                          [c[2] for c in consts], task_axes)

    every = chain_of(list(range(len(cands))), [])
    rng = np.random.default_rng(0)
    q = q_ref + np.where(is_slide, rng.uniform(-1, 1, (N_SAMPLES, n)), rng.uniform(-np.pi, np.pi, (N_SAMPLES, n)))
    _reaches_every_axis(every, q, np.array([c[3] for c in cands]), task_axes, site)
    zeta = rng.normal(size=(N_SAMPLES, n))
    cols = np.concatenate([regressor(every, q[i], zeta[i]) for i in range(N_SAMPLES)])  # (samples * m, candidates)
    scale = max(float(np.abs(cols).max()) if cols.size else 0.0, 1e-300)
    kept: list[int] = []
    unident: list[tuple[str, float]] = [(c[0], float(np.linalg.norm(c[1]))) for c in consts]
    names = [c[0] for c in cands]
    values = [c[3] for c in cands]
    merged: set[int] = set()
    for i, (name, direction, level, length) in enumerate(cands):
        col = cols[:, i]
        if np.linalg.norm(col) <= ZERO_TOL * scale * np.sqrt(len(cols)):
            consts.append((name, direction * length, level))
            unident.append((name, length))
            continue
        trial = cols[:, kept + [i]]
        sv = np.linalg.svd(trial, compute_uv=False)
        if sv[-1] > 1e-7 * sv[0]:
            kept.append(i)
            continue
        # dependent: col = sum_k beta_k col_k over the kept ones, so J sees phi_k + beta_k phi_i (a base parameter set)
        beta = np.linalg.lstsq(cols[:, kept], col, rcond=None)[0]
        if np.linalg.norm(cols[:, kept] @ beta - col) > 1e-7 * np.linalg.norm(col):
            raise ModelError(f"offset {name} ({length:g} m) of the chain to {site}: its regressor column is neither "
                             "independent of the others' nor a combination of them (numerically ill-conditioned chain)")
        for k, c in zip(list(kept), beta):
            if abs(c) <= 1e-9:
                continue
            c = float(round(c)) if abs(c - round(c)) < 1e-9 else float(c)
            names[k] += (f"+{name}" if c == 1 else f"-{name}" if c == -1 else f"{c:+.6g}*{name}")
            values[k] += c * length
            merged.add(k)
    phi = np.array([values[i] for i in kept])
    # a combination leaves J exact but may shift f by a constant: put it in f's base, so that f stays the site's position
    rest = np.zeros(3)
    rest[task_axes] = points[-1][task_axes] - forward(chain_of(kept, consts), q_ref, phi)
    if np.linalg.norm(rest) > LENGTH_TOL:
        consts.append(("rest", rest, 0))
    return ChainExtraction(chain_of(kept, consts), tuple(names[i] for i in kept), phi,
                           tuple(unident), tuple(names[i] for i in kept if i in merged))


AXIS_NAMES = "xyz"


def _reaches_every_axis(chain: Chain, q: np.ndarray, lengths: np.ndarray, task_axes: np.ndarray, site: str) -> None:
    """``ModelError`` naming the task direction no joint can move the site along (``J`` of
    rank below the task dimension at every sampled pose ``q``)."""
    m = len(task_axes)
    jac = [jacobian(chain, qi, lengths) for qi in q] if len(lengths) else [np.zeros((m, len(q[0])))]
    scale = max(max(float(np.abs(j).max()) for j in jac), 1e-300)
    gram = sum(j @ j.T for j in jac) / scale**2
    w, v = np.linalg.eigh(gram)
    if w[0] > 1e-9 * max(float(w[-1]), 1e-300) and w[-1] > 0:
        return
    d = v[:, 0]
    axis = int(np.argmax(np.abs(d)))
    names = [AXIS_NAMES[a] for a in task_axes]
    where = (f"task axis {names[axis]}" if abs(d[axis]) > 0.999 else
             "the task direction (" + ", ".join(f"{c:+.3g} {a}" for c, a in zip(d, names)) + ")")
    raise TaskAxisError(f"the joints cannot move {site} along {where} at any pose (J has rank "
                     f"{int(np.sum(w > 1e-9 * max(float(w[-1]), 1e-300)))} < {m} task axes): leave it out of task_axes")


def planar_lengths(arm: Arm) -> np.ndarray:
    """The true ``(L1, L2)`` of a planar two-link arm: the distance from each joint's anchor
    to the next anchor (the last to the site) in the task plane, at the model's ``qpos0``."""
    data = arm.scratch()
    data.qpos[:] = arm.model.qpos0
    mujoco.mj_kinematics(arm.model, data)
    points = np.array([data.xanchor[j] for j in arm.joint_ids] + [data.site_xpos[arm.site_id]])[:, arm.task_axes]
    return np.linalg.norm(np.diff(points, axis=0), axis=1)


def arm_kinematics(name: str, arm: Arm, q0: np.ndarray) -> ChainExtraction:
    """The structure named by ``controller.kinematics`` for ``arm``. For ``planar_two_link``
    the model must have that structure: its site at ``q0`` must be ``f(q0; φ_true)``
    (``ModelError`` otherwise)."""
    if name == "mjcf":  # read once per arm
        found = arm.__dict__.get("_mjcf_chain")
        if found is None:
            found = arm.__dict__["_mjcf_chain"] = extract_chain(arm.model, arm.site_id, arm.joint_ids, arm.task_axes,
                                                                arm.end_effector)
        return found
    if name != "planar_two_link":
        raise ModelError(f"unknown kinematics {name!r} (known: planar_two_link, mjcf)")
    if len(arm.joint_ids) != 2 or len(arm.task_axes) != 2:
        raise ModelError(f"planar_two_link needs 2 joints and 2 task axes, got {len(arm.joint_ids)} and {len(arm.task_axes)}")
    chain = planar_two_link()
    phi = planar_lengths(arm)
    x0, f0 = arm.x0(q0), forward(chain, np.asarray(q0, dtype=float), phi)
    if np.max(np.abs(f0 - x0)) > 1e-6:
        raise ModelError(
            f"the site of {arm.path.name} at q0 is {x0.tolist()} but planar_two_link with the model's lengths "
            f"{phi.tolist()} gives {f0.tolist()}: the model does not have this kinematic structure "
            "(base at the origin, joints about the task plane's normal)"
        )
    return ChainExtraction(chain, ("L1", "L2"), phi, ())
