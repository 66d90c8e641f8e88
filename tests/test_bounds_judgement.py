"""The bound is judged one way everywhere: on the true error ``e_true`` against the bound
active at that step (a funnel's value at t, not at 0), by the single run, the MCAP
metadata and every sweep row alike. Each test here goes through the command line only, so
it reads the same on any version of the package; each failed before the law and the loop
existed once (a sweep dropped ``sensing``; metrics judged a funnel against ρ(0); sweep rows
judged the measured error)."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
from mcap.reader import make_reader

from .conftest import ROOT, SCENARIOS


def cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "ppc_mujoco", *args], capture_output=True, text=True, cwd=cwd,
                          env=env, timeout=600)


def metadata(path: Path) -> dict[str, dict[str, str]]:
    with open(path, "rb") as f:
        return {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}


def steps(path: Path) -> dict[str, np.ndarray]:
    from mcap_ros2.decoder import DecoderFactory

    rows = []
    with open(path, "rb") as f:
        for _, _, _, msg in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=["/ppc/step"]):
            rows.append(msg)
    return {name: np.array([getattr(r, name) for r in rows]) for name in ("e", "e_true", "delta")}


def sweep_file(tmp: Path, body: str) -> Path:
    path = tmp / "sweep.yaml"
    path.write_text(f"name: judged\nbase: {SCENARIOS / 'paper.yaml'}\n{body}")
    return path


def test_a_sweep_with_camera_noise_reports_what_the_single_run_reports(tmp_path):
    """A sensing sweep reported the bound held (the batch dropped ``sensing``); the run of
    the same scenario leaves it."""
    path = sweep_file(tmp_path, "set: {duration: 2.0, sensing: {seed: 3, camera: {noise: 0.005}}}\n"
                                "vary:\n  controller.k: [1.0, 2.0]\n")
    proc = cli("sweep", str(path), "--out", str(tmp_path), "-q", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    with open(tmp_path / "judged.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2
    for row in rows:
        run = tmp_path / f"run{row['run']}.yaml"
        k = row["controller.k"]
        run.write_text((SCENARIOS / "paper.yaml").read_text()
                       .replace("model: ../models/two_link.xml", f"model: {ROOT / 'models' / 'two_link.xml'}")
                       .replace("name: paper\n", f"name: run{row['run']}\n").replace("duration: 20.0", "duration: 2.0").replace("k: [1.0, 1.0]", f"k: [{k}, {k}]")
                       + "sensing: {seed: 3, camera: {noise: 0.005}}\n")
        single = cli("run", str(run), "--out", str(tmp_path), "--no-rrd", "-q", cwd=tmp_path)
        assert single.returncode == 0, single.stderr
        mcap = tmp_path / f"run{row['run']}.mcap"
        rec = steps(mcap)
        ratio = np.where(rec["e_true"] >= 0, rec["e_true"] / rec["delta"], np.inf).max()
        assert ratio > 1.0  # with 5 mm of camera noise against bounds of 20 and 10 mm, the bound breaks
        assert row["bound_held"] == "False", row
        np.testing.assert_allclose(float(row["max_ratio"]), float(1 - float(metadata(mcap)["ppc_mujoco.result"]["metric.margin_min"])),
                                   rtol=0, atol=1e-12)


def test_a_funnel_margin_is_judged_against_the_bound_at_each_step(tmp_path):
    """``scenarios/funnel.yaml``: e2 comes within 8.3 % of its shrinking bound; against
    ρ(0) = 8 cm the margin read +0.395."""
    proc = cli("run", str(SCENARIOS / "funnel.yaml"), "--out", str(tmp_path), "--no-rrd", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    rec = steps(tmp_path / "funnel.mcap")
    lower = np.array([1.0, 0.5])  # the scenario's bounds.lower
    ratio = np.where(rec["e_true"] >= 0, rec["e_true"] / rec["delta"], -rec["e_true"] / (lower * rec["delta"]))
    margin = 1.0 - ratio.max(axis=0)
    meta = metadata(tmp_path / "funnel.mcap")["ppc_mujoco.result"]
    for i in (0, 1):
        assert float(meta[f"metric.margin_{i + 1}"]) == margin[i]
    assert float(meta["metric.margin_min"]) == margin.min()
    assert 0.05 < margin.min() < 0.12  # not +0.395
    assert f"{margin.min():+.3f}" in proc.stdout  # the summary prints the same margin


def test_sweep_rows_judge_the_true_error_not_the_measured_one(tmp_path):
    """With camera latency the measured error differs from the true one; the row's ratio is
    the true error's, as in the single run's recording."""
    body = ("set: {duration: 1.0, sensing: {seed: 0, camera: {latency_steps: 20}}}\n"
            "vary:\n  controller.k: [1.0]\n")
    proc = cli("sweep", str(sweep_file(tmp_path, body)), "--out", str(tmp_path), "-q", "--record", "0", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    with open(tmp_path / "judged.csv") as f:
        (row,) = list(csv.DictReader(f))
    rec = steps(tmp_path / "judged-00000.mcap")
    true_ratio = np.abs(rec["e_true"] / rec["delta"]).max(axis=0)
    measured_ratio = np.abs(rec["e"] / rec["delta"]).max(axis=0)
    assert not np.allclose(true_ratio, measured_ratio, rtol=1e-3)  # the two differ here
    for i in (0, 1):
        assert float(row[f"max_ratio_e{i + 1}"]) == true_ratio[i]
