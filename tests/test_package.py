"""A real package: the wheel holds the code and the shipped scenarios, studies, sweeps and
models (mapped from the repository's top-level folders, which stay where they are), installs
into a fresh virtualenv outside the repository, and ``ppc-mujoco run paper`` works there by
name from any folder.

The default test's virtualenv sees the test environment's packages (``--system-site-packages``)
for the dependencies (MuJoCo, numba, Rerun, ...: hundreds of MB that would otherwise be
fetched), and the wheel is installed into it with ``--ignore-installed --no-deps``; it checks
that ``ppc_mujoco`` is then imported from the virtualenv, not from the repository or the test
environment. ``PPC_MUJOCO_ISOLATED_WHEEL_TEST=1`` also runs the fully isolated variant: a
virtualenv of its own with every dependency installed from the package index.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

from ppc_mujoco.spec import shipped

from .conftest import ROOT

try:
    import tomllib
except ImportError:  # Python 3.10
    tomllib = None  # type: ignore[assignment]


def _config() -> dict:
    if tomllib is None:
        pytest.skip("tomllib needs Python 3.11")
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_every_code_package_is_in_the_build_config():
    listed = set(_config()["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "ppc_mujoco").rglob("__init__.py")}
    assert found == {p for p in listed if not p.startswith("ppc_mujoco.data")}
    mapped = _config()["tool"]["setuptools"]["package-dir"]
    assert mapped == {"ppc_mujoco.data.scenarios": "scenarios", "ppc_mujoco.data.models": "models"}


def test_in_a_checkout_the_shipped_files_are_the_repository_folders():
    assert shipped.data_root() == ROOT
    assert {"paper", "funnel", "three_dof"} <= set(shipped.names())
    assert set(shipped.names("study")) == {p.stem for p in (ROOT / "scenarios" / "studies").glob("*.yaml")}
    assert shipped.find("paper", cwd=ROOT / "docs") == ROOT / "scenarios" / "paper.yaml"


def _source_copy(dest: Path) -> Path:
    """The files of the working tree that git would commit (tracked, and new ones not
    ignored), copied to ``dest``: the wheel is built from what a clone holds."""
    try:
        out = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                             capture_output=True, timeout=60, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    for name in out.decode().split("\0"):
        src = ROOT / name
        if name and src.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            (dest / name).write_bytes(src.read_bytes())
    return dest


def build_wheel(tmp: Path) -> Path:
    src = _source_copy(tmp / "src")
    dist = tmp / "dist"
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation",
                           "--no-index", "-w", str(dist), str(src)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (wheel,) = dist.glob("ppc_mujoco-*.whl")
    return wheel


def _clean_env(**extra: str) -> dict:
    """The environment without anything pointing into the repository."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")}
    env.update(extra)
    return env


def _check_installed(venv: Path, elsewhere: Path, timings: dict) -> None:
    bin_dir = venv / ("Scripts" if sys.platform == "win32" else "bin")
    py, exe = bin_dir / "python", bin_dir / "ppc-mujoco"
    env = _clean_env(PATH=f"{bin_dir}{os.pathsep}{os.environ.get('PATH', '')}")
    where = subprocess.run([str(py), "-c", "import ppc_mujoco, ppc_mujoco.spec.shipped as s; print(ppc_mujoco.__file__); "
                            "print(s.data_root())"], capture_output=True, text=True, cwd=elsewhere, env=env, timeout=300)
    assert where.returncode == 0, where.stderr
    module, data = where.stdout.split()
    assert Path(module).is_relative_to(venv) and not Path(module).is_relative_to(ROOT), module
    assert Path(data) == Path(module).parent / "data", data
    t0 = time.perf_counter()
    proc = subprocess.run([str(exe), "run", "paper"], capture_output=True, text=True, cwd=elsewhere, env=env, timeout=900)
    timings["run paper"] = time.perf_counter() - t0
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "paper: ppc controller, mujoco engine: completed (20000 steps" in proc.stdout
    # a new install path compiles the loop: the first line says so, the summary times it apart
    assert proc.stderr.startswith("ppc-mujoco: compiling the control loop once"), proc.stderr
    assert "the control loop was compiled in" in proc.stdout, proc.stdout
    assert (elsewhere / "runs" / "paper.mcap").stat().st_size > 1_000_000 and (elsewhere / "runs" / "paper.rrd").is_file()
    for args in (["validate", "funnel", "three_dof", "soft_servo"], ["init", "mine"]):
        other = subprocess.run([str(exe), *args], capture_output=True, text=True, cwd=elsewhere, env=env, timeout=300)
        assert other.returncode == 0, other.stdout + other.stderr
    assert (elsewhere / "mine" / "scenarios" / "studies" / "baseline.yaml").is_file()
    study = subprocess.run([str(py), "-c", "from ppc_mujoco.apps.studies import load_study; print(load_study('baseline')[1])"],
                           capture_output=True, text=True, cwd=elsewhere / "mine", env=env, timeout=300)
    assert study.stdout.strip() == str(elsewhere / "mine" / "scenarios" / "studies" / "baseline.yaml"), study.stderr


def test_the_wheel_installs_into_a_fresh_virtualenv_and_runs_paper_from_any_folder(tmp_path):
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    wheel = build_wheel(tmp_path)
    timings["build wheel"] = time.perf_counter() - t0
    names = set(zipfile.ZipFile(wheel).namelist())
    for name in ("ppc_mujoco/data/scenarios/paper.yaml", "ppc_mujoco/data/scenarios/studies/baseline.yaml",
                 "ppc_mujoco/data/scenarios/sweeps/phi_hat0.yaml", "ppc_mujoco/data/models/two_link.xml",
                 "ppc_mujoco/py.typed", "ppc_mujoco/cli.py", "ppc_mujoco/entry.py", "ppc_mujoco/__main__.py"):
        assert name in names, name
    assert not [n for n in names if n.startswith(("tests/", "recordings/", "scenarios/", "models/"))]
    venv = tmp_path / "venv"
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", "--without-pip", str(venv)], check=True, timeout=300)
    proc = subprocess.run([sys.executable, "-m", "pip", "--python", str(venv / "bin" / "python"), "install", "--quiet",
                           "--no-deps", "--no-index", "--ignore-installed", str(wheel)],
                          capture_output=True, text=True, timeout=600, env=_clean_env())
    assert proc.returncode == 0, proc.stdout + proc.stderr
    timings["virtualenv + install"] = time.perf_counter() - t0
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    _check_installed(venv, elsewhere, timings)
    print("wheel test timings [s]: " + ", ".join(f"{k} {v:.1f}" for k, v in timings.items()))


@pytest.mark.skipif(os.environ.get("PPC_MUJOCO_ISOLATED_WHEEL_TEST") != "1",
                    reason="fully isolated install from the package index: PPC_MUJOCO_ISOLATED_WHEEL_TEST=1")
def test_the_wheel_installs_with_its_dependencies_into_an_isolated_virtualenv(tmp_path):
    timings: dict[str, float] = {}
    wheel = build_wheel(tmp_path)
    venv = tmp_path / "venv"
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    proc = subprocess.run([str(venv / "bin" / "python"), "-m", "pip", "install", "--quiet", str(wheel)],
                          capture_output=True, text=True, timeout=3000, env=_clean_env())
    assert proc.returncode == 0, proc.stdout + proc.stderr
    timings["isolated virtualenv + install with dependencies"] = time.perf_counter() - t0
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    _check_installed(venv, elsewhere, timings)
    print("isolated wheel test timings [s]: " + ", ".join(f"{k} {v:.1f}" for k, v in timings.items()))
