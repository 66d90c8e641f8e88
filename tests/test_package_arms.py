"""Arms from other projects' packages, unmodified (issue 21): the base parameters of a chain
whose offsets are not all identifiable (dm_control's Kinova Jaco arm: six hinges, a wrist),
checked against MuJoCo's own Jacobian; the run in both engines holding its bounds; the
recording (an <include> and STL meshes) checked on its own from another folder."""

import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest

from ppc_mujoco.arm.assets import STORE_DIR
from ppc_mujoco.arm.chain import chain_joints, extract_chain
from ppc_mujoco.cli import main
from ppc_mujoco.maths.kinematics import forward, jacobian, regressor
from ppc_mujoco.sinks.mcap import read_recording
from ppc_mujoco.spec.scenario import PACKAGE_PREFIX, load_scenario, model_location

from .conftest import ROOT, SCENARIOS

JACO = SCENARIOS / "jaco_arm.yaml"


def jaco_model() -> tuple[mujoco.MjModel, int]:
    path = model_location(PACKAGE_PREFIX + "dm_control/third_party/kinova/jaco_arm.xml", ROOT)
    assert path.is_file(), f"{path}: dm_control is a test dependency (pyproject: test)"
    model = mujoco.MjModel.from_xml_path(str(path))
    return model, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "wristsite")


def test_the_jaco_arms_base_parameters_give_mujocos_own_jacobian_and_site():
    """Nine offsets, of which J tells five combinations apart (an independent build of the
    regressor has rank 5): each is named by its expression, and with the model's values the
    chain's J and f are MuJoCo's at any pose."""
    model, sid = jaco_model()
    ex = extract_chain(model, sid, chain_joints(model, sid), [0, 1, 2])
    assert ex.param_names == ("L1-h3", "L2", "L3+h4+0.5*h5", "L4+0.866026*h5", "L5")
    assert ex.merged == ("L1-h3", "L3+h4+0.5*h5", "L4+0.866026*h5")
    assert "through their combination" in ex.merged_notes[1]
    data = mujoco.MjData(model)
    rng = np.random.default_rng(11)
    stacked = []
    for _ in range(12):
        q = rng.uniform(-np.pi, np.pi, 6)
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        jac = np.zeros((3, model.nv))
        mujoco.mj_jacSite(model, data, jac, None, sid)
        np.testing.assert_allclose(jacobian(ex.chain, q, ex.phi), jac, atol=1e-12)
        np.testing.assert_allclose(forward(ex.chain, q, ex.phi), data.site_xpos[sid], atol=1e-12)
        stacked.append(regressor(ex.chain, q, rng.normal(size=6)))
    assert np.linalg.matrix_rank(np.concatenate(stacked)) == 5  # every base parameter is identifiable


FLAT = """name: flat
model: {model}
joints: [shoulder, elbow, wrist]
task_axes: [x, y, z]
q0: [-0.17, 1.2, 1.06]
duration: 1.0
trajectory: {{name: circle3d, center: start, radius: 0.01}}
controller: {{name: ppc, kinematics: mjcf, k: [1, 1, 1], Gamma: [30, 30, 30], phi_hat0: [0.3, 0.3, 0.3]}}
bounds: {{Delta: [0.02, 0.02, 0.02]}}
"""


def test_a_task_axis_the_joints_cannot_move_along_is_refused_naming_task_axes(tmp_path, capsys):
    """A planar arm asked for z: named as the task axis it is (was: controller.phi_hat0, Ĵ singular)."""
    path = tmp_path / "flat.yaml"
    path.write_text(FLAT.format(model=ROOT / "models" / "three_link.xml"))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "task_axes:" in err[0] and "along task axis z" in err[0], err


#: The arms, their scenario files, and the largest max|e|/Delta each may reach.
ARMS = {"jaco_arm": 0.8, "ur5e": 0.85, "panda": 0.6}


@pytest.mark.filterwarnings("error::RuntimeWarning")  # was: 'invalid value encountered in reduce' (unlimited joints)
@pytest.mark.parametrize("engine", ["mujoco", "kinematic"])
@pytest.mark.parametrize("arm", list(ARMS))
def test_each_arm_unmodified_holds_its_bounds_and_its_recording_checks_from_another_folder(tmp_path, capsys, arm, engine):
    """dm_control's Jaco (an include, 0.25 MB of meshes: attached), robosuite's UR5e and
    Panda (31 and 38 MB: stored by hash in model-files/, copied with the recording)."""
    path = SCENARIOS / f"{arm}.yaml"
    scenario = load_scenario(path)
    before = Path(scenario.model_path).read_bytes()
    assert main(["run", str(path), "--engine", engine, "--out", str(tmp_path / "runs"), "--no-rrd", "-q"]) == 0
    rec = read_recording(tmp_path / "runs" / f"{arm}.mcap")
    ratio = np.abs(rec.steps["e_true"]).max(axis=0) / rec.steps["delta"].max(axis=0)
    assert np.all(ratio < ARMS[arm]), ratio
    assert np.all(np.isfinite(rec.steps["phi_hat"]))
    assert rec.attachment("model")[1] == before
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    shutil.copy(tmp_path / "runs" / f"{arm}.mcap", elsewhere)
    if (tmp_path / "runs" / STORE_DIR).is_dir():
        shutil.copytree(tmp_path / "runs" / STORE_DIR, elsewhere / STORE_DIR)
    capsys.readouterr()
    assert main(["check", str(elsewhere / f"{arm}.mcap")]) == 0, capsys.readouterr().err
    assert "PASS" in capsys.readouterr().out


def test_the_guide_shows_the_jaco_scenario_and_the_screenshots():
    text = (ROOT / "docs" / "your_arm.md").read_text()
    assert "```yaml\n" + JACO.read_text() + "```" in text
    for arm in ARMS:
        assert f"(arms/{arm}.png)" in text and (ROOT / "docs" / "arms" / f"{arm}.png").is_file()
