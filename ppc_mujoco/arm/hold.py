"""Joints held where the run starts (the scenario's ``hold:``): removed from the compiled
copy through ``MjSpec``, so that their bodies are welded to their parents at the pose of the
start state (the keyframe's, or the reference pose).

A held joint's body must have no other joint (all of a body's joints are held or none). What
referred to a held joint goes with it: its actuators (the joint transmission) and sensors are
deleted, the keyframes lose its positions and velocities (and the deleted actuators' controls
and activations); a tendon or an equality constraint on it is refused (holding would change
what it means).
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..errors import ModelError

__all__ = ["hold_joints", "holdable", "QPOS_SIZE", "DOF_SIZE"]

#: Position and velocity sizes by joint type (free, ball, slide, hinge).
QPOS_SIZE = {int(mujoco.mjtJoint.mjJNT_FREE): 7, int(mujoco.mjtJoint.mjJNT_BALL): 4,
             int(mujoco.mjtJoint.mjJNT_SLIDE): 1, int(mujoco.mjtJoint.mjJNT_HINGE): 1}
DOF_SIZE = {int(mujoco.mjtJoint.mjJNT_FREE): 6, int(mujoco.mjtJoint.mjJNT_BALL): 3,
            int(mujoco.mjtJoint.mjJNT_SLIDE): 1, int(mujoco.mjtJoint.mjJNT_HINGE): 1}


def _joint(model, j: int) -> str:
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j)
    return repr(name) if name else f"joint #{j}"


def holdable(base: mujoco.MjModel, candidates: list[int]) -> tuple[list[int], list[str]]:
    """Of ``candidates`` (``hold: all``), the joints that can be held, and one sentence per
    joint left free: a joint in a tendon or a joint equality (a tendon-driven or coupled
    gripper) cannot be held, nor can the other joints of its body."""
    why: dict[int, str] = {}
    for t in range(base.ntendon):
        for w in range(int(base.tendon_adr[t]), int(base.tendon_adr[t] + base.tendon_num[t])):
            if int(base.wrap_type[w]) == int(mujoco.mjtWrap.mjWRAP_JOINT):
                name = mujoco.mj_id2name(base, mujoco.mjtObj.mjOBJ_TENDON, t)
                why.setdefault(int(base.wrap_objid[w]), f"in tendon {name!r}" if name else f"in tendon #{t}")
    for e in range(base.neq):
        if int(base.eq_type[e]) == int(mujoco.mjtEq.mjEQ_JOINT):
            name = mujoco.mj_id2name(base, mujoco.mjtObj.mjOBJ_EQUALITY, e)
            for j in (int(base.eq_obj1id[e]), int(base.eq_obj2id[e])):
                if j >= 0:
                    why.setdefault(j, f"in equality {name!r}" if name else f"in equality #{e}")
    for j in list(why):  # a body's joints are held together or not at all
        b = int(base.jnt_bodyid[j])
        for k in range(int(base.body_jntadr[b]), int(base.body_jntadr[b] + base.body_jntnum[b])):
            why.setdefault(k, f"on the body of {_joint(base, j)}")
    held = [j for j in candidates if j not in why]
    left = [f"{_joint(base, j)} ({why[j]})" for j in candidates if j in why]
    return held, ([f"hold: all left {', '.join(left)} free: a joint in a tendon or a joint equality cannot be held"]
                  if left else [])


def hold_joints(spec: mujoco.MjSpec, base: mujoco.MjModel, held: list[int], start_qpos: np.ndarray,
                actuators: list) -> list[str]:
    """Remove the joints ``held`` (ids in ``base``, compiled from ``spec``) from ``spec``,
    welding their bodies at their pose at ``start_qpos (nq,)``; one sentence per change.
    ``actuators``: the ``MjsActuator`` elements of ``spec`` by id in ``base``.
    ``ModelError`` when a joint cannot be held."""
    if not held:
        return []
    held_set = set(held)
    notes: list[str] = []
    joints = list(spec.joints)
    bodies = list(spec.bodies)  # bodies[0] is the world, as in base
    # what refers to the held joints
    for t in range(base.ntendon):
        for w in range(int(base.tendon_adr[t]), int(base.tendon_adr[t] + base.tendon_num[t])):
            if int(base.wrap_type[w]) == int(mujoco.mjtWrap.mjWRAP_JOINT) and int(base.wrap_objid[w]) in held_set:
                raise ModelError(f"joint {_joint(base, int(base.wrap_objid[w]))} is part of a tendon: it cannot be held")
    for e in range(base.neq):
        if int(base.eq_type[e]) == int(mujoco.mjtEq.mjEQ_JOINT) and {int(base.eq_obj1id[e]), int(base.eq_obj2id[e])} & held_set:
            raise ModelError(f"joint {_joint(base, int(base.eq_obj1id[e]))} is in an equality constraint: it cannot be held")
    # weld poses: the body's pose in its parent's frame at the start state
    data = mujoco.MjData(base)
    data.qpos[:] = start_qpos
    mujoco.mj_kinematics(base, data)
    moved = False
    for b in sorted({int(base.jnt_bodyid[j]) for j in held}):
        own = set(range(int(base.body_jntadr[b]), int(base.body_jntadr[b] + base.body_jntnum[b])))
        if not own <= held_set:
            free = ", ".join(_joint(base, j) for j in sorted(own - held_set))
            raise ModelError(f"body {bodies[b].name or b!r} has joints that are held and others that are not ({free}): "
                             "hold all of a body's joints or none")
        if not np.array_equal(_adr_values(base, sorted(own), start_qpos), _adr_values(base, sorted(own), base.qpos0)):
            moved = True
            if bodies[b].frame is not None:
                raise ModelError(f"body {bodies[b].name or b!r} sits in a <frame>: it can be held only at its reference pose "
                                 "(start from the reference pose, or hold it in the model)")
            parent = int(base.body_parentid[b])
            rot = data.xmat[parent].reshape(3, 3)
            quat = np.zeros(4)
            inverse = np.zeros(4)
            mujoco.mju_negQuat(inverse, data.xquat[parent])
            mujoco.mju_mulQuat(quat, inverse, data.xquat[b])
            bodies[b].pos = rot.T @ (data.xpos[b] - data.xpos[parent])
            bodies[b].quat = quat
            bodies[b].alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT
    # keyframes: drop the held joints' positions and velocities
    keep_qpos = np.ones(base.nq, dtype=bool)
    keep_dof = np.ones(base.nv, dtype=bool)
    for j in held:
        t = int(base.jnt_type[j])
        keep_qpos[base.jnt_qposadr[j]:base.jnt_qposadr[j] + QPOS_SIZE[t]] = False
        keep_dof[base.jnt_dofadr[j]:base.jnt_dofadr[j] + DOF_SIZE[t]] = False
    # actuators and sensors on the held joints
    gone = [a for a in range(base.nu) if int(base.actuator_trntype[a]) in (int(mujoco.mjtTrn.mjTRN_JOINT),
            int(mujoco.mjtTrn.mjTRN_JOINTINPARENT)) and int(base.actuator_trnid[a, 0]) in held_set]
    keep_ctrl = np.ones(base.nu, dtype=bool)
    keep_ctrl[gone] = False
    keep_act = np.ones(base.na, dtype=bool)
    for a in gone:
        if base.actuator_actadr[a] >= 0:
            keep_act[base.actuator_actadr[a]:base.actuator_actadr[a] + base.actuator_actnum[a]] = False
    for key in spec.keys:
        for attr, keep in (("qpos", keep_qpos), ("qvel", keep_dof), ("ctrl", keep_ctrl), ("act", keep_act)):
            values = list(getattr(key, attr))
            if len(values) == len(keep):
                setattr(key, attr, [v for v, k in zip(values, keep) if k])
    for a in gone:
        label = actuator_name(base, a)
        spec.delete(actuators[a])
        notes.append(f"{label} removed with the joint it drives (held)")
    sensors = list(spec.sensors)
    for k in range(base.nsensor):
        kind, obj = int(base.sensor_objtype[k]), int(base.sensor_objid[k])
        if (kind == int(mujoco.mjtObj.mjOBJ_JOINT) and obj in held_set) or (kind == int(mujoco.mjtObj.mjOBJ_ACTUATOR) and obj in gone):
            spec.delete(sensors[k])
    for j in held:
        spec.delete(joints[j])
    names = ", ".join(_joint(base, j) for j in held)
    where = "the start state" if moved else "the reference pose"
    notes.insert(0, f"held (welded at {where}): {names}")
    kept = _keep_parent_filter(spec, base, held_set)
    if kept:
        notes.append(f"contacts between {kept} excluded, as before the hold (MuJoCo filters parent-child contacts "
                     "except with bodies welded to the world)")
    return notes


def _weld_ids(model, held: set[int]) -> np.ndarray:
    """``(nbody,)`` each body's weld body (``body_weldid``) once the ``held`` joints are removed:
    the nearest body at or above it that keeps a joint, 0 (the world) if none does."""
    moves = np.zeros(model.nbody, dtype=bool)
    for j in range(model.njnt):
        if j not in held:
            moves[int(model.jnt_bodyid[j])] = True
    weld = np.zeros(model.nbody, dtype=np.int64)
    for b in range(1, model.nbody):  # parents come before their children
        weld[b] = b if moves[b] else weld[int(model.body_parentid[b])]
    return weld


def _filtered(model, weld: np.ndarray, b1: int, b2: int) -> bool:
    """MuJoCo's body filter (``mj_collision``): bodies of one weld never collide, nor a weld
    with its parent weld, unless one of them is the world's."""
    w1, w2 = int(weld[b1]), int(weld[b2])
    if w1 == w2:
        return True
    parent1, parent2 = int(weld[int(model.body_parentid[w1])]), int(weld[int(model.body_parentid[w2])])
    return (w1 == parent2 or w2 == parent1) and w1 != 0 and w2 != 0


def _keep_parent_filter(spec: mujoco.MjSpec, base: mujoco.MjModel, held: set[int]) -> str:
    """Holding a chain's first joint welds its body to the world, and MuJoCo's parent filter
    never applies to the world: the held body and the next link of the chain (often
    overlapping, as a base and its first link do) would start colliding. Each pair of bodies
    whose contacts the filter excluded before the hold gets an ``<exclude>``; their names, or ""."""
    if base.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_FILTERPARENT):
        return ""
    before, after = np.asarray(base.body_weldid, dtype=np.int64), _weld_ids(base, held)
    colliding = {int(base.geom_bodyid[g]) for g in range(base.ngeom) if base.geom_contype[g] or base.geom_conaffinity[g]}
    excluded = {(int(s) >> 16, int(s) & 0xFFFF) for s in base.exclude_signature}
    bodies = list(spec.bodies)
    pairs = []
    for b1 in sorted(colliding):
        for b2 in sorted(colliding):
            if b1 < b2 and _filtered(base, before, b1, b2) and not _filtered(base, after, b1, b2) \
                    and (b1, b2) not in excluded and (b2, b1) not in excluded:
                for b in (b1, b2):
                    if not bodies[b].name:
                        bodies[b].name = f"ppc_body_{b}"
                spec.add_exclude(bodyname1=bodies[b1].name, bodyname2=bodies[b2].name)
                pairs.append(f"{bodies[b1].name!r} and {bodies[b2].name!r}")
    return ", ".join(pairs)


def actuator_name(model, a: int) -> str:
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a)
    return f"actuator {name!r}" if name else f"actuator #{a}"


def _adr_values(model, joints: list[int], qpos: np.ndarray) -> np.ndarray:
    return np.concatenate([qpos[model.jnt_qposadr[j]:model.jnt_qposadr[j] + QPOS_SIZE[int(model.jnt_type[j])]] for j in joints])
