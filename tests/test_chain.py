"""Kinematics read from the MJCF (kinematics: mjcf): eq. 26 for the paper's arm, finite
differences and MuJoCo's own forward kinematics for every shipped model, and the
identifiability report."""

from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml

from ppc_mujoco.apps.summary import format_summary
from ppc_mujoco.arm.chain import chain_joints, extract_chain
from ppc_mujoco.errors import ModelError
from ppc_mujoco.maths.kinematics import forward, jacobian, regressor
from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.spec.scenario import parse_scenario

ROOT = Path(__file__).resolve().parent.parent
MODELS = sorted((ROOT / "models").glob("*.xml"))
AXES = {"x": 0, "y": 1, "z": 2}


def chain_of(model, site="end_effector", task_axes=(0, 1, 2)):
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
    return extract_chain(model, sid, chain_joints(model, sid), task_axes), sid


def planar(model) -> bool:
    """All hinge axes along z: the task is the x-y plane (as the shipped scenarios use)."""
    return bool(np.allclose(np.abs(model.jnt_axis[:, 2]), 1.0))


def numeric_jacobian(chain, q, phi, h=1e-6):
    """∂f/∂q by central differences at one configuration ``q (n,)``."""
    cols = []
    for j in range(len(q)):
        dq = np.zeros_like(q)
        dq[j] = h
        cols.append((forward(chain, q + dq, phi) - forward(chain, q - dq, phi)) / (2 * h))
    return np.stack(cols, axis=-1)


def n_joints(chain) -> int:
    return chain.axes.shape[0]


def test_two_link_reduces_to_eq_26():
    model = mujoco.MjModel.from_xml_path(str(ROOT / "models" / "two_link.xml"))
    ex, _ = chain_of(model, task_axes=(0, 1))
    kin = ex.chain
    assert ex.param_names == ("L1", "L2")
    np.testing.assert_allclose(ex.phi, [0.6, 0.4], atol=1e-15)
    assert ex.unidentifiable == ()
    rng = np.random.default_rng(7)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 2)
        u = rng.normal(size=2)
        s1, c1, s12, c12 = np.sin(q[0]), np.cos(q[0]), np.sin(q.sum()), np.cos(q.sum())
        eq26 = [[-s1 * u[0], -s12 * (u[0] + u[1])], [c1 * u[0], c12 * (u[0] + u[1])]]
        np.testing.assert_allclose(regressor(kin, q, u), eq26, rtol=1e-14, atol=1e-15)
        l1, l2 = rng.uniform(0.1, 1.0, 2)
        eq24 = [[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]]
        np.testing.assert_allclose(jacobian(kin, q, np.array([l1, l2])), eq24, rtol=1e-14, atol=1e-15)


@pytest.mark.parametrize("path", MODELS, ids=lambda p: p.name)
def test_every_shipped_model_against_finite_differences_and_mujoco(path):
    model = mujoco.MjModel.from_xml_path(str(path))
    ex, sid = chain_of(model, task_axes=(0, 1) if planar(model) else (0, 1, 2))
    kin = ex.chain
    rng = np.random.default_rng(1)
    q = rng.uniform(-np.pi, np.pi, (16, n_joints(kin)))
    phi = ex.phi * rng.uniform(0.5, 1.5, (16, len(ex.param_names)))
    zeta = rng.normal(size=q.shape)
    for i in range(len(q)):
        # J = ∂f/∂q for any φ
        np.testing.assert_allclose(jacobian(kin, q[i], phi[i]), numeric_jacobian(kin, q[i], phi[i]), atol=1e-8)
        # eq. 3: J(q; φ) ζ = W(q, ζ) φ (hinge chains)
        np.testing.assert_allclose(jacobian(kin, q[i], phi[i]) @ zeta[i], regressor(kin, q[i], zeta[i]) @ phi[i], atol=1e-12)
    # with the model's φ, f is MuJoCo's own site position
    data = mujoco.MjData(model)
    for qi in q[:5]:
        data.qpos[:] = qi
        mujoco.mj_kinematics(model, data)
        np.testing.assert_allclose(forward(kin, qi, ex.phi), data.site_xpos[sid, kin.task_axes], atol=1e-12)


def test_three_dof_reports_the_shoulder_height_as_unidentifiable():
    model = mujoco.MjModel.from_xml_path(str(ROOT / "models" / "three_dof_arm.xml"))
    ex, _ = chain_of(model)
    assert ex.param_names == ("L2", "L3")
    np.testing.assert_allclose(ex.phi, [0.5, 0.4])
    assert ex.unidentifiable == (("h1", pytest.approx(0.3)),)
    assert "h1 = 0.3 m: cannot affect J" in ex.notes[0]


OFFSET_ARM = """
<mujoco>
  <worldbody>
    <body pos="0.1 -0.2 0.25">
      <joint name="a" axis="0 0 1"/>
      <geom size="0.02"/>
      <body pos="0.5 0 0.1">
        <joint name="b" axis="0 0 1"/>
        <geom size="0.02"/>
        <site name="end_effector" pos="0.3 0 -0.05"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_offsets_that_cannot_affect_the_planar_task_are_reported_not_estimated():
    model = mujoco.MjModel.from_xml_string(OFFSET_ARM)
    ex, sid = chain_of(model, task_axes=(0, 1))
    names = dict(ex.unidentifiable)
    # the base (0.1, -0.2, 0.25) and the heights along the hinge axes do not enter J
    assert set(names) == {"base", "h1", "h2"}
    np.testing.assert_allclose([names["base"], names["h1"], names["h2"]], [np.sqrt(0.01 + 0.04 + 0.0625), 0.1, 0.05])
    assert ex.param_names == ("L1", "L2")
    np.testing.assert_allclose(ex.phi, [0.5, 0.3])
    # f still places the site where MuJoCo does (the constant parts at the model's values)
    data = mujoco.MjData(model)
    data.qpos[:] = [0.4, -1.0]
    mujoco.mj_kinematics(model, data)
    np.testing.assert_allclose(forward(ex.chain, np.array([0.4, -1.0]), ex.phi), data.site_xpos[sid, :2], atol=1e-12)


DEPENDENT_ARM = """
<mujoco>
  <worldbody>
    <body>
      <joint name="turn" axis="0 0 1"/>
      <geom size="0.02"/>
      <body pos="0.5 0 0">
        <joint name="extend" type="slide" axis="1 0 0"/>
        <geom size="0.02"/>
        <site name="end_effector" pos="0.3 0 0"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


SUM_ARM = """
<mujoco>
  <worldbody>
    <body>
      <joint name="shoulder" axis="0 0 1"/>
      <geom size="0.02"/>
      <body pos="0.3 0 0">
        <joint name="elbow" axis="0 0 1"/>
        <geom size="0.02"/>
        <body pos="0.2 0 0">
          <joint name="extend" type="slide" axis="1 0 0"/>
          <geom size="0.02"/>
          <site name="end_effector" pos="0.1 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.mark.parametrize("xml, names, phi", [(DEPENDENT_ARM, ("L1+h2",), [0.8]), (SUM_ARM, ("L1", "L2+h3"), [0.3, 0.3])],
                         ids=["L1+h2", "L2+h3"])
def test_offsets_that_cannot_be_told_apart_are_estimated_as_their_sum(xml, names, phi):
    """Only the sum of an offset and the next one along the same direction enters J (was refused)."""
    model = mujoco.MjModel.from_xml_string(xml)
    ex, sid = chain_of(model, task_axes=(0, 1))
    assert ex.param_names == names and ex.merged == (names[-1],)
    np.testing.assert_allclose(ex.phi, phi, atol=1e-15)
    assert "enter J only through their sum" in ex.merged_notes[0]
    rng = np.random.default_rng(3)
    data = mujoco.MjData(model)
    for _ in range(8):
        q = rng.uniform(-1.5, 1.5, model.nq)
        zeta = rng.normal(size=model.nq)
        phis = ex.phi * rng.uniform(0.5, 1.5, len(phi))
        np.testing.assert_allclose(jacobian(ex.chain, q, phis), numeric_jacobian(ex.chain, q, phis), atol=1e-8)
        # with a slide joint, J(φa) ζ − J(φb) ζ = W(q, ζ)(φa − φb)
        dj = (jacobian(ex.chain, q, phis) - jacobian(ex.chain, q, ex.phi)) @ zeta
        np.testing.assert_allclose(dj, regressor(ex.chain, q, zeta) @ (phis - ex.phi), atol=1e-12)
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        np.testing.assert_allclose(forward(ex.chain, q, ex.phi), data.site_xpos[sid, :2], atol=1e-12)


SLIDE_ARM = """
<mujoco>
  <worldbody>
    <body pos="0 0 0.1">
      <joint name="turn" axis="0 0 1"/>
      <geom size="0.02"/>
      <body pos="0.4 0 0">
        <joint name="extend" type="slide" axis="0 1 0" ref="0.05"/>
        <geom size="0.02"/>
        <body pos="0 0.2 0" euler="0.3 0 0">
          <joint name="wrist" axis="0 0 1"/>
          <geom size="0.02"/>
          <site name="end_effector" pos="0.25 0.05 0"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_slide_joints_give_the_parameter_difference_identity():
    model = mujoco.MjModel.from_xml_string(SLIDE_ARM)
    ex, sid = chain_of(model, task_axes=(0, 1, 2))
    kin = ex.chain
    rng = np.random.default_rng(2)
    q = rng.uniform(-1, 1, (8, 3))
    phi_a, phi_b = ex.phi * rng.uniform(0.5, 1.5, (2, 8, len(ex.param_names)))
    zeta = rng.normal(size=q.shape)
    for i in range(len(q)):
        np.testing.assert_allclose(jacobian(kin, q[i], phi_a[i]), numeric_jacobian(kin, q[i], phi_a[i]), atol=1e-8)
        dj = (jacobian(kin, q[i], phi_a[i]) - jacobian(kin, q[i], phi_b[i])) @ zeta[i]
        np.testing.assert_allclose(dj, regressor(kin, q[i], zeta[i]) @ (phi_a[i] - phi_b[i]), atol=1e-12)
    data = mujoco.MjData(model)
    data.qpos[:] = q[0]
    mujoco.mj_kinematics(model, data)
    np.testing.assert_allclose(forward(kin, q[0], ex.phi), data.site_xpos[sid], atol=1e-12)


def test_uncontrolled_joint_on_the_chain_is_refused():
    model = mujoco.MjModel.from_xml_path(str(ROOT / "models" / "two_link.xml"))
    with pytest.raises(ModelError, match="uncontrolled joints on the chain: elbow"):
        extract_chain(model, 0, [0], (0, 1))


@pytest.mark.parametrize("engine", ["kinematic", "mujoco"])
def test_three_dof_scenario_holds_its_bounds(engine, tmp_path):
    path = ROOT / "scenarios" / "three_dof.yaml"
    data = yaml.safe_load(path.read_text())
    data["duration"] = 3.0
    r = simulate(parse_scenario(data, path=path).with_engine(engine))
    assert r.success
    e = r.log.column("e_true")
    assert e.shape == (3000, 3) and np.all(np.abs(e) < 0.02), np.abs(e).max(axis=0)
    assert r.setup.param_names == ("L2", "L3")
    assert "h1 = 0.3 m: cannot affect J" in format_summary(r)
    if engine == "kinematic":
        assert np.diff(r.log.column("lyapunov")).max() < 1e-8
