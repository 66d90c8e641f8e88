"""The MJCF arm: load it, find the named site, joints and velocity actuators, and
read the true kinematic parameters (for reporting and for V only; never for control)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from .errors import ScenarioError
from .kinematics import KinematicModel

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

    def site_position(self, data: mujoco.MjData) -> np.ndarray:
        """``(n_task,)`` measured end-effector position [m] from ``data.site_xpos``."""
        return data.site_xpos[self.site_id, self.task_axes]

    def kv(self) -> np.ndarray:
        """``(n,)`` velocity gain of each servo [N m s/rad]."""
        return self.model.actuator_gainprm[self.actuator_ids, 0].copy()

    def true_parameters(self, kin: KinematicModel) -> np.ndarray:
        """The true φ read off the model at ``q = 0``: for a planar chain, the distance
        from each joint's anchor to the next anchor (the last to the site), in the task plane."""
        data = mujoco.MjData(self.model)
        mujoco.mj_kinematics(self.model, data)
        jnt_ids = [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in self.joint_names]
        points = [data.xanchor[j] for j in jnt_ids] + [data.site_xpos[self.site_id]]
        points = np.array(points)[:, self.task_axes]
        lengths = np.linalg.norm(np.diff(points, axis=0), axis=1)
        return lengths[: kin.n_params]


def _names(model: mujoco.MjModel, obj: mujoco.mjtObj, count: int) -> list[str]:
    return [mujoco.mj_id2name(model, obj, i) or f"<unnamed {i}>" for i in range(count)]


def load_arm(scenario) -> Arm:
    """Compile ``scenario.model_path`` and resolve the scenario's names against it.

    Raises ``ScenarioError`` naming the scenario file and key on any mismatch.
    """
    src = str(scenario.source_path) if scenario.source_path else None
    path = Path(scenario.model_path)
    if not path.is_file():
        raise ScenarioError(f"model file not found: {path}", path=src, key="model")
    try:
        xml = path.read_text()
        model = mujoco.MjModel.from_xml_path(str(path))
    except (ValueError, OSError, UnicodeDecodeError) as exc:
        msg = " ".join(str(exc).split())
        raise ScenarioError(f"MJCF {path} does not compile: {msg}", path=src, key="model") from None
    model.opt.timestep = scenario.timestep

    site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, scenario.site)
    if site_id < 0:
        sites = ", ".join(_names(model, mujoco.mjtObj.mjOBJ_SITE, model.nsite)) or "none"
        raise ScenarioError(f"no site {scenario.site!r} in {path.name}; sites: {sites}", path=src, key="site")

    jnt_ids = []
    for i, name in enumerate(scenario.joints):
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            joints = ", ".join(_names(model, mujoco.mjtObj.mjOBJ_JOINT, model.njnt)) or "none"
            raise ScenarioError(f"no joint {name!r} in {path.name}; joints: {joints}", path=src, key=f"joints[{i}]")
        if int(model.jnt_type[jid]) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
            raise ScenarioError(f"joint {name!r} is not a hinge or slide joint", path=src, key=f"joints[{i}]")
        jnt_ids.append(jid)
    if model.nu < len(jnt_ids):
        raise ScenarioError(
            f"{path.name} has {model.nu} actuators for {len(jnt_ids)} controlled joints", path=src, key="joints"
        )

    act_ids = []
    for i, jid in enumerate(jnt_ids):
        if scenario.actuators is not None:
            name = scenario.actuators[i]
            aid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
            if aid < 0:
                acts = ", ".join(_names(model, mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu)) or "none"
                raise ScenarioError(f"no actuator {name!r} in {path.name}; actuators: {acts}", path=src, key=f"actuators[{i}]")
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

    physics = getattr(scenario, "physics", None)
    if physics is not None and physics.active:
        # Servo and plant overrides through MjSpec; element ids are unchanged by them.
        from .physics import compile_with_physics

        model = compile_with_physics(
            path, physics, joints=list(scenario.joints), timestep=scenario.timestep, base=model, src=src,
            actuators=[mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in act_ids],
        )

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
    )
