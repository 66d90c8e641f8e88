"""A controller from outside the package: examples/ppc_example_controller is built and
installed with pip into a private directory (never into the shared environment), and
ppc-mujoco finds it through the ``ppc_mujoco.controllers`` entry point in a real CLI run."""

import os
import subprocess
import sys

import numpy as np
import pytest
from mcap.reader import make_reader

from ppc_mujoco.sinks.mcap import read_recording

from .conftest import ROOT

EXAMPLE = ROOT / "examples" / "ppc_example_controller"


def _files(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if "__pycache__" not in p.parts)


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    base = tmp_path_factory.mktemp("example")
    src = EXAMPLE
    before = _files(EXAMPLE)
    target = base / "site"
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation", "--no-index",
         "--target", str(target), str(src)],
        capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    # installed straight from the repository's folder, which it leaves as it was (no build/, no egg-info)
    assert _files(EXAMPLE) == before, set(_files(EXAMPLE)) - set(before)
    entry_points = target / "ppc_example_controller-0.1.0.dist-info" / "entry_points.txt"
    assert entry_points.is_file()
    text = entry_points.read_text()
    assert "[ppc_mujoco.controllers]" in text
    assert "nominal_jacobian=ppc_example_controller:NominalJacobian" in text.replace(" ", "")
    return src, target


def cli(args, extra_path=None, cwd=None):
    env = dict(os.environ)
    paths = [str(extra_path)] if extra_path else []
    paths += [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p] or [str(ROOT)]
    env["PYTHONPATH"] = os.pathsep.join(paths)
    return subprocess.run([sys.executable, "-m", "ppc_mujoco", *args], capture_output=True, text=True, timeout=300, env=env, cwd=cwd)


def test_installed_entry_point_controller_runs(installed, tmp_path):
    _src, target = installed
    proc = cli(["run", str(EXAMPLE / "scenario.yaml"), "--out", str(tmp_path)], extra_path=target)
    assert proc.returncode == 0, proc.stderr
    assert "nominal_jacobian controller, kinematic engine: completed (3000 steps" in proc.stdout
    with open(tmp_path / "nominal_jacobian.mcap", "rb") as f:
        reader = make_reader(f)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        steps = sum(1 for _ in reader.iter_messages(topics=["/ppc/step"]))
    assert meta["ppc_mujoco"]["controller"] == "nominal_jacobian"
    assert meta["ppc_mujoco.result"]["status"] == "completed"
    assert steps == 3000
    # the recorded steps are the example law's: no adaptation (phi_hat is phi_nominal), kappa = K
    rec = read_recording(tmp_path / "nominal_jacobian.mcap")
    assert not rec.damage
    np.testing.assert_array_equal(rec.steps["phi_hat"], np.tile([0.54, 0.36], (3000, 1)))
    np.testing.assert_array_equal(rec.steps["kappa"], np.tile([5.0, 5.0], (3000, 1)))
    assert np.all(np.isfinite(rec.steps["u"]))


def test_without_the_package_the_name_is_unknown(tmp_path):
    proc = cli(["run", str(EXAMPLE / "scenario.yaml"), "--out", str(tmp_path)])
    assert proc.returncode == 2
    assert "controller.name: unknown controller 'nominal_jacobian'" in proc.stderr
    assert "Traceback" not in proc.stderr
