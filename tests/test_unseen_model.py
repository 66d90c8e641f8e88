"""A model the package has never seen, written here: tilted axes, a base offset, offsets
in every direction, different lengths, gravity. ``kinematics: mjcf`` reads it and the
adaptive law tracks a 3D path inside the bounds in both engines, without code change."""

import mujoco
import numpy as np
import pytest

from ppc_mujoco.maths.kinematics import forward
from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.spec.scenario import load_scenario

UNSEEN = """
<mujoco model="unseen">
  <compiler angle="radian"/>
  <option timestep="0.001" integrator="implicitfast"><flag contact="disable"/></option>
  <default><joint armature="0.002"/><geom type="capsule" size="0.02" contype="0" conaffinity="0"/></default>
  <worldbody>
    <body name="b1" pos="0.05 -0.02 0.2">
      <joint name="j1" axis="0 0.15 1"/>
      <geom fromto="0 0 0 0.03 0.01 0.12" mass="2"/>
      <body name="b2" pos="0.03 0.01 0.12" euler="0.2 0 0.3">
        <joint name="j2" axis="1 1 0"/>
        <geom fromto="0 0 0 0.1 -0.35 0.08" mass="0.8"/>
        <body name="b3" pos="0.1 -0.35 0.08">
          <joint name="j3" axis="0.3 1 0.2"/>
          <geom fromto="0 0 0 0.22 0.05 -0.04" mass="0.4"/>
          <site name="tool" pos="0.22 0.05 -0.04"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity joint="j1" kv="2000"/>
    <velocity joint="j2" kv="2000"/>
    <velocity joint="j3" kv="1000"/>
  </actuator>
</mujoco>
"""

Q0 = [0.4, -0.5, 1.2]


@pytest.fixture(scope="module")
def scenario_path(tmp_path_factory):
    d = tmp_path_factory.mktemp("unseen")
    (d / "unseen.xml").write_text(UNSEEN)
    model = mujoco.MjModel.from_xml_string(UNSEEN)
    data = mujoco.MjData(model)
    data.qpos[:] = Q0
    mujoco.mj_kinematics(model, data)
    x0 = data.site_xpos[0]
    (d / "unseen.yaml").write_text(f"""
name: unseen
model: unseen.xml
site: tool
joints: [j1, j2, j3]
task_axes: [x, y, z]
q0: {Q0}
duration: 2.0
trajectory: {{name: circle3d, center: {[round(float(v), 4) for v in x0]}, normal: [0.2, -0.4, 1.0], radius: 0.05, omega: 2.0}}
controller:
  name: ppc
  kinematics: mjcf
  k: [1.0, 1.0, 1.0]
  Gamma: [20.0, 20.0, 20.0, 20.0, 20.0]
  phi_hat0: [0.2, 0.2, 0.2, 0.2, 0.2]
bounds: {{Delta: [0.02, 0.02, 0.02]}}
""")
    return d / "unseen.yaml"


@pytest.mark.parametrize("engine", ["kinematic", "mujoco"])
def test_unseen_model_runs_inside_its_bounds(scenario_path, engine):
    r = simulate(load_scenario(scenario_path).with_engine(engine))
    assert r.success, r.message
    setup = r.setup
    # every offset of the chain that can affect J is a parameter; the rest are reported
    assert len(setup.param_names) == 5, setup.param_names
    assert any(note.startswith("base = ") for note in setup.unidentifiable)
    e = r.log.column("e")
    assert np.all(np.abs(e) < 0.02), np.abs(e).max(axis=0)
    assert np.all(r.metrics.held)
    if engine == "kinematic":
        assert np.diff(r.log.column("lyapunov")).max() < 1e-8
        assert r.metrics.v_max_rise < 1e-8
        # the chain's f with the model's lengths is MuJoCo's site, all along the run
        chain, phi, q = setup.kinematics.chain, setup.phi_true, r.log.column("q")
        fk = np.array([forward(chain, q[k], phi) for k in range(len(q))])
        np.testing.assert_allclose(fk, r.log.column("x"), atol=1e-12)
