"""Equality constraints that act on the controlled chain: a weld or connect to a body the
controlled joints move (often to a mocap body, which a viewer or a teleoperation script
drags), a joint coupling or a tendon constraint on a controlled joint. Each moves the end
effector behind the controller's back, so ``load_arm`` refuses the model in one line
naming them, unless ``physics: {disable_equalities: true}`` turns them off (each one
logged among the run's notes). Constraints elsewhere in the model (a gripper's finger
coupling, an object's weld) are left alone.
"""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = ["moved_bodies", "chain_equalities", "describe_equality"]

_KIND = {int(mujoco.mjtEq.mjEQ_CONNECT): "connect", int(mujoco.mjtEq.mjEQ_WELD): "weld",
         int(mujoco.mjtEq.mjEQ_JOINT): "joint coupling", int(mujoco.mjtEq.mjEQ_TENDON): "tendon constraint"}


def moved_bodies(model: mujoco.MjModel, joint_ids) -> np.ndarray:
    """``(nbody,)`` True for each body that one of ``joint_ids`` moves (its own or an ancestor's joint)."""
    controlled = {int(j) for j in joint_ids}
    moved = np.zeros(model.nbody, dtype=bool)
    for b in range(1, model.nbody):  # parents come before their children
        adr, num = int(model.body_jntadr[b]), int(model.body_jntnum[b])
        own = adr >= 0 and any(j in controlled for j in range(adr, adr + num))
        moved[b] = own or moved[int(model.body_parentid[b])]
    return moved


def _name(model: mujoco.MjModel, obj: mujoco.mjtObj, i: int) -> str:
    return mujoco.mj_id2name(model, obj, i) or f"#{i}"


def _eq_bodies(model: mujoco.MjModel, e: int) -> list[int]:
    """The two bodies of a connect or weld (its objects may be bodies or sites)."""
    ids = [int(model.eq_obj1id[e]), int(model.eq_obj2id[e])]
    if int(model.eq_objtype[e]) == int(mujoco.mjtObj.mjOBJ_SITE):
        return [int(model.site_bodyid[i]) for i in ids]
    return ids


def _tendon_joints_and_bodies(model: mujoco.MjModel, t: int) -> tuple[set[int], set[int]]:
    joints, bodies = set(), set()
    for w in range(int(model.tendon_adr[t]), int(model.tendon_adr[t] + model.tendon_num[t])):
        kind, obj = int(model.wrap_type[w]), int(model.wrap_objid[w])
        if kind == int(mujoco.mjtWrap.mjWRAP_JOINT):
            joints.add(obj)
        elif kind == int(mujoco.mjtWrap.mjWRAP_SITE):
            bodies.add(int(model.site_bodyid[obj]))
        elif kind in (int(mujoco.mjtWrap.mjWRAP_SPHERE), int(mujoco.mjtWrap.mjWRAP_CYLINDER)):
            bodies.add(int(model.geom_bodyid[obj]))
    return joints, bodies


def describe_equality(model: mujoco.MjModel, e: int) -> str:
    """``weld 'grasp' (body 'hand' to mocap body 'target')``."""
    kind = _KIND.get(int(model.eq_type[e]), mujoco.mjtEq(int(model.eq_type[e])).name.removeprefix("mjEQ_").lower())
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_EQUALITY, e)
    label = f"{kind} {name!r}" if name else f"{kind} #{e}"
    t = int(model.eq_type[e])
    if t in (int(mujoco.mjtEq.mjEQ_CONNECT), int(mujoco.mjtEq.mjEQ_WELD)):
        def body(b: int) -> str:
            if b == 0:
                return "the world"
            mocap = "mocap body" if int(model.body_mocapid[b]) >= 0 else "body"
            return f"{mocap} {_name(model, mujoco.mjtObj.mjOBJ_BODY, b)!r}"
        a, b = _eq_bodies(model, e)
        return f"{label} ({body(a)} to {body(b)})"
    if t == int(mujoco.mjtEq.mjEQ_JOINT):
        j1, j2 = int(model.eq_obj1id[e]), int(model.eq_obj2id[e])
        other = f" to joint {_name(model, mujoco.mjtObj.mjOBJ_JOINT, j2)!r}" if j2 >= 0 else " (fixed)"
        return f"{label} (joint {_name(model, mujoco.mjtObj.mjOBJ_JOINT, j1)!r}{other})"
    if t == int(mujoco.mjtEq.mjEQ_TENDON):
        return f"{label} (tendon {_name(model, mujoco.mjtObj.mjOBJ_TENDON, int(model.eq_obj1id[e]))!r})"
    return label


def chain_equalities(model: mujoco.MjModel, joint_ids) -> list[int]:
    """Ids of the active equality constraints of ``model`` that act on the chain that
    ``joint_ids`` move (see the module)."""
    moved = moved_bodies(model, joint_ids)
    controlled = {int(j) for j in joint_ids}
    out = []
    for e in range(model.neq):
        if not model.eq_active0[e]:
            continue
        t = int(model.eq_type[e])
        if t in (int(mujoco.mjtEq.mjEQ_CONNECT), int(mujoco.mjtEq.mjEQ_WELD)):
            hit = any(moved[b] for b in _eq_bodies(model, e) if b >= 0)
        elif t == int(mujoco.mjtEq.mjEQ_JOINT):
            hit = bool({int(model.eq_obj1id[e]), int(model.eq_obj2id[e])} & controlled)
        elif t == int(mujoco.mjtEq.mjEQ_TENDON):
            hit = False
            for tid in (int(model.eq_obj1id[e]), int(model.eq_obj2id[e])):
                if tid >= 0:
                    joints, bodies = _tendon_joints_and_bodies(model, tid)
                    hit = hit or bool(joints & controlled) or any(moved[b] for b in bodies)
        else:
            hit = False
        if hit:
            out.append(e)
    return out
