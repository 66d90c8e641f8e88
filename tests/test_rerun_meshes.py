"""Meshes in the Rerun view (issue 21): a mesh geom is drawn as its compiled mesh (MuJoCo's
vertices and faces, in its body's frame, logged static once, posed per step by the body's
transform); body names with spaces make one entity-path part each (no Rerun warning)."""

import shutil
import subprocess

import mujoco
import numpy as np
import pytest
import yaml

from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.sinks.rerun import RerunSink, mesh_of, visible_mesh
from ppc_mujoco.spec.scenario import PACKAGE_PREFIX, load_scenario, loads_scenario, model_location

from .conftest import ROOT, SCENARIOS
from .test_package_arms import jaco_model


def test_a_mesh_in_its_body_frame_lands_where_mujoco_puts_the_geom():
    model, _ = jaco_model()
    data = mujoco.MjData(model)
    data.qpos[:] = np.random.default_rng(2).uniform(-2, 2, model.nq)
    mujoco.mj_kinematics(model, data)
    meshes = [g for g in range(model.ngeom) if int(model.geom_type[g]) == int(mujoco.mjtGeom.mjGEOM_MESH)]
    assert len(meshes) == 6 and all(visible_mesh(model, g) for g in meshes)
    for g in meshes:
        mesh = mesh_of(model, g)
        verts = np.stack(mesh.vertex_positions.as_arrow_array().to_numpy(zero_copy_only=False)).astype(float)
        mid = int(model.geom_dataid[g])
        local = model.mesh_vert[model.mesh_vertadr[mid]:model.mesh_vertadr[mid] + model.mesh_vertnum[mid]]
        b = int(model.geom_bodyid[g])
        world_from_body = verts @ data.xmat[b].reshape(3, 3).T + data.xpos[b]
        world_from_geom = local @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g]
        np.testing.assert_allclose(world_from_body, world_from_geom, atol=1e-6)
        assert len(mesh.triangle_indices.as_arrow_array()) == model.mesh_facenum[mid]


@pytest.mark.skipif(shutil.which("rerun") is None, reason="the rerun CLI comes with rerun-sdk")
def test_the_jaco_arms_rrd_holds_its_meshes_and_names_with_spaces_give_no_warning(tmp_path, capfd):
    scenario = load_scenario(SCENARIOS / "jaco_arm.yaml").with_engine("kinematic")
    simulate(shortened(scenario, 0.2), sinks=[RerunSink(tmp_path / "jaco.rrd")], keep_log=False)
    printed = subprocess.run(["rerun", "rrd", "print", str(tmp_path / "jaco.rrd")], capture_output=True, text=True,
                             timeout=120).stdout
    meshes = [line for line in printed.splitlines() if "Mesh3D:vertex_positions" in line]
    assert len(meshes) == 6 and any("/world/arm/b_2/link_2" in line for line in meshes)
    # a body named with a space
    xml = (ROOT / "models" / "two_link.xml").read_text().replace('name="link2"', 'name="upper arm"', 1)
    (tmp_path / "spaced.xml").write_text(xml)
    text = (SCENARIOS / "paper.yaml").read_text().replace("../models/two_link.xml", str(tmp_path / "spaced.xml"))
    (tmp_path / "spaced.yaml").write_text(text)
    capfd.readouterr()
    simulate(shortened(load_scenario(tmp_path / "spaced.yaml"), 0.2), sinks=[RerunSink(tmp_path / "s.rrd")],
             keep_log=False)
    err = capfd.readouterr().err
    assert "Unescaped" not in err, err


def shortened(scenario, duration):
    """``scenario`` with another duration (its file's text, loaded again)."""
    data = yaml.safe_load(scenario.source_text)
    data["duration"] = duration
    return loads_scenario(yaml.safe_dump(data), path=scenario.source_path).with_engine(scenario.engine)


def test_a_model_with_visual_meshes_is_drawn_with_those_only():
    """robosuite's Panda has a collision mesh (group 0, in contact) and a visual mesh
    (no contact) per link: the view draws the visual ones, not both over each other."""
    path = model_location(PACKAGE_PREFIX + "robosuite/models/assets/robots/panda/robot.xml", ROOT)
    model = mujoco.MjModel.from_xml_path(str(path))
    meshes = [g for g in range(model.ngeom) if int(model.geom_type[g]) == int(mujoco.mjtGeom.mjGEOM_MESH)]
    drawn = [g for g in meshes if visible_mesh(model, g)]
    assert drawn and len(drawn) < len(meshes)
    assert all(model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0 for g in drawn)
    assert not any(visible_mesh(model, g) for g in meshes if model.geom_contype[g] or model.geom_conaffinity[g])
