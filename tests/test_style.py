"""The code's own rules, checked as part of the suite (so the README's test command checks
them too): ruff's lint, mypy's types, and the direction of imports between the layers
(maths ← kernels ← spec ← arm ← simulation ← sinks ← apps ← cli, api; import-linter, configured in
pyproject.toml)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import pytest

from .conftest import ROOT


def _run(*cmd: str) -> subprocess.CompletedProcess:
    # This checkout's package first, whichever ppc_mujoco the tool's own interpreter has installed.
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=600, env=env)


def _tool(name: str) -> str:
    path = shutil.which(name, path=str(ROOT.parent)) or shutil.which(name)
    if path is None:
        pytest.fail(f"{name} is not installed (it is in the test extras: pip install -e '.[test]')")
    return path


def test_ruff_finds_nothing():
    proc = _run(_tool("ruff"), "check", "ppc_mujoco", "benchmarks", "tests", "examples")
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_mypy_finds_nothing():
    proc = _run(sys.executable, "-m", "mypy")
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_imports_point_one_way():
    proc = _run(_tool("lint-imports"))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "0 broken" in proc.stdout
    assert "Pure maths" in proc.stdout and "KEPT" in proc.stdout.split("Pure maths", 1)[1]
