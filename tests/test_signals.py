"""Nothing lost: a run stopped by a signal leaves complete recordings of every step
up to the signal (real processes, real signals, recordings read back by mcap's readers).
SIGINT and SIGTERM end the run after the block of ``BLOCK`` (1000) steps they arrive in:
every step of that block is recorded, then an ``interrupted`` event."""

import dataclasses
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader
from mcap_ros2.decoder import DecoderFactory

from ppc_mujoco.cli import main
from ppc_mujoco.simulation import engine
from ppc_mujoco.simulation.engine import BLOCK, simulate
from ppc_mujoco.simulation.prepare import prepare
from ppc_mujoco.sinks.mcap import RESULT_METADATA_NAME, STEP_TOPIC, McapSink
from ppc_mujoco.sinks.replay import check_recording
from ppc_mujoco.spec.scenario import load_scenario

from .conftest import SCENARIOS, read_generic

T_NS = 1_000_000  # control period of the paper scenario [ns]


def start_long_run(short_scenario, out, *extra):
    """``ppc-mujoco run`` on a 10-minute paper scenario; returns once the run has begun
    writing (its ``.partial`` MCAP, ``long.<pid>-<random>.mcap.partial``, exists)."""
    path = short_scenario(600.0, name="long")
    exe = shutil.which("ppc-mujoco")
    cmd = [exe] if exe else [sys.executable, "-m", "ppc_mujoco"]
    proc = subprocess.Popen([*cmd, "run", str(path), "--out", str(out), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not (found := list(out.glob(f"long.{proc.pid}-*.mcap.partial"))):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "run did not start"
        time.sleep(0.02)
    return proc, found[0]


def wait_for_steps(proc, partial, size=200_000, timeout=120):
    """Wait until the run has written its first chunk of steps (the ``.partial`` MCAP has
    grown past ``size`` bytes: a chunk is about 0.8 MB after LZ4), so that a signal lands in the
    stepping, not in the start-up (the loop compiles or loads before the first step)."""
    deadline = time.monotonic() + timeout
    while not partial.exists() or partial.stat().st_size < size:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the run wrote no steps"
        time.sleep(0.02)


def read_steps(path):
    return read_generic(path)


def assert_contiguous_from_zero(stamps):
    stamps = np.asarray(stamps)
    assert len(stamps) > 0
    np.testing.assert_array_equal(stamps, np.arange(len(stamps)) * T_NS)


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_finalises_mcap_and_rrd_with_every_step(short_scenario, tmp_path, signum, code):
    proc, partial = start_long_run(short_scenario, tmp_path)
    wait_for_steps(proc, partial)
    proc.send_signal(signum)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == code, stderr
    assert "Traceback" not in stderr + stdout
    assert not list(tmp_path.glob("*.partial"))
    steps, events, meta = read_steps(tmp_path / "long.mcap")
    assert_contiguous_from_zero([s for s, _ in steps])
    assert [d.t for _, d in steps[:3]] == [0.0, 0.001, 0.002]
    n = len(steps)
    assert 100 < n < 600_000  # interrupted well inside the run
    assert BLOCK == 1000 and n % BLOCK == 0  # ended after a whole block, every step of it recorded
    assert meta[RESULT_METADATA_NAME]["status"] == "interrupted"
    assert int(meta[RESULT_METADATA_NAME]["steps"]) == n
    assert events[-1].kind == "interrupted" and events[-1].t == pytest.approx(steps[-1][1].t)
    assert "interrupted" in stdout and f"({n} steps" in stdout
    rrd = tmp_path / "long.rrd"
    assert rrd.stat().st_size > 10_000
    rerun = shutil.which("rerun")
    if rerun:
        check = subprocess.run([rerun, "rrd", "verify", str(rrd)], capture_output=True, text=True, timeout=120)
        assert check.returncode == 0, check.stderr


def test_sigkill_leaves_partial_mcap_whose_complete_chunks_stream(short_scenario, tmp_path):
    proc, partial = start_long_run(short_scenario, tmp_path, "--no-rrd")
    deadline = time.monotonic() + 60
    while partial.stat().st_size < 2_000_000:  # complete chunks: 1 MiB uncompressed is about 0.8 MB in the file (LZ4)
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    proc.kill()
    proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert not (tmp_path / "long.mcap").exists()  # never a half-written final name
    stamps = []
    with open(partial, "rb") as f:
        reader = NonSeekingReader(f, decoder_factories=[DecoderFactory()])
        try:
            for _, channel, message, step in reader.iter_decoded_messages(log_time_order=False):
                if channel.topic == STEP_TOPIC:
                    stamps.append(message.log_time)
                    assert step.t * 1e9 == pytest.approx(message.log_time)
        except (McapError, EOFError, ValueError):  # the truncated tail
            pass
    assert len(stamps) > 1000
    assert_contiguous_from_zero(stamps)


class SignalInWrite:
    """A sink that delivers SIGINT to this process in the middle of its second write (on the
    engine's sink thread, after the sinks before it have written the block). Each write is
    slow, so the engine, which hands blocks over faster than they are written, waits for room
    in the sink queue and is still stepping when the signal arrives."""

    def __init__(self, signal_at=2, pause=0.05):
        self.writes = 0
        self.signal_at = signal_at
        self.pause = pause
        self.t = []
        self.ended = False

    def begin(self, setup):
        pass

    def write(self, block):
        self.writes += 1
        self.t.append(np.array(block["t"]))
        time.sleep(self.pause)
        if self.writes == self.signal_at:
            signal.raise_signal(signal.SIGINT)
            self.after_signal = True  # still runs: the signal only ends the run

    def event(self, ev):
        pass

    def end(self, result):
        self.ended = True


def test_signal_inside_a_sink_write_neither_loses_nor_repeats_steps(tmp_path, short_scenario):
    setup = prepare(load_scenario(short_scenario(30.0)))
    probe = SignalInWrite()
    result = simulate(setup, sinks=[McapSink(tmp_path / "a.mcap"), probe])
    assert result.status == "interrupted" and getattr(probe, "after_signal", False)
    assert result.signum == signal.SIGINT
    n = result.log.count
    assert n % BLOCK == 0 and 2 * BLOCK <= n < setup.scenario.n_steps  # stopped after a whole block, well inside the run
    # the sink got every block once, in order
    assert probe.writes == n // BLOCK and probe.ended
    np.testing.assert_array_equal(np.concatenate(probe.t), result.log.column("t"))
    np.testing.assert_array_equal(result.log.column("t"), np.arange(n) * 1e-3)
    steps, events, meta = read_steps(tmp_path / "a.mcap")
    assert_contiguous_from_zero([s for s, _ in steps])
    assert len(steps) == n
    assert [e.kind for e in events] == ["interrupted"]
    assert [e.kind for e in result.events] == ["interrupted"]
    assert meta[RESULT_METADATA_NAME]["status"] == "interrupted"
    assert not list(tmp_path.glob("*.partial"))


def test_check_of_a_run_interrupted_on_the_models_timestep(tmp_path):
    """check re-runs an interrupted recording as far as it got, at the control period of the
    prepared run: read from the file's scenario, it was unknown when the model gives the
    timestep (reacher.xml's <option timestep>), and check failed with PendingError."""
    asked = dataclasses.replace(load_scenario(SCENARIOS / "reacher.yaml"), duration=200.0)
    assert asked.timestep is None and asked.control_period is None
    result = simulate(asked, sinks=[McapSink(tmp_path / "r.mcap"), SignalInWrite()], keep_log=False)
    assert result.status == "interrupted" and 0 < result.steps < prepare(asked).scenario.n_steps
    checked = check_recording(tmp_path / "r.mcap")
    assert checked.comparison.identical and checked.rerun.n_steps == result.steps


def test_check_of_an_interrupted_run_that_recorded_every_kth_step(tmp_path):
    """A run recording every 7th step (run --every) that a signal ended: check re-runs as far
    as its last recorded step, not as far as its count of recorded rows (which re-ran a
    seventh of it and failed: count: recorded 715 messages, new 103)."""
    asked = dataclasses.replace(load_scenario(SCENARIOS / "reacher.yaml"), duration=200.0).with_record_every(7)
    result = simulate(asked, sinks=[McapSink(tmp_path / "r.mcap"), SignalInWrite()], keep_log=False)
    assert result.status == "interrupted"
    checked = check_recording(tmp_path / "r.mcap")
    assert checked.recording.n_steps > 1 and checked.comparison.identical, checked.comparison.first
    assert checked.rerun.n_steps == checked.recording.n_steps


class SignalAfterTheLastBlock(SignalInWrite):
    """A slow sink that delivers SIGINT once the engine has stepped the last block (its
    ``progress`` callback saw every step), while the sinks are still writing the blocks
    handed to them: every step has been run, the recordings are not yet finalised."""

    def __init__(self, total):
        super().__init__(signal_at=0, pause=0.1)
        self.total = total
        self.stepped = 0
        self.signalled = False

    def progress(self, steps):
        self.stepped += steps

    def write(self, block):
        self.writes += 1
        self.t.append(np.array(block["t"]))
        time.sleep(self.pause)
        if self.stepped >= self.total and not self.signalled:
            self.signalled = True
            signal.raise_signal(signal.SIGINT)


def test_signal_while_the_recordings_are_finished_loses_nothing(tmp_path, short_scenario):
    setup = prepare(load_scenario(short_scenario(20.0)))
    probe = SignalAfterTheLastBlock(setup.scenario.n_steps)
    # probe first: the MCAP sink's end (which finalises the file) is handed over after it
    try:
        result = simulate(setup, sinks=[probe, McapSink(tmp_path / "a.mcap")], progress=probe.progress)
    except KeyboardInterrupt:  # reported as this test's failure, not as the end of the session
        time.sleep(1.0)  # let the sink threads finish whatever they were given
        partial = sorted(p.name for p in tmp_path.glob("*.partial"))
        pytest.fail("a SIGINT after the last block, while the sinks were still writing, escaped simulate() as "
                    f"KeyboardInterrupt; left unfinished: {partial or 'nothing'}")
    assert probe.signalled
    n = result.log.count
    assert n == setup.scenario.n_steps or (result.status == "interrupted" and n % BLOCK == 0)
    assert not list(tmp_path.glob("*.partial")), "the MCAP was not finalised"
    steps, _events, meta = read_steps(tmp_path / "a.mcap")
    assert_contiguous_from_zero([s for s, _ in steps])
    assert len(steps) == n
    assert meta[RESULT_METADATA_NAME]["status"] == result.status


def test_signal_before_the_first_step_leaves_no_new_recording_and_the_earlier_one_as_it_was(short_scenario, tmp_path,
                                                                                            monkeypatch, capsys):
    """docs/recordings.md: a signal that arrives while the loop is made ready (before any step)
    ends the command with 130 and removes the run's ``.partial`` files; an earlier recording of
    the same name is not touched."""
    path = short_scenario(0.2)
    assert main(["run", str(path), "--out", str(tmp_path)]) == 0
    earlier = {p.name: p.read_bytes() for p in tmp_path.glob("short.*")}
    assert {"short.mcap", "short.rrd"} <= set(earlier)
    real = engine.ready_loop

    def signalled(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGINT)
        return real(*args, **kwargs)

    monkeypatch.setattr(engine, "ready_loop", signalled)
    capsys.readouterr()
    assert main(["run", str(path), "--out", str(tmp_path)]) == 130
    err = capsys.readouterr().err
    assert "interrupted" in err and "Traceback" not in err
    assert not list(tmp_path.glob("*.partial"))
    assert {p.name: p.read_bytes() for p in tmp_path.glob("short.*")} == earlier
