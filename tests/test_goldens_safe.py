"""The committed references are safe: ordinary runs write under ``runs/`` (git-ignored), and
a reference changes only through ``ppc-mujoco golden update``. Checked in a scratch git
checkout (the tracked scenarios, models, recordings and .gitignore, copied into tmp_path),
with the CLI of this working tree."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from ppc_mujoco.cli import main as cli_main

from .conftest import ROOT
from .test_cli import run_cli


def git(*args, cwd):
    return subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, timeout=60, check=True).stdout


@pytest.fixture
def checkout(tmp_path):
    """A git repository holding copies of the tracked scenarios/, models/, recordings/*.mcap and .gitignore."""
    try:
        files = git("ls-files", "scenarios", "models", "recordings/*.mcap", ".gitignore", cwd=ROOT).split()
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    repo = tmp_path / "checkout"
    for f in files:
        (repo / f).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(ROOT / f, repo / f)
    git("init", "-q", cwd=repo)
    git("add", "-A", cwd=repo)
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "copy", cwd=repo)
    return repo


def test_a_kinematic_run_with_default_options_leaves_git_status_clean(checkout):
    golden = (checkout / "recordings" / "paper.mcap").read_bytes()
    proc = run_cli("run", "scenarios/paper.yaml", "--engine", "kinematic", "-q", cwd=checkout)
    assert proc.returncode == 0, proc.stderr
    assert (checkout / "runs" / "paper.mcap").stat().st_size > 100_000 and (checkout / "runs" / "paper.rrd").is_file()
    assert git("status", "--porcelain", "--untracked-files=all", cwd=checkout) == ""
    assert (checkout / "recordings" / "paper.mcap").read_bytes() == golden


def test_golden_update_is_the_one_way_to_change_a_reference(checkout):
    scen = checkout / "scenarios" / "short.yaml"
    scen.write_text((checkout / "scenarios" / "paper.yaml").read_text().replace("duration: 20.0", "duration: 0.5")
                    .replace("name: paper\n", "name: short\n"))
    assert run_cli("run", str(scen), "--out", "recordings", "--no-rrd", "-q", cwd=checkout).returncode == 0
    ref = checkout / "recordings" / "short.mcap"
    before = ref.read_bytes()
    listed = run_cli("golden", "list", cwd=checkout)
    assert "recordings/short.mcap: from scenarios/short.yaml (mujoco engine)" in listed.stdout, listed.stdout + listed.stderr
    same = run_cli("golden", "update", "short", cwd=checkout)
    assert same.returncode == 0, same.stderr
    assert "recordings/short.mcap: unchanged (byte-identical)" in same.stdout and ref.read_bytes() == before
    scen.write_text(scen.read_text().replace("Gamma: [30.0, 30.0]", "Gamma: [30.0, 31.0]"))
    changed = run_cli("golden", "update", "short", cwd=checkout)
    assert changed.returncode == 0, changed.stderr
    assert "differs from the old reference: /ppc/step lyapunov at message 0" in changed.stdout, changed.stdout
    assert ref.read_bytes() != before and not list((checkout / "recordings").glob("*.update.mcap"))
    unknown = run_cli("golden", "update", "nothing", cwd=checkout)
    assert unknown.returncode == 2 and "no golden recording nothing" in unknown.stderr


def test_golden_list_names_the_study_tables_too():
    listed = run_cli("golden", "list", "--studies", cwd=ROOT)
    assert listed.returncode == 0, listed.stderr
    lines = listed.stdout.splitlines()
    for table in sorted((ROOT / "recordings" / "studies").glob("*.csv")):  # every committed table is some study's
        name = next(n for n in ("control_period", "monte_carlo", "baseline", "camera", "servo", "sensitivity", "arms") if table.name.startswith(n + "_"))
        assert any(line.startswith(f"{name}: ") and f"recordings/studies/{name}_*.csv" in line for line in lines), table


def test_shipped_files_by_name_and_init(tmp_path):
    proc = run_cli("validate", "paper", "funnel", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("paper: ok (paper: ppc controller")
    unknown = run_cli("run", "papr", cwd=tmp_path)
    assert unknown.returncode == 2 and "no shipped scenario of that name (shipped: funnel, " in unknown.stderr
    assert ", paper, " in unknown.stderr.split("(shipped: ")[1], unknown.stderr
    init = run_cli("init", "mine", cwd=tmp_path)
    assert init.returncode == 0, init.stderr
    copied = {str(p.relative_to(tmp_path / "mine")) for p in (tmp_path / "mine").rglob("*") if p.is_file()}
    assert {"scenarios/paper.yaml", "scenarios/studies/baseline.yaml", "scenarios/sweeps/phi_hat0.yaml",
            "models/two_link.xml"} <= copied
    again = run_cli("init", "mine", cwd=tmp_path)
    assert again.returncode == 2 and "already there" in again.stderr
    edited = tmp_path / "mine" / "scenarios" / "paper.yaml"
    edited.write_text(edited.read_text().replace("duration: 20.0", "duration: 1.0"))
    proc = run_cli("validate", "paper", cwd=tmp_path / "mine")  # the copy in ./scenarios wins over the shipped file
    assert proc.returncode == 0 and "1000 steps" in proc.stdout, proc.stdout + proc.stderr


@pytest.mark.parametrize("argv", [["golden", "list", "--studies", "arms"], ["golden", "list", "arms", "--studies"]])
def test_golden_takes_study_names_after_the_studies_option_too(argv, capsys):
    """`golden update --studies arms` was refused ('unrecognized arguments: arms'): argparse
    left the names empty when the option came between them and the action."""
    assert cli_main([*argv, "--root", str(ROOT)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 1 and lines[0].startswith("arms: 10 tables"), lines
