"""The actuators of the chain: the velocity servo that turns the command ``u`` (a joint
velocity) into force, found in the model or installed by the scenario's ``servo:`` block.

A MuJoCo actuator on a joint with transmission factor ``g`` (``gear[0]``), gain ``a``
(``gainprm[0]``) and velocity bias ``−b`` (``biasprm[2]``) exerts ``g (a ctrl − b g q̇)`` on the
joint: it drives the joint to ``q̇ = a ctrl / (b g)``. So that ``u`` is the joint velocity it
drives to, the command is ``ctrl = (b g / a) u`` (``ctrl_per_u``); for an MJCF ``<velocity>``
servo (``a = b = kv``) that is ``ctrl = g u``, and the joint sees the stiffness ``kv g²``. The
logged servo force is the joint's, ``g · actuator_force``. Any other force law (a motor, a
position servo, an integrator, a tendon or site transmission) cannot be commanded by a
joint velocity: it is refused, and a ``servo:`` block replaces it.

``servo:`` installs, on each controlled joint, a ``<velocity>`` servo at gear 1
(``force = kv (u − q̇)`` at the joint) with the block's ``kv``, ``forcerange`` and
``ctrlrange``: the model's first actuator with a joint transmission on that joint is changed
into it (so ids and keyframes stay valid), or one is added where there is none. Every other
actuator acting on the chain's joints (its moment arm on one of their degrees of freedom is
not zero) is disabled: put in actuator group ``DISABLED_GROUP``, which ``<option
actuatorgroupdisable>`` turns off. Each change is one sentence of ``notes``.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..spec.physics import as_list, as_pairs

__all__ = ["DISABLED_GROUP", "ServoPlan", "actuator_label", "actuator_kind", "chain_moments", "command_factor",
           "install_servos", "joint_actuators"]

#: The actuator group the servo installation puts the chain's other actuators in (disabled).
DISABLED_GROUP = 30
_JOINT_TRN = (int(mujoco.mjtTrn.mjTRN_JOINT), int(mujoco.mjtTrn.mjTRN_JOINTINPARENT))


def actuator_label(model: mujoco.MjModel, a: int) -> str:
    """``'elbow_servo'``, or ``#3`` for an unnamed one."""
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a)
    return repr(name) if name else f"#{a}"


def actuator_kind(model: mujoco.MjModel, a: int) -> str:
    """What the actuator is, in MJCF words: ``motor``, ``position servo``, ``velocity servo``, ..."""
    gain, bias, dyn = int(model.actuator_gaintype[a]), int(model.actuator_biastype[a]), int(model.actuator_dyntype[a])
    prm = model.actuator_biasprm[a]
    if dyn == int(mujoco.mjtDyn.mjDYN_INTEGRATOR):
        return "integrated-velocity servo" if bias == int(mujoco.mjtBias.mjBIAS_AFFINE) else "integrator actuator"
    if dyn == int(mujoco.mjtDyn.mjDYN_MUSCLE) or gain == int(mujoco.mjtGain.mjGAIN_MUSCLE):
        return "muscle"
    if gain == int(mujoco.mjtGain.mjGAIN_FIXED) and bias == int(mujoco.mjtBias.mjBIAS_NONE):
        return "motor"
    if gain == int(mujoco.mjtGain.mjGAIN_FIXED) and bias == int(mujoco.mjtBias.mjBIAS_AFFINE):
        if prm[1] != 0:
            return "position servo"
        if prm[0] == 0 and prm[2] < 0:
            return "velocity servo"
    return "general actuator"


def joint_actuators(model: mujoco.MjModel, joint: int) -> list[int]:
    """Actuators whose transmission is ``joint`` itself (joint or jointinparent)."""
    return [a for a in range(model.nu)
            if int(model.actuator_trntype[a]) in _JOINT_TRN and int(model.actuator_trnid[a, 0]) == joint]


def chain_moments(model: mujoco.MjModel, qpos: np.ndarray, dofs) -> np.ndarray:
    """``(nu,)`` True for each actuator whose moment arm on one of ``dofs`` is not zero at ``qpos``
    (a joint, tendon, site or body transmission that moves a joint of the chain)."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_fwdPosition(model, data)
    dense = np.zeros((model.nu, model.nv))
    if model.nu and model.nv:
        mujoco.mju_sparse2dense(dense, data.actuator_moment, data.moment_rownnz, data.moment_rowadr, data.moment_colind)
    acts = np.zeros(model.nu, dtype=bool)
    for a in range(model.nu):
        acts[a] = bool(np.any(dense[a, list(dofs)] != 0)) or any(
            int(model.actuator_trntype[a]) in _JOINT_TRN and int(model.jnt_dofadr[model.actuator_trnid[a, 0]]) == d for d in dofs)
    return acts


def command_factor(model: mujoco.MjModel, a: int) -> tuple[float, float] | str:
    """``(ctrl_per_u, g)`` of actuator ``a`` (see the module), or why ``u`` cannot command it exactly."""
    kind = actuator_kind(model, a)
    if int(model.actuator_trntype[a]) not in _JOINT_TRN:
        trn = mujoco.mjtTrn(int(model.actuator_trntype[a])).name.removeprefix("mjTRN_").lower()
        return f"drives its joint through a {trn} transmission, which a joint velocity cannot command exactly"
    dyn = int(model.actuator_dyntype[a])
    if kind != "velocity servo" or dyn not in (int(mujoco.mjtDyn.mjDYN_NONE), int(mujoco.mjtDyn.mjDYN_FILTER),
                                             int(mujoco.mjtDyn.mjDYN_FILTEREXACT)):
        return f"is a {kind}, not a velocity servo (a kinematic controller commands joint velocity)"
    g, a_gain, b = float(model.actuator_gear[a, 0]), float(model.actuator_gainprm[a, 0]), -float(model.actuator_biasprm[a, 2])
    if g == 0 or a_gain == 0:
        return f"has {'gear' if g == 0 else 'gain'} 0: it exerts no force"
    if int(model.actuator_ctrlnum[a]) != 1 or int(model.actuator_ctrladr[a]) != a:
        return "does not read the control input of its own index (a multi-input actuator before it), which the loop does not support"
    return b * g / a_gain, g


@dataclass
class ServoPlan:
    """What ``install_servos`` did: ``actuators`` the servo of each controlled joint (spec
    elements, ids valid after the compile) and one sentence per change."""

    actuators: list
    notes: list[str]


def install_servos(spec: mujoco.MjSpec, base: mujoco.MjModel, servo, *, joints: list[str], joint_ids: list[int],
                   on_chain: np.ndarray, actuators: list, names: set[str]) -> ServoPlan:
    """Edit ``spec`` (parsed from the model ``base`` was compiled from) as the module says.

    Args:
      servo: the scenario's ``ServoFile``.
      joints, joint_ids: ``(n,)`` the controlled joints, names and ids in ``base``.
      on_chain: ``(nu,)`` actuators of ``base`` acting on the chain (``chain_moments``).
      actuators: ``(nu,)`` the ``MjsActuator`` elements of ``spec`` by id in ``base``.
      names: actuator names already taken (new servos get free ones).
    """
    n = len(joints)
    kv = _per_joint(as_list(servo.kv), n)
    force = _per_joint(as_pairs(servo.forcerange), n) if servo.forcerange is not None else [None] * n
    ctrl = _per_joint(as_pairs(servo.ctrlrange), n) if servo.ctrlrange is not None else [None] * n
    specs = actuators
    chosen: list = []
    used: set[int] = set()
    notes: list[str] = []
    added = 0
    for i, (name, jid) in enumerate(zip(joints, joint_ids)):
        own = [a for a in joint_actuators(base, jid) if a not in used]
        if own:
            a = own[0]
            used.add(a)
            act = specs[a]
            was = f"{actuator_kind(base, a)} {actuator_label(base, a)} (gear {base.actuator_gear[a, 0]:g})"
            notes.append(f"joint {name!r}: {was} replaced by a velocity servo, kv {kv[i]:g}, gear 1")
        else:
            label = _free_name(f"{name}_velocity_servo", names)
            act = spec.add_actuator(name=label, trntype=mujoco.mjtTrn.mjTRN_JOINT, target=name)
            added += 1
            notes.append(f"joint {name!r}: had no actuator; velocity servo {label!r} added, kv {kv[i]:g}")
        act.set_to_velocity(kv=kv[i])
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.target = name
        act.gear = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        act.dyntype = mujoco.mjtDyn.mjDYN_NONE
        act.group = 0
        act.nsample = 0
        act.delay = 0.0
        act.actlimited = mujoco.mjtLimited.mjLIMITED_FALSE
        for limited, values, r in (("ctrllimited", "ctrlrange", ctrl[i]), ("forcelimited", "forcerange", force[i])):
            setattr(act, limited, mujoco.mjtLimited.mjLIMITED_TRUE if r is not None else mujoco.mjtLimited.mjLIMITED_FALSE)
            if r is not None:
                setattr(act, values, list(r))
        chosen.append(act)
    disabled = [a for a in range(base.nu) if on_chain[a] and a not in used]
    for a in disabled:
        specs[a].group = DISABLED_GROUP
        notes.append(f"{actuator_kind(base, a)} {actuator_label(base, a)} acts on the chain: disabled "
                     f"(actuator group {DISABLED_GROUP}, turned off)")
    if disabled:
        spec.option.disableactuator = int(spec.option.disableactuator) | (1 << DISABLED_GROUP)
    if added:
        for key in spec.keys:  # a keyframe that sets ctrl needs one more value per added servo
            if len(key.ctrl):
                key.ctrl = list(key.ctrl) + [0.0] * added
    return ServoPlan(chosen, notes)


def _per_joint(items: list, n: int) -> list:
    return items * n if len(items) == 1 else items


def _free_name(want: str, names: set[str]) -> str:
    name, k = want, 1
    while name in names:
        k += 1
        name = f"{want}_{k}"
    names.add(name)
    return name
