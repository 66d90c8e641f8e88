"""How outputs are written, when the machine gets in the way: two runs into one folder, a write
the system refuses (a file too large: ``RLIMIT_FSIZE`` in a child process, no root needed), a
folder removed midway, a signal during start-up; and recording less on purpose
(``output.every``). Real processes and real files, read back by their own readers."""

from __future__ import annotations

import csv
import os
import resource
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from ppc_mujoco.errors import WriteError
from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.simulation.prepare import prepare
from ppc_mujoco.sinks.files import AppendFile, atomic_write, temporary_path
from ppc_mujoco.sinks.mcap import McapSink, read_recording
from ppc_mujoco.sinks.replay import check_recording
from ppc_mujoco.sinks.rerun import RerunSink
from ppc_mujoco.spec.scenario import load_scenario

from .conftest import ROOT, SCENARIOS

EXIT_WRITE_FAILED = 4


def command(*args):
    return [sys.executable, "-m", "ppc_mujoco", *args]


def env():
    return dict(os.environ, PYTHONPATH=str(ROOT))


def run_cli(*args, limit=None, timeout=300):
    """``ppc-mujoco ARGS`` in a child process; ``limit``: its RLIMIT_FSIZE [bytes] (with SIGXFSZ
    ignored, so that a write past it fails with EFBIG, 'File too large', as on a full quota)."""
    def lower():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return subprocess.run(command(*args), capture_output=True, text=True, env=env(), timeout=timeout,
                          preexec_fn=lower if limit else None)


@pytest.fixture
def compiled(short_scenario):
    """The compiled loop in the cache before a child runs with a file-size limit (which would
    stop it writing the cache)."""
    simulate(load_scenario(short_scenario(0.01, name="warm")), keep_log=False)


def rrd_verified(path) -> bool:
    rerun = shutil.which("rerun")
    if rerun is None:
        pytest.skip("rerun CLI not on PATH")
    proc = subprocess.run([rerun, "rrd", "verify", str(path)], capture_output=True, text=True, timeout=120)
    return proc.returncode == 0


def one_line(stderr: str) -> str:
    assert "Traceback" not in stderr and stderr.count("\n") == 1, stderr
    return stderr.strip()


# -- concurrent runs -------------------------------------------------------------------------

def test_two_runs_into_one_folder_leave_complete_files(short_scenario, tmp_path):
    """Both write the same names at once: each under a temporary name of its own, moved into
    place whole, so whichever finishes last wins with a complete file; nothing mixed."""
    path = short_scenario(200.0, name="both")  # long enough that both write at once on a loaded machine (40 s ended first)
    out = tmp_path / "out"
    procs = [subprocess.Popen(command("run", str(path), "--out", str(out), "-q"), stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True, env=env()) for _ in range(2)]
    at_once = False  # both writing at the same moment (each its own .partial files)
    deadline = time.monotonic() + 300
    while any(p.poll() is None for p in procs) and time.monotonic() < deadline:
        writers = {f.name.split(".")[1].split("-")[0] for f in out.glob("both.*.partial")} if out.exists() else set()
        at_once = at_once or writers >= {str(p.pid) for p in procs}
        time.sleep(0.005)
    for p in procs:
        err = p.communicate(timeout=60)[1]
        assert p.returncode == 0 and "Traceback" not in err, err
    assert at_once, "the two runs did not write at the same time"
    assert sorted(f.name for f in out.iterdir()) == ["both.mcap", "both.rrd"]  # no .partial left
    check = run_cli("check", str(out / "both.mcap"), "-q")
    assert check.returncode == 0 and check.stdout.startswith("PASS"), check.stdout + check.stderr
    assert rrd_verified(out / "both.rrd")


def test_temporary_names_are_never_shared(tmp_path):
    a, b = temporary_path(tmp_path / "x.mcap"), temporary_path(tmp_path / "x.mcap")
    assert a != b and a.parent == b.parent == tmp_path and a.exists() and b.exists()
    assert a.name.startswith(f"x.{os.getpid()}-") and a.name.endswith(".mcap.partial")


# -- refused writes --------------------------------------------------------------------------

def test_file_too_large_is_one_line_exit_4_and_earlier_recordings_untouched(short_scenario, tmp_path, compiled):
    out = tmp_path / "out"
    earlier = run_cli("run", str(short_scenario(1.0, name="run")), "--out", str(out), "-q")
    assert earlier.returncode == 0, earlier.stderr
    before = {f.name: f.read_bytes() for f in out.iterdir()}
    assert sorted(before) == ["run.mcap", "run.rrd"]
    # the same name, 10 s this time: both files pass 1 MB well before the end
    proc = run_cli("run", str(short_scenario(10.0, name="run")), "--out", str(out), "-q", limit=1_000_000)
    assert proc.returncode == EXIT_WRITE_FAILED
    line = one_line(proc.stderr)
    assert line.startswith(f"ppc-mujoco: error: cannot write {out / 'run.'}") and ": File too large; " in line, line
    assert "unfinished files were removed; earlier files are left as they were" in line
    assert {f.name: f.read_bytes() for f in out.iterdir()} == before  # no partial file, earlier ones byte-identical


def test_sweep_rows_refused_midway_keep_whole_rows_named_in_the_line(tmp_path, compiled):
    sweep = tmp_path / "s.yaml"
    sweep.write_text(f"name: s\nbase: {SCENARIOS / 'paper.yaml'}\nseed: 1\nn: 20\nbatch: 2\nset: {{duration: 0.5}}\n"
                     "vary:\n  controller.phi_hat0: uniform([0.2, 0.2], [0.8, 0.8])\n")
    rows = tmp_path / "rows.csv"
    proc = run_cli("sweep", str(sweep), "--rows", str(rows), "--threads", "1", limit=2_000)
    assert proc.returncode == EXIT_WRITE_FAILED
    line = one_line(proc.stderr)
    assert line.startswith(f"ppc-mujoco: error: cannot write {rows}: File too large; the ")
    assert "rows written before are kept in it, whole" in line and f"--resume {rows} computes the rest" in line
    text = rows.read_text()
    parsed = list(csv.DictReader(text.splitlines()))
    assert text.endswith("\n") and len(parsed) >= 1  # whole rows only, in run order (one thread)
    assert [int(r["run"]) for r in parsed] == list(range(len(parsed))) and all(r["status"] == "completed" for r in parsed)
    # and the resume (no limit now) ends with every row
    done = run_cli("sweep", str(sweep), "--resume", str(rows), "--threads", "1")
    assert done.returncode == 0, done.stderr
    assert [int(r["run"]) for r in csv.DictReader(rows.read_text().splitlines())] == list(range(20))


def test_a_second_sweep_into_the_same_rows_is_refused_in_one_line(tmp_path):
    first = AppendFile(tmp_path / "rows.csv")
    first.write(b"run,x\n")
    with pytest.raises(WriteError) as err:
        AppendFile(tmp_path / "rows.csv")
    assert "another process is writing it" in str(err.value) and "\n" not in str(err.value)
    first.write(b"0,1\n")
    first.close()
    assert (tmp_path / "rows.csv").read_text() == "run,x\n0,1\n"
    again = AppendFile(tmp_path / "rows.csv", keep=6)  # the lock went with the first writer; continue after 6 bytes
    again.write(b"1,2\n")
    again.close()
    assert (tmp_path / "rows.csv").read_text() == "run,x\n1,2\n"


def test_a_table_written_at_once_appears_whole_or_not_at_all(tmp_path):
    table = tmp_path / "t.csv"
    table.write_text("earlier\n")
    with pytest.raises(WriteError) as err, atomic_write(table) as f:
        f.write("half a table")
        raise OSError(28, "No space left on device")
    assert str(err.value) == f"cannot write {table}: No space left on device; {table} is left as it was"
    assert table.read_text() == "earlier\n" and [p.name for p in tmp_path.iterdir()] == ["t.csv"]
    with atomic_write(table) as f:
        f.write("new\n")
    assert table.read_text() == "new\n" and [p.name for p in tmp_path.iterdir()] == ["t.csv"]


class RemoveFolder:
    """A sink that removes the output folder (with the files being written in it) at its first block."""

    def __init__(self, folder):
        self.folder = folder

    def begin(self, setup):
        pass

    def write(self, block):
        if self.folder.exists():
            shutil.rmtree(self.folder)

    def event(self, ev):
        pass

    def end(self, result):
        pass


def test_folder_removed_midway_is_one_write_error(short_scenario, tmp_path):
    out = tmp_path / "out"
    scenario = load_scenario(short_scenario(2.0))
    with pytest.raises(WriteError) as err:
        simulate(scenario, sinks=[McapSink(out / "a.mcap"), RerunSink(out / "a.rrd"), RemoveFolder(out)], keep_log=False)
    text = str(err.value)
    assert text.startswith(f"cannot write {out / 'a.'}") and f"its folder {out} is gone" in text and "\n" not in text
    assert not out.exists()


# -- recording less on purpose ---------------------------------------------------------------

def test_output_every_10_records_a_tenth_of_the_steps_and_check_passes(short_scenario, tmp_path):
    every = short_scenario(2.0, name="tenth", **{"on_violation: continue": "on_violation: continue\noutput:\n  every: 10"})
    scenario = load_scenario(every)
    assert prepare(scenario).scenario.record_every == 10
    result = simulate(scenario, sinks=[McapSink(tmp_path / "tenth.mcap"), RerunSink(tmp_path / "tenth.rrd")], keep_log=True)
    rec = read_recording(tmp_path / "tenth.mcap")
    assert result.steps == 2000 and rec.n_steps == result.log.count == 200 and rec.damage is None
    np.testing.assert_array_equal(rec.step_times, np.arange(200) * 10_000_000)  # t = 0, 10 ms, 20 ms, ...
    assert rec.info["record_every"] == "10" and rec.result["steps"] == "2000"
    # the figures are over every step: the same as a run recording every step
    full = simulate(load_scenario(short_scenario(2.0, name="full")), keep_log=False)
    assert {k: v for k, v in rec.result.items() if k.startswith("metric.")} == {
        f"metric.{k}": repr(v) for k, v in full.metrics.row().items()}
    np.testing.assert_array_equal(result.metrics.max_abs_e, full.metrics.max_abs_e)
    # check re-runs with the recorded decimation, from the attachment or from another scenario file
    assert check_recording(tmp_path / "tenth.mcap").comparison.ok
    assert check_recording(tmp_path / "tenth.mcap", against=short_scenario(2.0, name="other")).comparison.ok
    assert rrd_verified(tmp_path / "tenth.rrd")


@pytest.mark.parametrize("block, key", [("every: 0", "output.every"), ("every: 2.5", "output.every"),
                                        ("period: 0.0015", "output.period"), ("every: 2\n  period: 0.002", "output")])
def test_bad_output_rate_is_one_line_naming_the_key(short_scenario, block, key):
    from ppc_mujoco.errors import ScenarioError

    path = short_scenario(1.0, **{"on_violation: continue": f"on_violation: continue\noutput:\n  {block}"})
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert str(err.value).startswith(f"{path}: {key}: ") and "\n" not in str(err.value)


def test_output_period_is_every_n_control_steps(short_scenario):
    path = short_scenario(1.0, **{"on_violation: continue": "on_violation: continue\noutput:\n  period: 0.01"})
    assert prepare(load_scenario(path)).scenario.record_every == 10


# -- SIGINT at start-up ----------------------------------------------------------------------

@pytest.mark.parametrize("module", ["ppc_mujoco", "ppc_mujoco.entry"])
def test_the_entry_point_imports_nothing_heavy(module):
    # what the console script and `python -m ppc_mujoco` import before the signal handlers are in place
    code = f"import sys, {module}; print(sorted(m for m in ('numba', 'mujoco', 'rerun', 'numpy', 'pydantic') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env(), timeout=60)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr


def test_the_package_root_loads_the_api_on_first_use():
    code = ("import sys, ppc_mujoco as p; before = 'mujoco' in sys.modules; "
            "print(before, p.run.__module__, p.Scenario.__module__, p.Event.__module__, 'run' in dir(p))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env(), timeout=120)
    assert out.stdout.split() == ["False", "ppc_mujoco.api", "ppc_mujoco.spec.scenario", "ppc_mujoco.simulation.results", "True"], out.stderr


@pytest.mark.parametrize("loaded", ["numpy", "llvmlite", "libmujoco"])
def test_sigint_during_start_up_is_one_line_exit_130(tmp_path, loaded):
    """SIGINT as soon as the child has mapped ``loaded`` (the heavy imports are under way:
    NumPy, numba's LLVM, MuJoCo's library)."""
    out = tmp_path / "out"
    proc = subprocess.Popen(command("run", str(SCENARIOS / "paper.yaml"), "--out", str(out), "-q"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env())
    deadline = time.monotonic() + 60
    maps = f"/proc/{proc.pid}/maps"
    while proc.poll() is None and time.monotonic() < deadline:
        try:
            with open(maps) as f:
                if loaded in f.read():
                    break
        except OSError:
            pass
        time.sleep(0.002)
    proc.send_signal(signal.SIGINT)
    _stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "Traceback" not in stderr, stderr
    assert stderr == "ppc-mujoco: interrupted\n" and not out.exists()
