"""Servo sanity (issue 21): an installed velocity servo too stiff for its light link under
the model's explicit Euler integrator is warned of at validate (it chatters between its force
limits every step), and not under implicitfast; the summary names a servo that reached its
force limit; a soft servo against the joint's damping is warned of as a lag."""

import numpy as np

from ppc_mujoco.apps.summary import format_summary
from ppc_mujoco.arm.servo_check import euler_stability
from ppc_mujoco.cli import main
from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.simulation.prepare import prepare
from ppc_mujoco.spec.scenario import load_scenario

LIGHT = """<mujoco model="light">
  <option timestep="0.002"/>
  <default><joint axis="0 0 1" damping="{damping}"/><geom type="capsule" size="0.01" contype="0" conaffinity="0"/></default>
  <worldbody>
    <body name="link1">
      <joint name="j1"/>
      <geom fromto="0 0 0 0.3 0 0" mass="0.02"/>
      <body name="link2" pos="0.3 0 0">
        <joint name="j2"/>
        <geom fromto="0 0 0 0.2 0 0" mass="0.01"/>
        <site name="tip" pos="0.2 0 0"/>
      </body>
    </body>
  </worldbody>
  <actuator><motor joint="j1"/><motor joint="j2"/></actuator>
</mujoco>
"""

SCENARIO = """name: light
model: light.xml
end_effector: {{site: tip}}
joints: [j1, j2]
servo: {{kv: {kv}, forcerange: [-5, 5]}}
q0: [0.3, 1.5]
duration: 1.0
trajectory: {{name: paper_circle, center: start, radius: 0.01}}
controller: {{name: ppc, kinematics: mjcf, k: [1, 1], Gamma: [10, 10], phi_hat0: [0.25, 0.15]}}
bounds: {{Delta: [0.01, 0.01]}}
{extra}
"""


def write(tmp_path, kv=100, damping=0, extra=""):
    (tmp_path / "light.xml").write_text(LIGHT.format(damping=damping))
    path = tmp_path / "light.yaml"
    path.write_text(SCENARIO.format(kv=kv, extra=extra))
    return path


def test_an_explicit_euler_servo_that_chatters_is_warned_of_and_its_run_reaches_the_force_limit(tmp_path, capsys):
    path = write(tmp_path)
    assert main(["validate", str(path)]) == 0
    out = capsys.readouterr().out
    assert "warning: servo on joint" in out and "euler integrator" in out and "physics: {integrator: implicitfast}" in out
    setup = prepare(load_scenario(path))
    factor, _ = euler_stability(setup.arm, setup.scenario.q0)
    assert factor > 2.0
    result = simulate(load_scenario(path))
    tau = result.log.column("tau_acting")
    assert np.mean(np.abs(tau) >= 5.0 - 1e-9) > 0.5  # at its limits most steps: the chatter warned of
    assert "servo force limit reached at joint" in format_summary(result)


def test_implicitfast_makes_the_same_servo_stable_and_silent(tmp_path, capsys):
    """(With room in its force range: a servo that saturates is explicit again, and chatters
    under implicitfast too.)"""
    path = write(tmp_path, extra="physics: {integrator: implicitfast, forcerange: [-100, 100]}")
    assert main(["validate", str(path)]) == 0
    assert "warning" not in capsys.readouterr().out
    result = simulate(load_scenario(path))
    assert result.metrics.held.all() and "force limit reached" not in format_summary(result)


def test_a_soft_servo_against_joint_damping_is_warned_of_as_a_lag(tmp_path, capsys):
    path = write(tmp_path, kv=0.02, damping=0.01, extra="physics: {integrator: implicitfast}")
    assert main(["validate", str(path)]) == 0
    out = capsys.readouterr().out
    assert "kv 0.02 against the joint's damping 0.01 gives only 67% of the commanded speed" in out
