"""A third-party MJCF, unmodified (issue 14): each new scenario key read back from the compiled
model (servo installation, a body's point as the end effector, a keyframe start, held joints,
a trajectory placed relative to the start, the model's own options and their overrides), the
refusals, the geared servo, and the controller-model check of issue 14's reproduction."""

import dataclasses
import json
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml

from ppc_mujoco.arm.model import load_arm
from ppc_mujoco.arm.servo import DISABLED_GROUP
from ppc_mujoco.cli import main
from ppc_mujoco.errors import ScenarioError
from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.simulation.prepare import ResolvedScenario, prepare
from ppc_mujoco.sinks.mcap import McapSink, read_recording
from ppc_mujoco.spec.scenario import control_steps, load_scenario, loads_scenario

from .conftest import ROOT, SCENARIOS, read_generic

#: An arm as a robot package might ship it: a free base, position servos, a hand body with no
#: site and a gripper finger on it, a target on two slide joints, its own timestep, a keyframe.
ARM = """
<mujoco model="bring_your_own">
  <compiler angle="radian"/>
  <option timestep="0.002" integrator="implicitfast"/>
  <worldbody>
    <body name="base" pos="0 0 0.1">
      <freejoint name="base_free"/>
      <geom type="box" size="0.05 0.05 0.05" mass="2"/>
      <body name="link1">
        <joint name="j1" axis="0 0 1" damping="0.1"/>
        <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="0.5"/>
        <body name="link2" pos="0.3 0 0">
          <joint name="j2" axis="0 0 1" damping="0.1"/>
          <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.02" mass="0.3"/>
          <body name="hand" pos="0.25 0 0" euler="0 0 0.4">
            <geom type="sphere" size="0.02" mass="0.1"/>
            <body name="finger" pos="0.03 0 0">
              <joint name="finger" type="slide" axis="0 1 0" range="0 0.02"/>
              <geom type="box" size="0.01 0.005 0.01" mass="0.02"/>
            </body>
          </body>
        </body>
      </body>
    </body>
    <body name="target" pos="0.4 0.3 0.1">
      <joint name="tx" type="slide" axis="1 0 0"/>
      <joint name="ty" type="slide" axis="0 1 0"/>
      <geom type="sphere" size="0.02" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
  <tendon>
    <fixed name="coupling"><joint joint="j1" coef="1"/><joint joint="j2" coef="0.5"/></fixed>
  </tendon>
  <actuator>
    <position name="p1" joint="j1" kp="50"/>
    <motor name="grip" joint="finger" ctrlrange="-1 1"/>
    <motor name="coupled" tendon="coupling"/>
  </actuator>
  <keyframe>
    <key name="home" qpos="0.02 -0.01 0.1 1 0 0 0  0.3 1.6  0.01  0.05 -0.02" ctrl="0.3 0 0"/>
  </keyframe>
</mujoco>
"""

SCENARIO = """
name: byo
model: arm.xml
end_effector: {body: hand, offset: [0.05, 0.01, 0.0]}
joints: [j1, j2]
servo: {kv: [20, 10], forcerange: [-5, 5], ctrlrange: [[-2, 2], [-3, 3]]}
hold: [base_free]
q0: home
duration: 1.0
trajectory: {name: paper_circle, center: "start + [0.01, -0.01]", radius: 0.05, rate: 1.0, omega: 3.14159}
controller: {name: ppc, kinematics: mjcf, k: [1, 1], Gamma: [10, 10], phi_hat0: [0.25, 0.25]}
bounds: {Delta: [0.03, 0.03]}
"""


@pytest.fixture
def arm_dir(tmp_path):
    (tmp_path / "arm.xml").write_text(ARM)
    return tmp_path


def scenario(arm_dir, **changes):
    """The scenario with top-level keys replaced (``None`` removes one)."""
    data = yaml.safe_load(SCENARIO)
    for key, value in changes.items():
        if value is None:
            data.pop(key, None)
        else:
            data[key] = value
    text = yaml.safe_dump(data, sort_keys=False)
    return loads_scenario(text, path=arm_dir / "byo.yaml")


def error_of(arm_dir, **changes) -> str:
    with pytest.raises(ScenarioError) as exc:
        prepare(scenario(arm_dir, **changes))
    return str(exc.value)


def test_a_held_base_does_not_start_colliding_with_its_first_link(arm_dir):
    # Holding base_free welds the base to the world, and MuJoCo's parent filter never applies
    # to the world: without the <exclude> the hold adds, link1's capsule (inside the base box)
    # collides with the base, 7 cm deep (one contact on MuJoCo 4.0, two on 4.2).
    setup = prepare(scenario(arm_dir))
    m = setup.arm.model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home"))
    mujoco.mj_forward(m, d)
    bodies = {frozenset(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(m.geom_bodyid[g])) for g in (c.geom1, c.geom2))
              for c in d.contact[:d.ncon]}
    assert frozenset({"base", "link1"}) not in bodies, bodies
    assert any("'base' and 'link1' excluded" in note for note in setup.notes), setup.notes


def test_servo_installation_read_back_from_the_compiled_model(arm_dir):
    base = mujoco.MjModel.from_xml_string(ARM)
    setup = prepare(scenario(arm_dir))
    arm, m = setup.arm, setup.arm.model
    # j1: its position servo changed into a velocity servo; j2 had none: one added
    p1, added = arm.actuator_ids
    assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, p1) == "p1"
    assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, added) == "j2_velocity_servo"
    for a, kv, ctrl in ((p1, 20, [-2, 2]), (added, 10, [-3, 3])):
        assert m.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED and m.actuator_gainprm[a, 0] == kv
        assert m.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_AFFINE
        np.testing.assert_array_equal(m.actuator_biasprm[a, :3], [0, 0, -kv])
        np.testing.assert_array_equal(m.actuator_gear[a], [1, 0, 0, 0, 0, 0])
        assert m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
        np.testing.assert_array_equal(m.actuator_forcerange[a], [-5, 5])
        np.testing.assert_array_equal(m.actuator_ctrlrange[a], ctrl)
        assert m.actuator_forcelimited[a] and m.actuator_ctrllimited[a]
    np.testing.assert_array_equal(arm.ctrl_per_u, [1, 1])
    # the tendon motor acting on the chain is disabled; the gripper's motor, off the chain, is left alone
    coupled = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, "coupled")
    grip = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, "grip")
    assert m.actuator_group[coupled] == DISABLED_GROUP and m.opt.disableactuator & (1 << DISABLED_GROUP)
    assert m.actuator_group[grip] == 0 and m.nu == base.nu + 1
    data = mujoco.MjData(m)
    data.ctrl[:] = 1.0
    mujoco.mj_forward(m, data)
    assert data.actuator_force[coupled] == 0 and data.actuator_force[grip] == 1.0
    # the keyframe's controls grew by the added servo
    assert m.key_ctrl.shape == (1, base.nu + 1)
    notes = "\n".join(setup.notes)
    for words in ("joint 'j1': position servo 'p1' (gear 1) replaced by a velocity servo, kv 20, gear 1",
                  "joint 'j2': had no actuator; velocity servo 'j2_velocity_servo' added, kv 10",
                  "motor 'coupled' acts on the chain: disabled"):
        assert words in notes, notes


def test_body_end_effector_is_the_body_position_plus_the_offset_in_its_frame(arm_dir):
    arm = load_arm(scenario(arm_dir))
    m = arm.model
    hand = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "hand")
    data = mujoco.MjData(m)
    rng = np.random.default_rng(5)
    for _ in range(5):
        data.qpos[arm.qpos_adr] = rng.uniform(-np.pi, np.pi, 2)
        mujoco.mj_kinematics(m, data)
        want = data.xpos[hand] + data.xmat[hand].reshape(3, 3) @ [0.05, 0.01, 0.0]
        np.testing.assert_allclose(data.site_xpos[arm.site_id], want, atol=1e-15)
    # and the chain read from the model ends there: L2 = |(0.25, 0) + R(0.4) (0.05, 0.01)|
    setup = prepare(scenario(arm_dir))
    tip = np.array([0.25, 0.0]) + np.array([[np.cos(0.4), -np.sin(0.4)], [np.sin(0.4), np.cos(0.4)]]) @ [0.05, 0.01]
    assert setup.param_names == ("L1", "L2")
    np.testing.assert_allclose(setup.phi_true, [0.3, np.linalg.norm(tip)], atol=1e-12)


def test_keyframe_start_and_held_joints(arm_dir):
    setup = prepare(scenario(arm_dir))
    s, arm = setup.scenario, setup.arm
    np.testing.assert_array_equal(s.q0, [0.3, 1.6])
    assert arm.keyframe == 0
    m = arm.model
    # the free base is held: gone from the model, its body welded at the keyframe's pose
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "base_free") < 0 and m.nq == 2 + 1 + 2
    data = mujoco.MjData(m)
    arm.reset(data, s.q0)
    mujoco.mj_kinematics(m, data)
    np.testing.assert_allclose(data.xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "base")], [0.02, -0.01, 0.1], atol=1e-15)
    # the other joints start where the keyframe has them, and the run starts at rest at t = 0
    for name, value in (("finger", 0.01), ("tx", 0.05), ("ty", -0.02)):
        assert data.qpos[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)]] == value
    assert data.time == 0 and not data.qvel.any()
    # no q0: the first keyframe; a keyframe that does not exist is named with the ones that do
    np.testing.assert_array_equal(prepare(scenario(arm_dir, q0=None)).scenario.q0, [0.3, 1.6])
    assert "q0: no keyframe 'hom' in arm.xml; did you mean 'home'? (keyframes there: home)" in error_of(arm_dir, q0="hom")
    assert scenario(arm_dir).q0 is None  # the file gives none: only the prepared scenario has it


def test_trajectory_centre_relative_to_the_start(arm_dir):
    setup = prepare(scenario(arm_dir))
    x0 = setup.x0
    np.testing.assert_allclose(setup.scenario.trajectory.center, x0 + [0.01, -0.01], atol=1e-15)
    np.testing.assert_allclose(setup.scenario.trajectory.evaluate(0.0)[0], x0 + [0.01, -0.01], atol=1e-15)
    same = prepare(scenario(arm_dir, trajectory={"name": "point", "position": "start"}))
    np.testing.assert_allclose(same.scenario.trajectory.position, x0, atol=1e-15)
    with pytest.raises(ScenarioError, match=r"trajectory.center: expected 2 offsets \(one per task axis\), got 3"):
        scenario(arm_dir, trajectory={"name": "circle", "center": "start + [0, 0, 1]"})
    with pytest.raises(ScenarioError, match=r"trajectory.radius: only a point can be relative to the start \(center\)"):
        scenario(arm_dir, trajectory={"name": "circle", "center": [0, 0], "radius": "start"})


def test_model_options_respected_or_overridden_and_logged(arm_dir, tmp_path):
    setup = prepare(scenario(arm_dir))
    assert setup.scenario.timestep == 0.002 and setup.scenario.control_period == 0.002  # the model's
    assert setup.arm.model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert not any("option" in n for n in setup.notes)
    over = prepare(scenario(arm_dir, timestep=0.001, control_period=0.004,
                            physics={"integrator": "euler", "gravity": [0, 0, -1.62], "contacts": False}))
    m = over.arm.model
    assert (m.opt.timestep, m.opt.integrator) == (0.001, mujoco.mjtIntegrator.mjINT_EULER) and over.scenario.substeps == 4
    np.testing.assert_array_equal(m.opt.gravity, [0, 0, -1.62])
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    notes = "\n".join(over.notes)
    assert "option timestep: 0.001 (overridden; the model's: 0.002)" in notes and "option integrator: euler" in notes
    # logged in the recording
    out = tmp_path / "over.mcap"
    simulate(over.with_duration(0.02), sinks=[McapSink(out)], keep_log=False)
    meta = read_generic(out)[2]["ppc_mujoco"]
    assert json.loads(meta["model_options"]) == {"timestep": 0.001, "integrator": "euler", "gravity": [0, 0, -1.62], "contacts": False}
    assert meta["options_overridden"] == "timestep,integrator,gravity,contacts"
    assert "position servo 'p1'" in meta["model_notes"]
    # a control period that is not a whole number of the model's steps: said why, and what would do
    message = error_of(arm_dir, control_period=0.003)
    assert ("control_period: expected a whole multiple of the model's timestep (<option timestep> of arm.xml) (0.002 s), "
            "got 0.003 s (1.5 x timestep): u is held over whole physics steps; use e.g. 0.002 or 0.004 s "
            "(or give timestep: to override the model's)") in message, message


@pytest.mark.parametrize("changes, key, words", [
    ({"hold": None}, "joints", "joint 'base_free' (free) on the chain from the world to the end effector (body 'hand' + "
                               "[0.05, 0.01, 0] in its frame) is not controlled: a passive joint there moves x without the "
                               "controller knowing; add it to joints (with a servo) or hold it (hold: [base_free])"),
    ({"hold": ["base_free", "tx"]}, "hold", "body 'target' has joints that are held and others that are not ('ty')"),
    ({"hold": ["nope"]}, "hold[0]", "no joint 'nope' in arm.xml"),
    ({"end_effector": {"body": "hnd"}}, "end_effector.body", "no body 'hnd' in arm.xml; did you mean 'hand'?"),
    ({"end_effector": {"site": "tip"}}, "end_effector.site",
     "no site 'tip' in arm.xml (sites there: none); a point of a body can be the end effector: end_effector: {body: NAME}"),
    ({"end_effector": None}, "site", "no site 'end_effector' in arm.xml"),
    ({"servo": None}, "joints[0]", "actuator 'p1' on joint 'j1' is a position servo, not a velocity servo (a kinematic "
                                   "controller commands joint velocity); a servo: block (servo: {kv: ...}) installs a velocity servo"),
    ({"servo": {"kv": [1, 2, 3]}}, "servo.kv", "3 values for 2 joints"),
    ({"joints": ["j1", "j2", "finger"], "controller": {"name": "ppc_redundant", "kinematics": "mjcf", "k": [1, 1],
      "Gamma": [1, 1], "phi_hat0": [0.25, 0.25]}, "q0": [0.3, 1.6, 0.0], "servo": {"kv": 10}},
     "controller.kinematics", "joints not on the chain to body 'hand' + [0.05, 0.01, 0] in its frame: finger"),
    ({"end_effector": {"body": "target"}, "hold": ["base_free", "tx", "ty"]}, "controller.kinematics",  # was: site 'ppc_end_effector'
     "the chain world -> body 'target': joints not on the chain to body 'target': j1, j2"),
])
def test_what_cannot_be_done_is_refused_in_one_line_naming_the_key(arm_dir, changes, key, words):
    message = error_of(arm_dir, **changes)
    assert message.startswith(f"{arm_dir / 'byo.yaml'}: {key}: ") and words in message, message
    assert "\n" not in message


@pytest.mark.parametrize("engine", ["mujoco", "kinematic"])
def test_the_arm_runs_inside_its_bounds(arm_dir, engine):
    r = simulate(scenario(arm_dir, engine=engine))
    assert r.success and r.metrics.held.all(), r.metrics.max_ratio
    assert r.log.column("e_true").shape == (500, 2)


# -- the velocity servo's transmission factor -----------------------------------------------------

def geared(tmp_path, servo: str):
    xml = (ROOT / "models" / "two_link.xml").read_text()
    old = '<velocity name="elbow_servo" joint="elbow" kv="600"/>'
    assert old in xml
    (tmp_path / "geared.xml").write_text(xml.replace(old, servo))
    text = (SCENARIOS / "paper.yaml").read_text().replace("../models/two_link.xml", "geared.xml")
    return loads_scenario(text.replace("duration: 20.0", "duration: 2.0"), path=tmp_path / "geared.yaml")


@pytest.mark.parametrize("servo", ['<velocity name="elbow_servo" joint="elbow" kv="150" gear="2"/>',
                                   '<general name="elbow_servo" joint="elbow" gainprm="300" biastype="affine" biasprm="0 0 -600"/>'],
                         ids=["gear 2, kv 150", "gain 300, bias -600"])
def test_a_geared_servo_gives_the_same_run_as_gear_one(tmp_path, servo):
    """kv g² at the joint is the same servo as gear 1 with that kv; ctrl = (b g / a) u makes u the
    joint velocity (before: the elbow moved at u/2, silently)."""
    reference = simulate(dataclasses.replace(load_scenario(SCENARIOS / "paper.yaml"), duration=2.0))
    r = simulate(geared(tmp_path, servo))
    np.testing.assert_array_equal(r.setup.arm.ctrl_per_u, [1, 2])
    for name in ("q", "qdot", "e", "u", "phi_hat", "tau_servo", "tau_acting"):
        np.testing.assert_allclose(r.log.column(name), reference.log.column(name), rtol=0, atol=1e-12, err_msg=name)
    assert any("ctrl = 2 u" in n for n in r.setup.notes)


def test_a_servo_through_a_tendon_is_refused_in_one_line(tmp_path):
    text = ('<tendon><fixed name="t"><joint joint="elbow" coef="1"/></fixed></tendon>\n  <actuator>\n'
            '    <velocity name="shoulder_servo" joint="shoulder" kv="2000"/>\n    <velocity name="elbow_servo" tendon="t" kv="600"/>')
    xml = (ROOT / "models" / "two_link.xml").read_text()
    xml = xml.replace('<actuator>\n    <velocity name="shoulder_servo" joint="shoulder" kv="2000"/>\n'
                      '    <velocity name="elbow_servo" joint="elbow" kv="600"/>', text)
    (tmp_path / "geared.xml").write_text(xml)
    text = (SCENARIOS / "paper.yaml").read_text().replace("../models/two_link.xml", "geared.xml")
    with pytest.raises(ScenarioError, match="joints\\[1\\]: actuator 'elbow_servo' on joint 'elbow' drives its joint through a tendon "
                       "transmission, which a joint velocity cannot command exactly; a servo: block"):
        prepare(loads_scenario(text, path=tmp_path / "geared.yaml"))


# -- the controller against the arm (issue 14's reproduction) -----------------------------------------

def test_square_controller_on_the_redundant_arm_is_refused_by_validate_and_run(tmp_path, capsys):
    data = yaml.safe_load((SCENARIOS / "three_link_redundant.yaml").read_text())
    data["model"] = str(ROOT / "models" / "three_link.xml")
    data["controller"]["name"] = "ppc"
    for key in ("null_space", "null_gain"):
        del data["controller"][key]
    path = tmp_path / "redundant_ppc.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    want = (f"ppc-mujoco: error: {path}: controller.name: 'ppc' needs as many joints as task axes (a square Ĵ), "
            "got 3 joints for 2 task axes; for a redundant arm use ppc_redundant")
    assert main(["validate", str(path)]) == 2
    assert capsys.readouterr().err.strip() == want
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "-q"]) == 2
    assert capsys.readouterr().err.strip() == want
    assert not (tmp_path / "out").exists()


def test_the_reverse_redundant_controller_on_a_square_arm_is_refused(tmp_path, capsys):
    text = (SCENARIOS / "paper.yaml").read_text().replace("../models/two_link.xml", str(ROOT / "models" / "two_link.xml"))
    path = tmp_path / "square.yaml"
    path.write_text(text.replace("  name: ppc ", "  name: ppc_redundant "))
    assert main(["validate", str(path)]) == 2
    assert capsys.readouterr().err.strip().endswith(
        "controller.name: 'ppc_redundant' is for redundant arms (more joints than task axes), got 2 joints for 2 task axes; use ppc")


def test_values_from_the_model_are_resolved_once_by_prepare(arm_dir):
    s = scenario(arm_dir)  # what the file asked: no timestep, no q0, the centre relative to the start
    assert s.timestep is None and s.control_period is None and s.q0 is None
    assert [key for key, _ in s.trajectory_from_start] == ["center"]
    setup = prepare(s)
    r = setup.scenario
    assert isinstance(r, ResolvedScenario) and r.timestep == r.control_period == setup.arm.model.opt.timestep
    np.testing.assert_array_equal(r.q0, setup.arm.start_q0())
    assert r.n_steps == control_steps(s.duration, r.control_period) and r.substeps == 1
    np.testing.assert_allclose(r.trajectory.center, setup.x0 + np.asarray(s.trajectory_from_start[0][1] or 0.0))
    assert s.key_values() == {k: getattr(r, k) for k in s.key_values()}  # the file's keys handed on as they are


# -- the guide: gymnasium's reacher.xml, unmodified (docs/your_arm.md) -----------------------------------

GUIDE = ROOT / "docs" / "your_arm.md"
REACHER = SCENARIOS / "reacher.yaml"


def test_the_guide_shows_the_shipped_scenario():
    text = GUIDE.read_text()
    assert "```yaml\n" + REACHER.read_text() + "```" in text


def test_the_guides_arm_unmodified_validates_runs_inside_its_bounds_in_both_engines_and_passes_check(tmp_path, capsys):
    import gymnasium  # a test dependency (pyproject: test), imported only here

    xml = Path(gymnasium.__file__).parent / "envs" / "mujoco" / "assets" / "reacher.xml"
    before = xml.read_bytes()
    assert main(["validate", str(REACHER)]) == 0
    assert "motor #0 (gear 200) replaced by a velocity servo" in capsys.readouterr().out
    steps = {}
    for engine in ("mujoco", "kinematic"):
        assert main(["run", str(REACHER), "--engine", engine, "--out", str(tmp_path), "--suffix-engine", "--no-rrd", "-q"]) == 0
        rec = read_recording(tmp_path / f"reacher_{engine}.mcap")
        steps[engine] = rec.steps
        ratio = np.abs(rec.steps["e_true"]).max(axis=0) / rec.steps["delta"].max(axis=0)
        assert rec.n_steps == 2000 and np.all(ratio < 0.7), ratio
        np.testing.assert_allclose(rec.steps["phi_hat"][-1], [0.1, 0.11], atol=0.003)
        assert rec.attachment("model")[1] == before  # the file as gymnasium ships it
    gap = np.abs(steps["mujoco"]["x_true"] - steps["kinematic"]["x_true"]).max(axis=0)
    assert np.all(gap < 2e-4), gap  # m, 2 % of the bound
    assert main(["check", str(tmp_path / "reacher_mujoco.mcap")]) == 0
    assert xml.read_bytes() == before
