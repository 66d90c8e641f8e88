"""`view --save` and `plot` on the committed recordings, checked with other tools
(the rerun CLI, matplotlib's image reader)."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

from ppc_mujoco.apps.plots import FIGURES

from .conftest import ROOT
from .test_cli import run_cli

PAPER = ROOT / "recordings" / "paper.mcap"
CONSTANT = ROOT / "recordings" / "paper_constant_gain.mcap"
RERUN = shutil.which("rerun")


@pytest.mark.skipif(RERUN is None, reason="rerun CLI not on PATH")
@pytest.mark.parametrize("recording", [PAPER, CONSTANT], ids=["paper", "constant_gain"])
def test_committed_recordings_pass_rerun_mcap_check_and_convert(recording, tmp_path):
    proc = subprocess.run([RERUN, "mcap", "check", str(recording)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and "/ppc/step" in proc.stdout, proc.stdout + proc.stderr
    out = tmp_path / "converted.rrd"
    proc = subprocess.run([RERUN, "mcap", "convert", str(recording), "-o", str(out)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert subprocess.run([RERUN, "rrd", "verify", str(out)], capture_output=True, timeout=300).returncode == 0


@pytest.mark.skipif(RERUN is None, reason="rerun CLI not on PATH")
def test_view_save_rebuilds_an_rrd_that_rerun_verifies(tmp_path):
    out = tmp_path / "paper.rrd"
    proc = run_cli("view", str(PAPER), "--save", str(out))
    assert proc.returncode == 0, proc.stderr
    assert out.stat().st_size > 1_000_000 and not list(tmp_path.glob("*.partial"))
    verify = subprocess.run([RERUN, "rrd", "verify", str(out)], capture_output=True, text=True, timeout=300)
    assert verify.returncode == 0, verify.stderr
    stats = subprocess.run([RERUN, "rrd", "stats", str(out)], capture_output=True, text=True, timeout=300)
    for entity in ("/error/e1", "/error/e2", "/phi_hat/estimate", "/u", "/kappa", "/lyapunov", "/world/arm"):
        assert entity in stats.stdout + stats.stderr, entity


def test_plot_writes_the_paper_figures_side_by_side(tmp_path):
    from matplotlib.image import imread

    proc = run_cli("plot", str(PAPER), str(CONSTANT), "--out", str(tmp_path / "figs"))
    assert proc.returncode == 0, proc.stderr
    for name in FIGURES:
        png, pdf = tmp_path / "figs" / f"{name}.png", tmp_path / "figs" / f"{name}.pdf"
        assert pdf.read_bytes().startswith(b"%PDF") and pdf.stat().st_size > 10_000
        img = imread(png)
        h, w = img.shape[:2]
        assert w >= 2000 and w > h  # two 3.5 in columns at 300 dpi
        assert float(np.std(img[..., :3])) > 0.05


@pytest.mark.skipif(RERUN is None, reason="rerun CLI not on PATH")
def test_view_of_a_damaged_rrd_is_one_line_exit_2(tmp_path):
    good = tmp_path / "paper.rrd"
    assert run_cli("view", str(PAPER), "--save", str(good)).returncode == 0
    cut = tmp_path / "cut.rrd"
    cut.write_bytes(good.read_bytes()[:100_000])
    junk = tmp_path / "junk.rrd"
    junk.write_bytes(b"not a recording\n")
    for path, needle in [(cut, "Missing RRD footer"), (junk, "not a Rerun .rrd file")]:
        proc = run_cli("view", str(path))
        assert proc.returncode == 2 and "Traceback" not in proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1 and needle in proc.stderr and str(path) in proc.stderr


def test_the_view_draws_true_and_measured_error_under_sensing_and_titles_v_by_controller(tmp_path):
    """With a camera model the error views hold the true error (judged against the bounds)
    and the measured one; without, only the true one. V's title names the controller."""
    import ppc_mujoco as ppc
    from ppc_mujoco.apps.viewer import rerun_command
    from ppc_mujoco.sinks.rerun import blueprint, view_settings

    noisy = ppc.run("paper", overrides={"duration": 0.3, "sensing.seed": 1, "sensing.camera.noise": 0.0005},
                    out=tmp_path / "noisy", mcap=False)
    plain = ppc.run("paper_constant_gain", overrides={"duration": 0.3}, out=tmp_path / "plain", mcap=False)
    stats = {}
    for name, res in (("noisy", noisy), ("plain", plain)):
        proc = subprocess.run(rerun_command() + ["rrd", "stats", str(res.files[0])], capture_output=True, text=True, timeout=300)
        stats[name] = proc.stdout + proc.stderr
    assert "/error/e1/measured" in stats["noisy"] and "/error/e2/measured" in stats["noisy"]
    assert "/error/e1/measured" not in stats["plain"] and "/error/e1" in stats["plain"]
    setup = plain.run.setup
    titles = [v.name for col in blueprint(2, setup.controller.lyapunov_title, view_settings(setup)).root_container.contents
              for v in col.contents]
    assert "V = ½ eᵀκe + ½ φ̃ᵀΓ⁻¹φ̃ of constant_gain" in titles
    assert "Fig. 3: x-y path, desired (red) vs travelled (blue), top view" in titles
