"""Effort and margin metrics, the tau field and the metadata of a recording, fair
baselines and the study runner (CLI subprocesses)."""

import json
import subprocess
import sys

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from ppc_mujoco.engines import simulate
from ppc_mujoco.metrics import run_metrics
from ppc_mujoco.recording.mcap import METADATA_NAME, RESULT_METADATA_NAME, STEP_TOPIC, McapSink
from ppc_mujoco.studies import wilson_interval
from ppc_mujoco.variants import variant

from .conftest import ROOT, SCENARIOS

PAPER = SCENARIOS / "paper.yaml"


def test_metrics_by_hand():
    cols = {
        "u": np.array([[1.0, 0.0], [0.0, 2.0], [-3.0, 0.0]]),
        "kappa": np.array([[1.0, 2.0], [5.0, 1.0], [1.0, 1.0]]),
        "e": np.array([[0.0, 0.0], [0.019, 0.0], [0.0, -0.02]]),  # measured: e2 at the pole once
        "e_true": np.array([[0.0, 0.0], [0.0185, 0.0], [0.0, -0.005]]),
    }
    m = run_metrics(cols, np.array([0.02, 0.01]), 0.1)
    np.testing.assert_allclose(m.u_peak, [3, 2])
    np.testing.assert_allclose(m.u_rms, [np.sqrt(10 / 3), np.sqrt(4 / 3)])
    assert float(m.effort) == pytest.approx(0.1 * 14)
    np.testing.assert_allclose(m.kappa_peak, [5, 2])
    np.testing.assert_allclose(m.margin, [1 - 0.925, 1 - 0.5])
    assert float(m.margin_min) == pytest.approx(0.075)
    np.testing.assert_allclose(m.time_near_bound, [0.1, 0.0])
    assert float(m.time_near_any) == pytest.approx(0.1)
    assert float(m.time_measured_at_pole) == pytest.approx(0.1)
    row = m.row()
    assert row["u_peak"] == 3 and row["kappa_peak"] == 5 and row["margin_min"] == pytest.approx(0.075)
    # a leading batch axis gives the same numbers row by row
    batch = run_metrics({k: np.stack([v, 2 * v]) for k, v in cols.items()}, np.array([0.02, 0.01]), 0.1)
    np.testing.assert_allclose(batch.effort, [1.4, 5.6])
    np.testing.assert_allclose(batch.u_peak[0], m.u_peak)


def test_wilson_interval():
    lo, hi = wilson_interval(0, 30)
    assert lo == 0 and hi == pytest.approx(0.1135, abs=1e-4)
    lo, hi = wilson_interval(5, 20)
    assert (lo, hi) == (pytest.approx(0.1119, abs=1e-4), pytest.approx(0.4687, abs=1e-4))


def test_recording_has_tau_metrics_and_settings(tmp_path):
    sc = variant(PAPER, {"duration": 0.5, "physics.forcerange": [-5.0, 5.0], "sensing.camera.noise": 1e-4,
                         "sensing.seed": 3})
    path = tmp_path / "r.mcap"
    r = simulate(sc, sinks=[McapSink(path)])
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        steps = [d for _, _, _, d in reader.iter_decoded_messages(topics=[STEP_TOPIC])]
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    tau = np.array([s.tau for s in steps])
    np.testing.assert_array_equal(tau, r.log.column("tau"))
    assert np.abs(tau).max() <= 5.0
    np.testing.assert_array_equal(np.array([s.e_true for s in steps]), r.log.column("e_true"))
    info = meta[METADATA_NAME]
    assert json.loads(info["physics"]) == {"forcerange": [-5.0, 5.0]}
    sensing = json.loads(info["sensing"])
    assert sensing["seed"] == 3 and sensing["camera_noise"] == [1e-4, 1e-4]
    res = meta[RESULT_METADATA_NAME]
    m = run_metrics(r.log.columns(), sc.delta, sc.control_period).row()
    assert float(res["metric.effort"]) == m["effort"] and float(res["metric.margin_min"]) == m["margin_min"]


def test_paper_run_without_settings_records_them_as_off(tmp_path):
    path = tmp_path / "p.mcap"
    simulate(variant(PAPER, {"duration": 0.05}), sinks=[McapSink(path)])
    with open(path, "rb") as f:
        meta = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    assert json.loads(meta[METADATA_NAME]["physics"]) == {} and json.loads(meta[METADATA_NAME]["sensing"]) == {}


def cli(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "ppc_mujoco.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=600)


@pytest.fixture
def short_paper(tmp_path):
    path = tmp_path / "short.yaml"
    text = PAPER.read_text().replace("duration: 20.0", "duration: 1.0").replace("name: paper\n", "name: short\n")
    path.write_text(text.replace("model: ../models/two_link.xml", f"model: {ROOT / 'models' / 'two_link.xml'}"))
    return path


@pytest.mark.parametrize("match", ["peak_kappa", "effort"])
def test_baseline_cli_matches_the_reference(short_paper, tmp_path, match):
    out = tmp_path / "out"
    p = cli("baseline", str(short_paper), "--match", match, "--out", str(out), "--no-rrd")
    assert p.returncode == 0, p.stderr
    written = out / f"short_matched_{match}.yaml"
    assert written.is_file() and (out / f"short_matched_{match}.mcap").is_file()
    ref = simulate(variant(short_paper))
    ref_m = run_metrics(ref.log.columns(), ref.scenario.delta, ref.scenario.control_period)
    from ppc_mujoco.scenario import load_scenario

    matched = load_scenario(written)  # a valid scenario file on its own
    assert matched.controller_name == "constant_gain"
    got = simulate(matched)
    m = run_metrics(got.log.columns(), matched.delta, matched.control_period)
    if match == "peak_kappa":
        np.testing.assert_allclose(matched.controller_params.kappa, ref_m.kappa_peak)
        np.testing.assert_allclose(m.kappa_peak, ref_m.kappa_peak)
    else:
        assert float(m.effort) == pytest.approx(float(ref_m.effort), rel=1e-3)
    assert "constant_gain, matched" in p.stdout and "reference: ppc" in p.stdout


def test_baseline_cli_bad_input_is_one_line(tmp_path):
    p = cli("baseline", str(tmp_path / "missing.yaml"))
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "missing.yaml" in p.stderr


def test_study_runner_writes_figure_and_table(tmp_path):
    study = tmp_path / "tiny.yaml"
    study.write_text(
        f"study: control_period\nbase: {PAPER}\noverrides: {{duration: 1.0}}\nengines: [kinematic]\n"
        "values: {control_period: [0.002, 0.05]}\nrefine: 2\n"
    )
    fig, table = tmp_path / "tiny.png", tmp_path / "tiny.csv"
    p = cli("study", str(study), "--figure", str(fig), "--table", str(table), "-q")
    assert p.returncode == 0, p.stderr
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    lines = table.read_text().splitlines()
    assert lines[0].startswith("engine,control_period,status") and len(lines) == 1 + 2 + 2
    assert "kinematic: {last_held: 0.002" in p.stdout
