"""Headless regression: ``ppc-mujoco check`` on the committed recordings, drift and
damaged recordings as a user would meet them (real files, real CLI processes)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from ppc_mujoco.sinks.mcap import CONTRACT_VERSION, STEP_SCHEMA, STEP_TOPIC, read_recording

from .conftest import ROOT
from .mcap_edit import edited_copy
from .test_cli import run_cli


def tracked_recordings() -> list:
    """The committed references: ``git ls-files recordings/*.mcap`` (a stray untracked
    ``.mcap`` in recordings/ is not one); outside a git checkout, the folder's files."""
    try:
        proc = subprocess.run(["git", "ls-files", "recordings/*.mcap"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    except OSError:
        proc = None
    if proc is None or proc.returncode != 0:
        return sorted((ROOT / "recordings").glob("*.mcap"))
    return sorted(ROOT / line for line in proc.stdout.splitlines() if line.strip())


GOLDEN = tracked_recordings()


def test_golden_recordings_are_committed():
    names = {p.name for p in GOLDEN}
    assert {"paper.mcap", "paper_constant_gain.mcap"} <= names


def test_regression_parameters_are_exactly_the_tracked_recordings():
    proc = subprocess.run(["git", "ls-files", "recordings/*.mcap"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    if proc.returncode != 0:
        pytest.skip("not a git checkout")
    assert [str(p.relative_to(ROOT)) for p in GOLDEN] == sorted(proc.stdout.split())


@pytest.mark.parametrize("recording", GOLDEN, ids=[p.name for p in GOLDEN])
def test_committed_recordings_follow_the_current_contract(recording):
    """A reference made by the current writer: its contract version and step schema."""
    rec = read_recording(recording)
    assert rec.damage is None
    assert rec.info["contract_version"] == CONTRACT_VERSION, "regenerate: ppc-mujoco golden update"
    assert rec.schemas[STEP_TOPIC][1] == STEP_SCHEMA


@pytest.mark.parametrize("recording", GOLDEN, ids=[p.name for p in GOLDEN])
def test_check_passes_on_every_committed_recording(recording):
    """The CI regression: the current code reproduces every committed reference."""
    proc = run_cli("check", str(recording))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.startswith(f"PASS {recording}")


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """A 6 s recording of the constant-gain scenario (it has events), made by `run`."""
    out = tmp_path_factory.mktemp("ref")
    scen = out / "cg.yaml"
    text = (ROOT / "scenarios" / "paper_constant_gain.yaml").read_text()
    scen.write_text(text.replace("duration: 20.0", "duration: 6.0").replace("../models/", f"{ROOT / 'models'}/"))
    proc = run_cli("run", str(scen), "--out", str(out), "--no-rrd", "-q")
    assert proc.returncode == 0, proc.stderr
    path = next(out.glob("*.mcap"))
    assert read_recording(path).events, "the reference should carry bound events"
    return path


def test_check_passes_on_a_fresh_recording(reference):
    proc = run_cli("check", str(reference))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "bit-identical" in proc.stdout


def test_edited_value_after_5s_is_drift_naming_topic_field_and_time(reference, tmp_path):
    rec = read_recording(reference)
    k = int(np.searchsorted(rec.steps["t"], 5.2))

    def bump(cols):
        cols["phi_hat"][k, 1] *= 1 + 1e-4

    edited = edited_copy(reference, tmp_path / "edited.mcap", edit=bump)
    proc = run_cli("check", str(edited))
    assert proc.returncode == 1, proc.stdout + proc.stderr
    first = next(line for line in proc.stdout.splitlines() if "first divergence" in line)
    assert f"/ppc/step phi_hat[1] at message {k} (t = {rec.steps['t'][k]:.3f} s)" in first
    assert f"recorded {float(rec.steps['phi_hat'][k, 1] * (1 + 1e-4))!r}" in first
    assert f"new {float(rec.steps['phi_hat'][k, 1])!r}" in first and "atol 1e-09 + rtol 1e-06" in first
    # a per-field tolerance that allows the edit makes it pass
    loose = run_cli("check", str(edited), "--tol", "phi_hat=1e-3")
    assert loose.returncode == 0, loose.stdout


def test_dropped_last_messages_is_drift(reference, tmp_path):
    n = read_recording(reference).n_steps
    short = edited_copy(reference, tmp_path / "short.mcap", drop_last=25)
    proc = run_cli("check", str(short))
    assert proc.returncode == 1
    assert f"/ppc/step at message {n - 25} (t = {(n - 25) * 1e-3:.3f} s): count: recorded {n - 25} messages, new {n} messages" in proc.stdout


def test_changed_schema_and_missing_topic_are_drift(reference, tmp_path):
    schema = edited_copy(reference, tmp_path / "schema.mcap", step_schema=STEP_SCHEMA.replace("[m]", "[mm]", 1))
    proc = run_cli("check", str(schema))
    assert proc.returncode == 1 and "/ppc/step: schema" in proc.stdout
    no_events = edited_copy(reference, tmp_path / "noev.mcap", without_events_topic=True)
    proc = run_cli("check", str(no_events))
    assert proc.returncode == 1 and "/ppc/events: missing_topic: recorded missing, new present" in proc.stdout


def test_against_a_changed_scenario_is_drift(reference, tmp_path):
    scen = tmp_path / "cg.yaml"
    text = read_recording(reference).attachments["cg.yaml"].decode()
    scen.write_text(text.replace("Gamma: [30.0, 30.0]", "Gamma: [30.0, 31.0]"))
    assert scen.read_text() != text
    proc = run_cli("check", str(reference), "--against", str(scen))
    assert proc.returncode == 1
    # V = ... + 1/2 phi_tilde' Gamma^-1 phi_tilde differs at once; phi_hat after one update
    assert "first divergence: /ppc/step lyapunov at message 0 (t = 0.000 s)" in proc.stdout
    assert "/ppc/step phi_hat[1] at message 1 (t = 0.001 s)" in proc.stdout
    scen.write_text(text)
    assert run_cli("check", str(reference), "--against", str(scen)).returncode == 0


def test_diff_same_and_different(reference, tmp_path):
    assert run_cli("diff", str(reference), str(reference)).returncode == 0
    edited = edited_copy(reference, tmp_path / "e.mcap", edit=lambda c: c["u"].__setitem__((5500, 0), c["u"][5500, 0] + 1e-6))
    proc = run_cli("diff", str(reference), str(edited))
    assert proc.returncode == 1 and "/ppc/step u[0] at message 5500 (t = 5.500 s)" in proc.stdout


def _one_clean_line(proc, *needles):
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    for n in needles:
        assert n in lines[0], lines[0]
    return lines[0]


@pytest.mark.parametrize("command", ["check", "view", "plot", "diff"])
def test_garbage_empty_and_foreign_files_exit_2_with_one_line(command, tmp_path, reference):
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(os.urandom(5000))
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    foreign = tmp_path / "foreign.mcap"  # a valid MCAP without the contract's topics
    from mcap.writer import Writer

    with open(foreign, "wb") as f:
        w = Writer(f)
        w.start()
        ch = w.register_channel("/chatter", "json", w.register_schema("x", "jsonschema", b"{}"))
        w.add_message(ch, 0, b"{}", 0)
        w.finish()
    half = tmp_path / "half.mcap"
    half.write_bytes(reference.read_bytes()[:3000])  # ends before the first chunk
    extra = {"view": ["--save", str(tmp_path / "x.rrd")], "plot": ["--out", str(tmp_path / "figs")]}.get(command, [])
    cases = [(garbage, "not an MCAP file"), (half, "truncated")]
    if command == "check":  # the reader is shared: the other cases once
        cases += [(empty, "empty file"), (foreign, "no /ppc/step channel"), (tmp_path / "missing.mcap", "no such file")]
    for path, needle in cases:
        args = [str(reference), str(path)] if command == "diff" else [str(path)]
        _one_clean_line(run_cli(command, *args, *extra), str(path), needle)


def test_truncated_recording_is_read_and_reported(reference, tmp_path):
    """Cut mid-chunk: the complete chunks are recovered; check says so, exits 2."""
    raw = reference.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(raw[: int(len(raw) * 0.6)])
    rec = read_recording(cut)
    assert rec.damage.startswith("truncated") and 0 < rec.n_steps < read_recording(reference).n_steps
    np.testing.assert_array_equal(rec.steps["t"], np.arange(rec.n_steps) * 1e-3)
    line = _one_clean_line(run_cli("check", str(cut)), "truncated", f"recovered {rec.n_steps} steps", "these steps match a re-run")
    assert "cannot serve as a reference" in line


def test_recording_of_a_killed_run_is_recovered(tmp_path):
    """SIGKILL a real `run` mid-write: the file left behind has no footer, and `check`
    and `view` still read every complete chunk and say it was truncated."""
    scen = tmp_path / "long.yaml"
    text = (ROOT / "scenarios" / "paper.yaml").read_text().replace("duration: 20.0", "duration: 100.0")
    scen.write_text(text.replace("../models/", f"{ROOT / 'models'}/"))
    from .test_cli import shutil

    exe = shutil.which("ppc-mujoco")
    cmd = [exe] if exe else [sys.executable, "-m", "ppc_mujoco"]
    proc = subprocess.Popen([*cmd, "run", str(scen), "--out", str(tmp_path / "out"), "--no-rrd", "-q"])
    deadline = time.time() + 120
    partial = None
    while time.time() < deadline and proc.poll() is None:
        files = list((tmp_path / "out").glob("*.mcap.partial")) if (tmp_path / "out").exists() else []
        if files and files[0].stat().st_size > 700_000:  # at least one chunk (~1500 steps) written
            partial = files[0]
            proc.send_signal(signal.SIGKILL)
            break
        time.sleep(0.02)
    proc.wait(timeout=30)
    if partial is None:
        pytest.skip("the run finished before it could be killed mid-write")
    rec = read_recording(partial)
    # at least the first chunk (~1500 steps since the ROS 2 topics: 700 kB of LZ4) is whole;
    # how many more depends on when the kill lands (it asked >= 3000 and failed on a fast writer)
    assert rec.damage and "truncated" in rec.damage and rec.n_steps >= 1000
    np.testing.assert_array_equal(rec.steps["t"], np.arange(rec.n_steps) * 1e-3)
    _one_clean_line(run_cli("check", str(partial)), "truncated", "these steps match a re-run")
    view = run_cli("view", str(partial), "--save", str(tmp_path / "killed.rrd"))
    assert view.returncode == 0 and "truncated" in view.stderr and (tmp_path / "killed.rrd").stat().st_size > 0


def test_check_refuses_a_tolerance_for_a_field_that_does_not_exist(reference):
    proc = run_cli("check", str(reference), "--tol", "bogus=1")
    line = _one_clean_line(proc, "--tol 'bogus=1': no field 'bogus' in the step message", "fields: t, q, qdot")
    assert "did you mean" not in line
    assert "did you mean 'phi_hat'?" in run_cli("diff", str(reference), str(reference), "--tol", "phi_hat_=1").stderr


def test_check_of_an_interrupted_recording_says_so(tmp_path):
    """A run ended by SIGINT (delivered to this process after its first block, as Ctrl-C
    would be): its recording is complete up to the signal and ends with an `interrupted`
    event; `check` re-runs as far as it got, says it was interrupted, exits 2."""
    from ppc_mujoco.simulation.engine import simulate
    from ppc_mujoco.sinks.mcap import McapSink
    from ppc_mujoco.spec.variants import variant

    path = tmp_path / "paper.mcap"
    scenario = variant(ROOT / "scenarios" / "paper.yaml", {"duration": 2000.0})
    result = simulate(scenario, sinks=[McapSink(path)], keep_log=False,
                      progress=lambda steps: os.kill(os.getpid(), signal.SIGINT))
    assert result.status == "interrupted" and result.signum == signal.SIGINT
    rec = read_recording(path)
    assert rec.result["status"] == "interrupted" and rec.events[-1].kind == "interrupted" and rec.damage is None
    line = _one_clean_line(run_cli("check", str(path)), "the recorded run was interrupted at t = ",
                           f"after {rec.n_steps} of 2000000 planned steps", "these steps match a re-run")
    assert "cannot serve as a reference" in line
