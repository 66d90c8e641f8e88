"""The MJCF arm: compile it (with the scenario's ``physics:`` overrides), find the named
site, joints and velocity actuators.

The compiled model is the package's own copy, never written back: its timestep is the
scenario's, and MuJoCo's automatic reset on unstable physics is disabled
(``mjDSBL_AUTORESET``), so that the engine sees the bad values, records the run up to
them and stops it, instead of stepping on from a silently reset state."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from ..errors import ScenarioError
from ..spec.scenario import Scenario
from ..spec.validation import suggest
from .physics import compile_with_physics

__all__ = ["Arm", "load_arm"]


@dataclass
class Arm:
    """A compiled model with the indices a run needs.

    Attributes:
      model: the compiled ``MjModel`` (timestep set from the scenario).
      site_id: end-effector site.
      qpos_adr, dof_adr: ``(n,)`` addresses of the controlled joints.
      actuator_ids: ``(n,)`` velocity actuators, in joint order.
      task_axes: indices of the site coordinates that form ``x``.
      xml: the MJCF text, for the recording's attachment.
      joint_ids: ``(n,)`` ids of the controlled joints.
    """

    model: mujoco.MjModel
    path: Path
    site_id: int
    joint_names: tuple[str, ...]
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    actuator_ids: np.ndarray
    task_axes: np.ndarray
    xml: str
    joint_ids: np.ndarray

    def joint_range(self) -> np.ndarray:
        """``(n, 2)`` MJCF ``range`` of each controlled joint [rad or m]; ``(-inf, inf)``
        for a joint without limits."""
        out = np.tile([-np.inf, np.inf], (len(self.joint_ids), 1))
        limited = self.model.jnt_limited[self.joint_ids].astype(bool)
        out[limited] = self.model.jnt_range[self.joint_ids][limited]
        return out

    def site_position(self, data: mujoco.MjData) -> np.ndarray:
        """``(n_task,)`` measured end-effector position [m] from ``data.site_xpos``."""
        return data.site_xpos[self.site_id, self.task_axes]

    def scratch(self) -> mujoco.MjData:
        """An ``MjData`` of the model for quick kinematic queries (made once; reset by the caller)."""
        data = self.__dict__.get("_scratch")
        if data is None:
            data = self.__dict__["_scratch"] = mujoco.MjData(self.model)
        return data

    def x0(self, q0: np.ndarray) -> np.ndarray:
        """``(n_task,)`` site position at ``q0`` (the other joints at the model's ``qpos0``) [m]."""
        data = self.scratch()
        data.qpos[:] = self.model.qpos0
        data.qpos[self.qpos_adr] = q0
        mujoco.mj_kinematics(self.model, data)
        return self.site_position(data).copy()


def _names(model: mujoco.MjModel, obj: mujoco.mjtObj, count: int) -> list[str]:
    return [mujoco.mj_id2name(model, obj, i) or f"<unnamed {i}>" for i in range(count)]


def _missing(kind: str, name: str, path: Path, existing: list[str]) -> str:
    """``no site 'tip' in two_link.xml; did you mean ...? (sites: end_effector)``."""
    listed = ", ".join(existing) or "none"
    return f"no {kind} {name!r} in {path.name}{suggest(name, existing)} ({kind}s there: {listed})"


def load_arm(scenario: Scenario) -> Arm:
    """Compile ``scenario.model_path`` and resolve the scenario's names against it.

    Raises ``ScenarioError`` naming the scenario file and key on any mismatch.
    """
    src = str(scenario.source_path) if scenario.source_path else None
    path = Path(scenario.model_path)
    if not path.exists():
        raise ScenarioError(f"expected an MJCF file, but {path} does not exist (paths are relative to the scenario file)",
                            path=src, key="model")
    if not path.is_file():
        raise ScenarioError(f"expected an MJCF file, but {path} is a directory", path=src, key="model")
    try:
        xml = path.read_text()
    except OSError as exc:
        raise ScenarioError(f"cannot read {path}: {exc.strerror or exc}", path=src, key="model") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"cannot read {path}: not UTF-8 text ({exc.reason} at byte {exc.start})", path=src, key="model") from None
    try:
        model = mujoco.MjModel.from_xml_path(str(path))
    except (ValueError, OSError) as exc:
        msg = " ".join(str(exc).split())
        raise ScenarioError(f"MJCF {path} does not compile: {msg}", path=src, key="model") from None
    model.opt.timestep = scenario.timestep

    site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, scenario.site)
    if site_id < 0:
        raise ScenarioError(_missing("site", scenario.site, path, _names(model, mujoco.mjtObj.mjOBJ_SITE, model.nsite)),
                            path=src, key="site")

    jnt_ids = []
    for i, name in enumerate(scenario.joints):
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            raise ScenarioError(_missing("joint", name, path, _names(model, mujoco.mjtObj.mjOBJ_JOINT, model.njnt)),
                                path=src, key=f"joints[{i}]")
        if int(model.jnt_type[jid]) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
            raise ScenarioError(f"expected a hinge or slide joint, got {name!r} of another type", path=src, key=f"joints[{i}]")
        jnt_ids.append(jid)
    if model.nu < len(jnt_ids):
        raise ScenarioError(
            f"expected one actuator per controlled joint ({len(jnt_ids)}), but {path.name} has {model.nu}", path=src, key="joints"
        )

    act_ids = []
    for i, jid in enumerate(jnt_ids):
        if scenario.actuators is not None:
            name = scenario.actuators[i]
            aid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
            if aid < 0:
                raise ScenarioError(_missing("actuator", name, path, _names(model, mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu)),
                                    path=src, key=f"actuators[{i}]")
            if int(model.actuator_trntype[aid]) != int(mujoco.mjtTrn.mjTRN_JOINT) or model.actuator_trnid[aid, 0] != jid:
                target = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, int(model.actuator_trnid[aid, 0])) \
                    if int(model.actuator_trntype[aid]) == int(mujoco.mjtTrn.mjTRN_JOINT) else "no joint"
                raise ScenarioError(
                    f"expected an actuator on joint {scenario.joints[i]!r}, got {name!r}, which drives {target!r}",
                    path=src, key=f"actuators[{i}]",
                )
        else:
            on_joint = [
                a for a in range(model.nu)
                if int(model.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_JOINT) and model.actuator_trnid[a, 0] == jid
            ]
            if not on_joint:
                raise ScenarioError(
                    f"joint {scenario.joints[i]!r} has no actuator in {path.name}", path=src, key=f"joints[{i}]"
                )
            aid = on_joint[0]
        # A <velocity> actuator: force = kv ctrl - kv qvel (gain kv, affine bias -kv on velocity).
        is_velocity = (
            int(model.actuator_biastype[aid]) == int(mujoco.mjtBias.mjBIAS_AFFINE)
            and model.actuator_gainprm[aid, 0] > 0
            and np.isclose(model.actuator_biasprm[aid, 2], -model.actuator_gainprm[aid, 0])
            and model.actuator_biasprm[aid, 1] == 0
        )
        if not is_velocity:
            aname = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, aid)
            raise ScenarioError(
                f"actuator {aname!r} is not a <velocity> servo (a kinematic controller commands joint velocity)",
                path=src, key="actuators" if scenario.actuators is not None else f"joints[{i}]",
            )
        act_ids.append(aid)
    physics = scenario.physics
    if physics.active:
        # Servo and plant overrides through MjSpec; element ids are unchanged by them.
        model = compile_with_physics(
            path, physics, joints=list(scenario.joints), timestep=scenario.timestep, base=model, src=src,
            actuators=[mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in act_ids],
        )

    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
    return Arm(
        model=model,
        path=path,
        site_id=site_id,
        joint_names=tuple(scenario.joints),
        qpos_adr=np.array([model.jnt_qposadr[j] for j in jnt_ids]),
        dof_adr=np.array([model.jnt_dofadr[j] for j in jnt_ids]),
        actuator_ids=np.array(act_ids),
        task_axes=np.array(scenario.task_axes),
        xml=xml,
        joint_ids=np.array(jnt_ids, dtype=int),
    )
