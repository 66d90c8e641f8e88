"""Equality constraints on the controlled chain (issue 21): a weld of the hand to a mocap
body, a joint coupling on a controlled joint, refused at ``validate`` in one line naming
them, or turned off by ``physics: {disable_equalities: true}`` (logged); constraints off
the chain are left alone."""

import numpy as np
import pytest

from ppc_mujoco.cli import main
from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.simulation.prepare import prepare
from ppc_mujoco.spec.scenario import load_scenario

ARM = """<mujoco model="welded">
  <option timestep="0.001" integrator="implicitfast"><flag contact="disable"/></option>
  <default><joint axis="0 0 1" armature="0.01"/><geom type="capsule" size="0.02" contype="0" conaffinity="0"/></default>
  <worldbody>
    <body name="link1">
      <joint name="shoulder"/>
      <geom fromto="0 0 0 0.5 0 0" mass="1"/>
      <body name="link2" pos="0.5 0 0">
        <joint name="elbow"/>
        <geom fromto="0 0 0 0.4 0 0" mass="0.5"/>
        <body name="hand" pos="0.4 0 0">
          <geom type="sphere" size="0.03" mass="0.1"/>
          <site name="tip"/>
          <body name="finger_a" pos="0.03 0 0"><joint name="fa" type="slide" axis="0 1 0" range="0 0.02"/><geom type="sphere" size="0.01" mass="0.01"/></body>
          <body name="finger_b" pos="0.03 0 0"><joint name="fb" type="slide" axis="0 -1 0" range="0 0.02"/><geom type="sphere" size="0.01" mass="0.01"/></body>
        </body>
      </body>
    </body>
    <body name="target" mocap="true" pos="0.5 0.5 0"><geom type="sphere" size="0.02"/></body>
  </worldbody>
  <equality>
    <weld name="grasp" body1="hand" body2="target"/>
    <joint name="fingers" joint1="fa" joint2="fb"/>
  </equality>
  <actuator>
    <velocity joint="shoulder" kv="200"/>
    <velocity joint="elbow" kv="100"/>
  </actuator>
</mujoco>
"""

SCENARIO = """name: welded
model: arm.xml
end_effector: {{site: tip}}
joints: [shoulder, elbow]
q0: [0.3, 1.5]
duration: 1.0
trajectory: {{name: paper_circle, center: start, radius: 0.02}}
controller: {{name: ppc, kinematics: mjcf, k: [1, 1], Gamma: [10, 10], phi_hat0: [0.4, 0.3]}}
bounds: {{Delta: [0.02, 0.02]}}
{extra}
"""


def write(tmp_path, extra="", xml=ARM):
    (tmp_path / "arm.xml").write_text(xml)
    path = tmp_path / "welded.yaml"
    path.write_text(SCENARIO.format(extra=extra))
    return path


def test_a_weld_of_the_hand_to_a_mocap_body_is_refused_at_validate_naming_it(tmp_path, capsys):
    assert main(["validate", str(write(tmp_path))]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert "joints: equality constraint weld 'grasp' (body 'hand' to mocap body 'target') acts on the chain" in err[0]
    assert "physics: {disable_equalities: true}" in err[0] and "'fingers'" not in err[0]  # the fingers' coupling is off the chain


def test_a_joint_coupling_on_a_controlled_joint_is_refused(tmp_path, capsys):
    xml = ARM.replace('<joint name="fingers" joint1="fa" joint2="fb"/>', '<joint name="tied" joint1="elbow" joint2="shoulder"/>')
    assert main(["validate", str(write(tmp_path, xml=xml))]) == 2
    err = capsys.readouterr().err
    assert "equality constraints weld 'grasp'" in err and "joint coupling 'tied' (joint 'elbow' to joint 'shoulder')" in err


@pytest.mark.parametrize("engine", ["mujoco"])
def test_disabled_on_request_logged_and_the_run_holds_its_bounds(tmp_path, engine):
    path = write(tmp_path, extra="physics: {disable_equalities: true}")
    setup = prepare(load_scenario(path))
    assert "weld 'grasp' (body 'hand' to mocap body 'target') acts on the chain: disabled (physics.disable_equalities)" in setup.notes
    assert not setup.arm.model.eq_active0[0] and setup.arm.model.eq_active0[1]
    result = simulate(load_scenario(path).with_engine(engine))
    assert result.success and result.metrics.held.all(), result.metrics.max_ratio
    assert np.all(result.metrics.max_ratio < 0.5)


GRIPPER = ARM.replace('<weld name="grasp" body1="hand" body2="target"/>', "").replace(
    '<joint name="fingers" joint1="fa" joint2="fb"/>', "").replace(
    "<equality>", '<tendon><fixed name="grip"><joint joint="fa" coef="1"/><joint joint="fb" coef="1"/></fixed></tendon>'
    "<equality>").replace(
    '<body name="target" mocap="true" pos="0.5 0.5 0">',
    '<body name="object" pos="0.5 0.5 0"><joint name="slide_x" type="slide" axis="1 0 0"/><geom type="sphere" size="0.02" mass="0.1"/></body>'
    '<body name="target" mocap="true" pos="0.5 0.5 0">').replace(
    '<velocity joint="elbow" kv="100"/>', '<velocity joint="elbow" kv="100"/><position tendon="grip" kp="10"/>')


def test_hold_all_holds_what_can_be_held_and_says_what_it_left(tmp_path, capsys):
    """A tendon-driven gripper: hold: all was refused ('joint 'fa' is part of a tendon');
    now the object's joint is held, the fingers left free, and validate says so."""
    path = write(tmp_path, extra="hold: all", xml=GRIPPER)
    assert main(["validate", str(path)]) == 0, capsys.readouterr().err
    out = capsys.readouterr().out
    assert "held (welded at the reference pose): 'slide_x'" in out
    assert "hold: all left 'fa' (in tendon 'grip'), 'fb' (in tendon 'grip') free" in out
    result = simulate(load_scenario(path))
    assert result.success and result.metrics.held.all(), result.metrics.max_ratio
