"""The MJCF arm: the model as its author wrote it, made ready for a kinematic controller
through ``MjSpec`` (never by editing the MJCF text), and the indices a run needs.

``load_arm`` parses the file, compiles it once as it is (to resolve the scenario's names
against it), then edits a second parse and compiles that: the end effector as a site (one is
added at the named body's point when the scenario names a body), the held joints welded
(``arm.hold``), the servos checked or installed (``arm.servo``), the ``physics:`` overrides and
options applied (``arm.physics``). The model's own options (timestep, integrator, gravity,
contacts) are kept unless the scenario overrides them; every change is a sentence of
``Arm.notes`` (the run's summary and the recording's metadata).

The compiled model is the package's own copy, never written back; MuJoCo's automatic reset
on unstable physics is disabled (``mjDSBL_AUTORESET``), so that the engine sees the bad
values, records the run up to them and stops it, instead of stepping on from a silently
reset state."""

from __future__ import annotations

import functools
import math
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional
from xml.etree import ElementTree

import mujoco
import numpy as np

from ..compile_cache import compiled_cache_dir
from ..errors import ModelError, ResourceError, ScenarioError
from ..reading import kind_of, read_text
from ..spec.model_keys import HOLD_ALL
from ..spec.physics import as_list, as_pairs
from ..spec.scenario import Scenario
from ..spec.validation import suggest
from .assets import ModelFiles, model_files
from .constraints import chain_equalities, describe_equality
from .hold import hold_joints, holdable
from .physics import STEPPED_AS, apply_options, apply_physics
from .servo import actuator_kind, actuator_label, chain_moments, command_factor, install_servos, joint_actuators

__all__ = ["Arm", "load_arm", "END_EFFECTOR_SITE", "bodies_to"]

#: The site added at a body's point when the scenario's end effector is a body.
END_EFFECTOR_SITE = "ppc_end_effector"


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
      ctrl_per_u: ``(n,)`` the servo command per unit of u: ``ctrl = ctrl_per_u u`` (the gear
        for a ``<velocity>`` servo; ``arm.servo``).
      gear: ``(n,)`` the servos' transmission factors: joint force = ``gear · actuator_force``.
      keyframe: the keyframe the start state comes from (-1: the reference pose ``qpos0``).
      options: the options in force (``arm.physics.apply_options``).
      notes: one sentence per change made to the model for the run.
      files: the MJCF's path in its folder and the other files it needs (``arm.assets``).
      end_effector: the scenario's end effector, for messages (``site 'tip'``, ``body 'hand'``).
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
    ctrl_per_u: np.ndarray = field(default_factory=lambda: np.ones(0))
    gear: np.ndarray = field(default_factory=lambda: np.ones(0))
    keyframe: int = -1
    options: dict = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    files: Optional[ModelFiles] = None
    end_effector: str = ""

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

    def start_q0(self) -> np.ndarray:
        """``(n,)`` the controlled joints at the start state (the keyframe, or ``qpos0``)."""
        qpos = self.model.key_qpos[self.keyframe] if self.keyframe >= 0 else self.model.qpos0
        return np.array(qpos[self.qpos_adr], dtype=float)

    def reset(self, data: mujoco.MjData, q0: np.ndarray) -> None:
        """``data`` at the start of a run: the keyframe's state (or the model's reference
        state) at time 0, the controlled joints at ``q0`` and at rest."""
        if self.keyframe >= 0:
            mujoco.mj_resetDataKeyframe(self.model, data, self.keyframe)
            data.time = 0.0
        else:
            mujoco.mj_resetData(self.model, data)
        data.qpos[self.qpos_adr] = q0
        data.qvel[self.dof_adr] = 0.0

    def x0(self, q0: np.ndarray) -> np.ndarray:
        """``(n_task,)`` site position at ``q0`` (the other joints at the start state) [m]."""
        data = self.scratch()
        self.reset(data, q0)
        mujoco.mj_kinematics(self.model, data)
        return self.site_position(data).copy()


def _names(model: mujoco.MjModel, obj: mujoco.mjtObj, count: int) -> list[str]:
    return [mujoco.mj_id2name(model, obj, i) or f"<unnamed {i}>" for i in range(count)]


def _missing(kind: str, name: str, path: Path, existing: list[str]) -> str:
    """``no site 'tip' in two_link.xml; did you mean ...? (sites: end_effector)``."""
    listed = ", ".join(existing) or "none"
    return f"no {kind} {name!r} in {path.name}{suggest(name, existing)} ({kind}s there: {listed})"


def bodies_to(model: mujoco.MjModel, body: int) -> list[int]:
    """Bodies from the world's first child down to ``body``."""
    out = []
    while body != 0:
        out.append(body)
        body = int(model.body_parentid[body])
    return out[::-1]


#: The most an MJCF file may hold [bytes] (its meshes are files of their own).
MODEL_LIMIT = 64 * 1024 * 1024


#: MJCF attributes that hold names (a body may be called ``inf``), not numbers.
_NAME_ATTRIBUTES = frozenset(
    "name class childclass joint body site geom tendon actuator mesh material texture hfield file target objname prefix "
    "key joint1 joint2 body1 body2 site1 site2 geom1 geom2 slidersite cranksite refsite tendon1 tendon2 keyframe "
    "plugin instance content_type modelname meshdir texturedir assetdir".split())


def non_finite_value(xml: str) -> Optional[str]:
    """The first attribute of the MJCF text ``xml`` that holds a number that is not finite
    (``mass="nan"``, ``damping="inf"``, ``1e999``), as ``<geom name="link1"> mass="nan"``;
    None if there is none (or the text is not XML: MuJoCo's compiler says why)."""
    try:
        root = ElementTree.fromstring(xml)
    except ElementTree.ParseError:
        return None
    for element in root.iter():
        for attribute, value in element.attrib.items():
            if attribute in _NAME_ATTRIBUTES:
                continue
            for token in value.split():
                try:
                    number = float(token)
                except ValueError:
                    continue
                if not math.isfinite(number):
                    name = element.get("name")
                    where = f"<{element.tag}{f' name={name!r}' if name else ''}>"
                    return f"{where} {attribute}={value!r}"
    return None


@functools.cache
def _log_outside_the_working_directory() -> None:
    """MuJoCo writes its warnings (an unstable simulation, ...) to ``MUJOCO_LOG.TXT`` in the
    working directory as well as to the console; this puts that file in the cache folder
    (``$PPC_MUJOCO_CACHE_DIR``, else ``~/.cache/ppc-mujoco``) instead."""
    folder = Path(compiled_cache_dir()).parent if compiled_cache_dir() else Path(tempfile.gettempdir())
    config = mujoco.MjLogConfig.get()
    config.logfile = str(folder / "MUJOCO_LOG.TXT")
    config.set()


def _read(scenario: Scenario, src: Optional[str]) -> tuple[Path, str, mujoco.MjModel]:
    """The MJCF text and the model compiled as it is."""
    path = Path(scenario.model_path)
    if not path.exists():
        raise ScenarioError(f"expected an MJCF file, but {path} does not exist (paths are relative to the scenario file)",
                            path=src, key="model")
    if not path.is_file():
        raise ScenarioError(f"expected an MJCF file, but {path} is {kind_of(path.stat().st_mode)}", path=src, key="model")
    try:
        xml = read_text(path, limit=MODEL_LIMIT)
    except OSError as exc:
        raise ScenarioError(f"cannot read {path}: {exc.strerror or exc}", path=src, key="model") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"cannot read {path}: not UTF-8 text ({exc.reason} at byte {exc.start})", path=src, key="model") from None
    bad = non_finite_value(xml)
    if bad is not None:
        raise ScenarioError(f"MJCF {path}: {bad}: model parameters must be finite numbers", path=src, key="model")
    _log_outside_the_working_directory()
    try:
        base = mujoco.MjSpec.from_file(str(path)).compile()
    except (ValueError, OSError) as exc:
        msg = " ".join(str(exc).split())
        if "allocate" in msg.lower() or isinstance(exc, MemoryError):
            raise ResourceError(f"out of memory: MuJoCo could not allocate memory to compile {path} ({msg}); "
                                "the memory or address space this process may use (ulimit -v) is too small") from None
        raise ScenarioError(f"MJCF {path} does not compile: {msg}", path=src, key="model") from None
    return path, xml, base


def _per_joint(items: list, n: int, key: str, src: Optional[str]) -> None:
    if len(items) not in (1, n):
        raise ScenarioError(f"{len(items)} values for {n} joints (give one, or one per joint)", path=src, key=key)


def load_arm(scenario: Scenario) -> Arm:
    """Compile ``scenario.model_path`` for the scenario (see the module) and resolve its
    names against it.

    Raises ``ScenarioError`` naming the scenario file and key on any mismatch.
    """
    src = str(scenario.source_path) if scenario.source_path else None
    path, xml, base = _read(scenario, src)
    try:
        files = model_files(path)
    except ModelError as exc:
        raise ScenarioError(str(exc), path=src, key="model") from None
    J = mujoco.mjtObj.mjOBJ_JOINT
    # the end effector, the controlled joints, the start state, in the model as written
    ee = scenario.end_effector
    ee_key = ee.key
    if ee.kind == "site":
        site_id = mujoco.mj_name2id(base, mujoco.mjtObj.mjOBJ_SITE, ee.name)
        if site_id < 0:
            bodies = _names(base, mujoco.mjtObj.mjOBJ_BODY, base.nbody)[1:]
            hint = f"; a point of a body can be the end effector: end_effector: {{body: NAME}} (bodies there: {', '.join(bodies)})" \
                if base.nsite == 0 else ""
            raise ScenarioError(_missing("site", ee.name, path, _names(base, mujoco.mjtObj.mjOBJ_SITE, base.nsite)) + hint,
                                path=src, key=ee_key)
        ee_body = int(base.site_bodyid[site_id])
    else:
        ee_body = mujoco.mj_name2id(base, mujoco.mjtObj.mjOBJ_BODY, ee.name)
        if ee_body <= 0:
            message = ("the world body cannot be the end effector (it does not move)" if ee_body == 0 else
                       _missing("body", ee.name, path, _names(base, mujoco.mjtObj.mjOBJ_BODY, base.nbody)[1:]))
            raise ScenarioError(message, path=src, key=ee_key)
    jnt_ids = []
    for i, name in enumerate(scenario.joints):
        jid = mujoco.mj_name2id(base, J, name)
        if jid < 0:
            raise ScenarioError(_missing("joint", name, path, _names(base, J, base.njnt)), path=src, key=f"joints[{i}]")
        if int(base.jnt_type[jid]) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
            kind = mujoco.mjtJoint(int(base.jnt_type[jid])).name.removeprefix("mjJNT_").lower()
            raise ScenarioError(f"expected a hinge or slide joint, got {name!r}, a {kind} joint", path=src, key=f"joints[{i}]")
        jnt_ids.append(jid)
    keyframe = _keyframe(scenario, base, path, src)
    start_qpos = np.array(base.key_qpos[keyframe] if keyframe >= 0 else base.qpos0)
    # the joints that are held, and the chain from the world to the end effector
    held = _held(scenario, base, jnt_ids, path, src)
    chain = [j for b in bodies_to(base, ee_body) for j in range(int(base.body_jntadr[b]), int(base.body_jntadr[b] + base.body_jntnum[b]))]
    passive = [j for j in chain if j not in jnt_ids and j not in held]
    if passive:
        names = [mujoco.mj_id2name(base, J, j) or f"#{j}" for j in passive]
        kinds = [mujoco.mjtJoint(int(base.jnt_type[j])).name.removeprefix("mjJNT_").lower() for j in passive]
        raise ScenarioError(
            f"joint{'s' if len(names) > 1 else ''} {', '.join(f'{n!r} ({k})' for n, k in zip(names, kinds))} on the chain from "
            f"the world to the end effector ({ee.describe()}) {'are' if len(names) > 1 else 'is'} not controlled: a passive "
            f"joint there moves x without the controller knowing; add it to joints (with a servo) or hold it "
            f"(hold: [{', '.join(names)}])", path=src, key="joints")

    on_chain_eq = chain_equalities(base, jnt_ids)
    if on_chain_eq and not scenario.physics.disable_equalities:
        listed = ", ".join(describe_equality(base, e) for e in on_chain_eq)
        raise ScenarioError(
            f"{'equality constraints' if len(on_chain_eq) > 1 else 'equality constraint'} {listed} "
            f"{'act' if len(on_chain_eq) > 1 else 'acts'} on the chain from the world to the end effector "
            f"({ee.describe()}) and would move x behind the controller's back; "
            "physics: {disable_equalities: true} turns it off for the run", path=src, key="joints")

    spec = mujoco.MjSpec.from_file(str(path))
    actuators = list(spec.actuators)  # by id in base (the elements stay valid while others are added or deleted)
    notes: list[str] = [files.note] if files.others else []
    if scenario.hold == HOLD_ALL:
        notes += holdable(base, [j for j in range(base.njnt) if j not in jnt_ids])[1]
    equalities = list(spec.equalities)
    for e in on_chain_eq:
        equalities[e].active = False
        notes.append(f"{describe_equality(base, e)} acts on the chain: disabled (physics.disable_equalities)")
    try:
        notes += hold_joints(spec, base, held, start_qpos, actuators)
    except ModelError as exc:
        raise ScenarioError(str(exc), path=src, key="hold") from None
    if ee.kind == "body":
        taken = set(_names(base, mujoco.mjtObj.mjOBJ_SITE, base.nsite))
        site_name = END_EFFECTOR_SITE
        while site_name in taken:
            site_name += "_"
        spec.body(ee.name).add_site(name=site_name, pos=list(ee.offset), size=[0.005, 0.005, 0.005], group=5)
        notes.append(f"end effector: {ee.describe()} (site {site_name!r} added there)")
    else:
        site_name = ee.name
    # the servos
    on_chain = chain_moments(base, start_qpos, [int(base.jnt_dofadr[j]) for j in jnt_ids])
    if scenario.servo is not None:
        servo = scenario.servo
        n = len(jnt_ids)
        _per_joint(as_list(servo.kv), n, "servo.kv", src)
        for key in ("forcerange", "ctrlrange"):
            if getattr(servo, key) is not None:
                _per_joint(as_pairs(getattr(servo, key)), n, f"servo.{key}", src)
        plan = install_servos(spec, base, servo, joints=list(scenario.joints), joint_ids=jnt_ids, on_chain=on_chain,
                              actuators=actuators, names=set(_names(base, mujoco.mjtObj.mjOBJ_ACTUATOR, base.nu)))
        servo_elems = plan.actuators
        notes += plan.notes
    else:
        servo_elems = [actuators[a] for a in _model_servos(scenario, base, jnt_ids, start_qpos, on_chain, path, src)]
    physics = scenario.physics
    apply_physics(spec, physics, joints=list(scenario.joints), actuators=servo_elems, timestep=_timestep(scenario, base),
                  base=base, src=src)
    options = apply_options(spec, physics, timestep=scenario.timestep)
    for name, o in options.items():
        if o["overridden"]:
            notes.append(f"option {name}: {_show(o['value'])} (overridden; the model's: {_show(o['model'])})")
        elif o["value"] != o["model"]:  # a model's RK4, stepped by Euler
            notes.append(f"option {name}: {_show(o['value'])}, not the model's {_show(o['model'])}: "
                         f"{STEPPED_AS[o['model']][1]}")
    try:
        model = spec.compile()
    except ValueError as exc:
        raise ScenarioError(f"the model does not compile with the scenario's changes: {' '.join(str(exc).split())}",
                            path=src, key="physics" if physics.active else "model") from None

    site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site_name)
    joint_ids = [mujoco.mj_name2id(model, J, name) for name in scenario.joints]
    act_ids = [int(a.id) for a in servo_elems]
    ctrl_per_u, gear = [], []
    for i, a in enumerate(act_ids):
        factor = command_factor(model, a)
        if isinstance(factor, str):  # only an override can make an accepted servo unusable
            raise ScenarioError(f"actuator {actuator_label(model, a)} on joint {scenario.joints[i]!r} {factor}",
                                path=src, key="physics")
        ctrl_per_u.append(factor[0])
        gear.append(factor[1])
        if scenario.servo is None and (factor[0] != 1.0 or factor[1] != 1.0):
            notes.append(f"joint {scenario.joints[i]!r}: servo {actuator_label(model, a)} has gear {factor[1]:g}"
                         f"{'' if factor[0] == factor[1] else f' and gain/bias ratio {factor[1] / factor[0]:g}'}: "
                         f"ctrl = {factor[0]:g} u, so that u is the joint velocity")
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
    key_name = mujoco.mj_id2name(base, mujoco.mjtObj.mjOBJ_KEY, keyframe) if keyframe >= 0 else None
    if keyframe >= 0:
        notes.append(f"start state: keyframe {key_name!r}" if key_name else f"start state: keyframe #{keyframe}")
    return Arm(
        model=model,
        path=path,
        site_id=site_id,
        joint_names=tuple(scenario.joints),
        qpos_adr=np.array([model.jnt_qposadr[j] for j in joint_ids]),
        dof_adr=np.array([model.jnt_dofadr[j] for j in joint_ids]),
        actuator_ids=np.array(act_ids),
        task_axes=np.array(scenario.task_axes),
        xml=xml,
        joint_ids=np.array(joint_ids, dtype=int),
        ctrl_per_u=np.array(ctrl_per_u, dtype=float),
        gear=np.array(gear, dtype=float),
        keyframe=keyframe,
        options=options,
        notes=tuple(notes),
        files=files,
        end_effector=ee.describe(),
    )


def _show(value) -> str:
    if isinstance(value, bool):
        return "on" if value else "off"
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, list):
        return "[" + ", ".join(f"{v:g}" for v in value) + "]"
    return str(value)


def _timestep(scenario: Scenario, base: mujoco.MjModel) -> float:
    return scenario.timestep if scenario.timestep is not None else float(base.opt.timestep)


def _keyframe(scenario: Scenario, base: mujoco.MjModel, path: Path, src: Optional[str]) -> int:
    """The keyframe the start state comes from (-1: the reference pose)."""
    if scenario.keyframe is None or (scenario.keyframe == "" and base.nkey == 0):
        return -1
    if scenario.keyframe == "":
        return 0
    key = mujoco.mj_name2id(base, mujoco.mjtObj.mjOBJ_KEY, scenario.keyframe)
    if key < 0:
        names = [n for n in _names(base, mujoco.mjtObj.mjOBJ_KEY, base.nkey)]
        raise ScenarioError(_missing("keyframe", scenario.keyframe, path, names)
                            + ("" if names else "; give q0 as a list of joint positions"), path=src, key="q0")
    return key


def _held(scenario: Scenario, base: mujoco.MjModel, jnt_ids: list[int], path: Path, src: Optional[str]) -> list[int]:
    """Ids of the held joints in the model as written."""
    if scenario.hold == HOLD_ALL:
        return holdable(base, [j for j in range(base.njnt) if j not in jnt_ids])[0]
    out = []
    for i, name in enumerate(scenario.hold):
        jid = mujoco.mj_name2id(base, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            raise ScenarioError(_missing("joint", name, path, _names(base, mujoco.mjtObj.mjOBJ_JOINT, base.njnt)),
                                path=src, key=f"hold[{i}]")
        out.append(jid)
    return out


def _model_servos(scenario: Scenario, base: mujoco.MjModel, jnt_ids: list[int], start_qpos: np.ndarray, on_chain: np.ndarray,
                  path: Path, src: Optional[str]) -> list[int]:
    """The model's own velocity servo of each controlled joint (ids in ``base``); anything
    that cannot carry ``u`` exactly is refused, pointing at ``servo:``."""
    fix = "; a servo: block (servo: {kv: ...}) installs a velocity servo instead"
    out: list[int] = []
    for i, jid in enumerate(jnt_ids):
        joint = scenario.joints[i]
        if scenario.actuators is not None:
            name = scenario.actuators[i]
            aid = mujoco.mj_name2id(base, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
            if aid < 0:
                raise ScenarioError(_missing("actuator", name, path, _names(base, mujoco.mjtObj.mjOBJ_ACTUATOR, base.nu)),
                                    path=src, key=f"actuators[{i}]")
            if aid not in joint_actuators(base, jid):
                target = (mujoco.mj_id2name(base, mujoco.mjtObj.mjOBJ_JOINT, int(base.actuator_trnid[aid, 0]))
                          if int(base.actuator_trntype[aid]) == int(mujoco.mjtTrn.mjTRN_JOINT) else "no joint")
                raise ScenarioError(f"expected an actuator on joint {joint!r}, got {name!r}, which drives {target!r}",
                                    path=src, key=f"actuators[{i}]")
            key = f"actuators[{i}]"
        else:
            own = joint_actuators(base, jid) or [int(a) for a in np.flatnonzero(chain_moments(base, start_qpos, [base.jnt_dofadr[jid]]))]
            if not own:
                raise ScenarioError(f"joint {joint!r} has no actuator in {path.name}{fix}", path=src, key=f"joints[{i}]")
            aid, key = own[0], f"joints[{i}]"
        factor = command_factor(base, aid)
        if isinstance(factor, str):
            raise ScenarioError(f"actuator {actuator_label(base, aid)} on joint {joint!r} {factor}{fix}", path=src, key=key)
        out.append(aid)
    others = [int(a) for a in np.flatnonzero(on_chain) if int(a) not in out]
    if others:
        a = others[0]
        raise ScenarioError(
            f"{actuator_kind(base, a)} {actuator_label(base, a)} acts on the chain too, beside the joints' servos; the controller "
            f"would leave its ctrl at 0{fix} (and disables it)", path=src, key="joints")
    return out
