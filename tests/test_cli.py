"""The command line as a user runs it: a real process, real files."""

import shutil
import subprocess
import sys

import pytest
from mcap.reader import make_reader

from .conftest import ROOT, SCENARIOS


def run_cli(*args, cwd=None, timeout=300):
    exe = shutil.which("ppc-mujoco")
    cmd = [exe, *args] if exe else [sys.executable, "-m", "ppc_mujoco", *args]
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    proc = run_cli("run", str(SCENARIOS / "paper.yaml"), "--out", str(out))
    return proc, out


def test_run_paper_exits_0_and_writes_both_files(paper_run):
    proc, out = paper_run
    assert proc.returncode == 0, proc.stderr
    mcap, rrd = out / "paper.mcap", out / "paper.rrd"
    assert mcap.stat().st_size > 100_000 and rrd.stat().st_size > 100_000
    assert not list(out.glob("*.partial"))
    with open(mcap, "rb") as f:
        summary = make_reader(f).get_summary()
    counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
    assert counts["/ppc/step"] == 20000


def test_summary_reports_bounds_estimates_and_speed(paper_run):
    proc, out = paper_run
    text = proc.stdout
    assert "completed" in text and "steps/s" in text
    lines = {line.split()[0]: line.split() for line in text.splitlines() if line.strip()[:2] in ("e1", "e2", "L1", "L2")}
    assert lines["e1"][4] == "held" and lines["e2"][4] == "held"
    assert abs(float(lines["L1"][2]) - 0.6) < 0.01 and abs(float(lines["L2"][2]) - 0.4) < 0.01
    assert str(out / "paper.mcap") in text


def test_rrd_is_accepted_by_rerun(paper_run):
    _, out = paper_run
    rerun = shutil.which("rerun")
    if rerun is None:
        pytest.skip("rerun CLI not on PATH")
    proc = subprocess.run([rerun, "rrd", "verify", str(out / "paper.rrd")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    proc = subprocess.run([rerun, "mcap", "check", str(out / "paper.mcap")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_constant_gain_run_reports_bound_left(tmp_path):
    proc = run_cli("run", str(SCENARIOS / "paper_constant_gain.yaml"), "--out", str(tmp_path), "--engine", "kinematic", "--no-rrd")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.count("LEFT") == 2
    assert "bound_crossed" in proc.stdout


def test_bad_scenario_one_clear_line_exit_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text((SCENARIOS / "paper.yaml").read_text().replace("  Gamma:", "  Gamma_typo: [1, 1]\n  Gamma:").replace("../models", str(ROOT / "models")))
    proc = run_cli("run", str(bad), "--out", str(tmp_path))
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert str(bad) in proc.stderr and "controller.Gamma_typo" in proc.stderr and "'Gamma'" in proc.stderr
    assert not list(tmp_path.glob("*.mcap"))
