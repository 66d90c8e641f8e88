"""Models of several files (issue 21): a recording carries every file the MJCF needs
(included files, meshes, textures) with its path and hash, so that ``check`` on the recording
alone, copied to another folder, passes; over ``ATTACH_LIMIT`` the files are stored once by
hash beside the recording and the summary says so."""

import json
import shutil
import struct
from pathlib import Path

import numpy as np

from ppc_mujoco.arm import assets
from ppc_mujoco.arm.assets import model_files
from ppc_mujoco.cli import main
from ppc_mujoco.sinks.mcap import read_recording

from .mcap_edit import edited_copy


def binary_stl(half: tuple[float, float, float]) -> bytes:
    """A box centred on the origin with half-sizes ``half``, as a binary STL."""
    hx, hy, hz = half
    v = np.array([[sx * hx, sy * hy, sz * hz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
             (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
    out = bytearray(b"\0" * 80 + struct.pack("<I", len(faces)))
    for a, b, c in faces:
        n = np.cross(v[b] - v[a], v[c] - v[a])
        n = n / np.linalg.norm(n)
        out += struct.pack("<12fH", *n, *v[a], *v[b], *v[c], 0)
    return bytes(out)


MAIN = """<mujoco model="split_arm">
  <compiler angle="radian" meshdir="../meshes"/>
  <include file="parts/defaults.xml"/>
  <asset>
    <mesh name="link1" file="link1.stl"/>
  </asset>
  <worldbody>
    <body name="link1">
      <joint name="shoulder"/>
      <geom name="link1" type="mesh" mesh="link1" pos="0.3 0 0" mass="1.2"/>
      <body name="link2" pos="0.6 0 0">
        <joint name="elbow"/>
        <geom name="link2" fromto="0 0 0 0.4 0 0" size="0.022" mass="0.6"/>
        <site name="end_effector" pos="0.4 0 0" size="0.015"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity name="shoulder_servo" joint="shoulder" kv="2000"/>
    <velocity name="elbow_servo" joint="elbow" kv="600"/>
  </actuator>
</mujoco>
"""

DEFAULTS = """<mujoco>
  <option timestep="0.001" integrator="implicitfast"><flag contact="disable"/></option>
  <default>
    <joint type="hinge" axis="0 0 1" armature="0.001"/>
    <geom type="capsule" contype="0" conaffinity="0"/>
  </default>
</mujoco>
"""

SCENARIO = """name: split
model: {model}
joints: [shoulder, elbow]
duration: 0.3
controller: {{name: ppc, kinematics: mjcf, k: [1, 1], Gamma: [30, 30], phi_hat0: [0.5, 0.3]}}
q0: [0.135, 1.82]
trajectory: {{name: paper_circle, center: start, radius: 0.02}}
bounds: {{Delta: [0.02, 0.01]}}
output: {{rrd: false}}
"""


def split_model(folder: Path) -> Path:
    """models/arm/main.xml including models/arm/parts/defaults.xml, its mesh in models/meshes/."""
    (folder / "models" / "arm" / "parts").mkdir(parents=True)
    (folder / "models" / "meshes").mkdir(parents=True)
    (folder / "models" / "arm" / "main.xml").write_text(MAIN)
    (folder / "models" / "arm" / "parts" / "defaults.xml").write_text(DEFAULTS)
    (folder / "models" / "meshes" / "link1.stl").write_bytes(binary_stl((0.3, 0.03, 0.03)))
    scen = folder / "split.yaml"
    scen.write_text(SCENARIO.format(model="models/arm/main.xml"))
    return scen


def test_model_files_lists_the_includes_and_meshes_relative_to_their_common_folder(tmp_path):
    split_model(tmp_path)
    found = model_files(tmp_path / "models" / "arm" / "main.xml")
    assert found.main == "arm/main.xml"
    assert [f.path for f in found.others] == ["arm/parts/defaults.xml", "meshes/link1.stl"]
    assert found.others[1].data == (tmp_path / "models" / "meshes" / "link1.stl").read_bytes()
    assert not found.by_hash


def run_and_move(tmp_path, capsys, *extra) -> tuple[Path, str]:
    """Run the split model, then move the recording (alone, or with what ``extra`` names)
    into another folder and delete the model's files."""
    scen = split_model(tmp_path / "src")
    out = tmp_path / "runs"
    assert main(["run", str(scen), "--out", str(out)]) == 0
    summary = capsys.readouterr().out
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    shutil.copy(out / "split.mcap", elsewhere / "split.mcap")
    for name in extra:
        shutil.copytree(out / name, elsewhere / name)
    shutil.rmtree(tmp_path / "src")
    return elsewhere / "split.mcap", summary


def test_a_recording_of_a_model_with_includes_and_a_mesh_checks_on_its_own_in_another_folder(tmp_path, capsys):
    rec_path, summary = run_and_move(tmp_path, capsys)
    assert "model files: arm/main.xml needs 2 other files" in summary and "attached to the recording" in summary
    rec = read_recording(rec_path)
    listed = json.loads(rec.info["model_files"])
    assert listed["stored"] == "attached"
    assert [f["path"] for f in listed["files"]] == ["arm/parts/defaults.xml", "meshes/link1.stl"]
    assert rec.info["model_attachment"] == "arm/main.xml"
    assert "model-files/meshes/link1.stl" in rec.attachments
    assert main(["check", str(rec_path)]) == 0, capsys.readouterr()
    assert "PASS" in capsys.readouterr().out


def test_a_model_over_the_limit_is_stored_by_hash_beside_the_recording(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(assets, "ATTACH_LIMIT", 100)
    rec_path, summary = run_and_move(tmp_path, capsys, assets.STORE_DIR)
    assert "stored once by their SHA-256 in model-files/" in summary
    rec = read_recording(rec_path)
    assert json.loads(rec.info["model_files"])["stored"] == "by hash"
    assert not any(name.startswith("model-files/") for name in rec.attachments)
    assert main(["check", str(rec_path)]) == 0, capsys.readouterr()
    capsys.readouterr()
    # without the store, or with a changed file in it: one line naming the file
    store = rec_path.parent / assets.STORE_DIR
    stl = next(f for f in json.loads(rec.info["model_files"])["files"] if f["path"].endswith(".stl"))
    (store / stl["sha256"]).write_bytes(b"changed")
    assert main(["check", str(rec_path)]) == 2
    err = capsys.readouterr().err
    assert "meshes/link1.stl does not match its recorded SHA-256" in err and "Traceback" not in err
    shutil.rmtree(store)
    assert main(["check", str(rec_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "stored by hash" in err[0] and "missing" in err[0]


def test_a_changed_attached_file_is_named_by_check(tmp_path, capsys):
    rec_path, _ = run_and_move(tmp_path, capsys)
    changed = edited_copy(rec_path, rec_path.with_name("changed.mcap"), attachments={"model-files/meshes/link1.stl": b"x"})
    assert main(["check", str(changed)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "meshes/link1.stl does not match its recorded SHA-256" in err[0]


def test_a_model_that_names_its_files_by_absolute_paths_checks_on_its_own_in_another_folder(tmp_path, capsys):
    # the include and the mesh folder named absolutely: the recording stores the files; the
    # re-run must open its own copies, not the paths the MJCF names (they are gone)
    scen = split_model(tmp_path / "src")
    models = tmp_path / "src" / "models"
    (models / "arm" / "main.xml").write_text(MAIN.replace('meshdir="../meshes"', f'meshdir="{models / "meshes"}"')
                                             .replace('file="parts/defaults.xml"', f'file="{models / "arm" / "parts" / "defaults.xml"}"'))
    out = tmp_path / "runs"
    assert main(["run", str(scen), "--out", str(out)]) == 0
    capsys.readouterr()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    shutil.copy(out / "split.mcap", elsewhere / "split.mcap")
    shutil.rmtree(tmp_path / "src")
    assert main(["check", str(elsewhere / "split.mcap")]) == 0, capsys.readouterr()
    assert "PASS" in capsys.readouterr().out
