"""What a newcomer meets on a fresh machine (issue 18): the versions a recording was made with
named before `check`'s verdict, Ctrl-C through the Python API, the first run's compile notice,
and the smaller messages of a first walk through the README. Each case was silent, misleading
or a flood before."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import mujoco
import pytest

from ppc_mujoco.api import SweepRows
from ppc_mujoco.apps.sweep import load_sweep
from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.sinks.mcap import McapSink, read_recording
from ppc_mujoco.spec.scenario import load_scenario
from ppc_mujoco.version import dependency_versions

from .conftest import ROOT
from .mcap_edit import edited_copy
from .test_input_lines import one_line, run_main


@pytest.fixture
def recording(short_scenario, tmp_path) -> Path:
    path = tmp_path / "short.mcap"
    simulate(load_scenario(short_scenario(0.5)), sinks=[McapSink(path)], keep_log=False)
    return path


def test_a_recording_names_the_versions_that_decide_its_bits(recording):
    rec = read_recording(recording)
    assert rec.dependency_versions() == dependency_versions()
    assert rec.info["mujoco_version"] == mujoco.__version__ and rec.info["numba_version"] and rec.info["numpy_version"]


def test_check_names_another_mujoco_version_before_its_verdict(recording, tmp_path, capsys):
    def older(meta):
        meta["ppc_mujoco"]["mujoco_version"] = "3.9.9"
        meta["ppc_mujoco"]["numba_version"] = "0.1.0"

    other = edited_copy(recording, tmp_path / "older.mcap", edit_metadata=older)
    assert run_main("check", str(other)) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == (f"note: {other} was recorded with other versions than the re-run: MuJoCo 3.9.9 (recorded) against "
                      f"{mujoco.__version__} (here); numba 0.1.0 (recorded) against {dependency_versions()['numba']} (here)")
    assert out[1].startswith("PASS"), out
    assert run_main("check", str(recording)) == 0  # the same versions: no note
    assert capsys.readouterr().out.startswith("PASS")
    assert run_main("diff", str(recording), str(other)) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.startswith(f"note: {recording} was recorded with other versions than the other recording: MuJoCo "
                            f"{mujoco.__version__} against 3.9.9"), first


API_LOOP = """
import sys, ppc_mujoco
out = sys.argv[1]
for i in range(3):
    print("run", i, flush=True)
    ppc_mujoco.run(sys.argv[2], {"duration": 600.0}, out=out, rrd=False)
print("the loop went on", flush=True)
"""


def test_ctrl_c_in_the_api_stops_the_loop_with_its_files_complete(short_scenario, tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-c", API_LOOP, str(out), str(short_scenario(600.0, name="long"))],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    deadline = time.monotonic() + 300
    while not any(p.stat().st_size > 200_000 for p in out.glob("long.*.mcap.partial")):  # stepping, past a chunk
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the run wrote no steps"
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert stdout.splitlines() == ["run 0"], stdout  # the first Ctrl-C ended the loop
    assert proc.returncode == -signal.SIGINT and stderr.rstrip().endswith("KeyboardInterrupt"), stderr  # Python exits as by the signal
    rec = read_recording(out / "long.mcap")  # finished before the interrupt reached the caller
    assert rec.damage is None and rec.result["status"] == "interrupted" and rec.n_steps > 0
    assert not list(out.glob("*.partial"))


def test_the_loop_says_it_compiles_when_its_cache_has_never_held_it_and_compiles_once_for_two_runs(tmp_path):
    # The loop is in this process's cache already (or loads from it); with the markers of
    # earlier compilations gone, the run says that it compiles before the first step. Two
    # such runs at once on an empty cache: one compiles, the other waits for it (saying that
    # the loop compiles) and loads it from the cache instead of compiling it too.
    script = textwrap.dedent("""
        import sys
        from pathlib import Path
        from ppc_mujoco.api import load_scenario
        from ppc_mujoco.apps.notices import compile_notice
        from ppc_mujoco.simulation import loop
        from ppc_mujoco.simulation.engine import simulate
        loop.loop_function()
        for marker in Path(loop._COMPILED["cache_dir"]).glob("run_rows-*.compiled"):
            marker.unlink()
        result = simulate(load_scenario("paper", {"duration": 0.1}), keep_log=False, compiling=compile_notice(sys.stdout))
        print("compiled" if result.loop_ready.compiled else "loaded", f"{result.loop_ready.seconds:.3f}")
        result = simulate(load_scenario("paper", {"duration": 0.1}), keep_log=False, compiling=compile_notice(sys.stdout))
        print("again", result.loop_ready.seconds)
    """)
    cache = tmp_path / "cache"
    env = dict(os.environ, PPC_MUJOCO_CACHE_DIR=str(cache))
    procs = [subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
             for _ in range(2)]
    outputs = [proc.communicate(timeout=900) for proc in procs]
    for proc, (_, stderr) in zip(procs, outputs):
        assert proc.returncode == 0, stderr
    said = sorted(stdout.splitlines() for stdout, _ in outputs)
    for lines in said:
        assert lines[0].startswith("ppc-mujoco: compiling the control loop once for this kind of scenario ("), said
        assert lines[-1] == "again 0.0", said
    verdicts = sorted(next(line.split()[0] for line in lines if line.startswith(("compiled ", "loaded "))) for lines in said)
    assert verdicts == ["compiled", "loaded"], said  # not compiled twice
    assert list(cache.glob("numba-*/run_rows-*.compiled"))  # the next process loads it without a word
    proc = subprocess.run([sys.executable, "-c", script.replace("marker.unlink()", "pass")], capture_output=True, text=True,
                          env=env, timeout=900)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines()[0].startswith("loaded "), proc.stdout


def test_a_shipped_scenario_path_from_another_folder_gets_a_hint(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert run_main("run", "scenarios/paper.yaml") == 2
    assert one_line(capsys) == "ppc-mujoco: error: scenarios/paper.yaml: no such file (did you mean the shipped scenario 'paper'?)"


def test_an_mjcf_given_as_a_scenario_is_named_as_a_model(capsys):
    model = ROOT / "models" / "two_link.xml"
    assert run_main("run", str(model)) == 2
    line = one_line(capsys)
    assert line.startswith(f"ppc-mujoco: error: {model}: is an MJCF model, not a scenario: a scenario names it (model: {model})"), line


def test_check_against_a_shipped_name(recording, capsys):
    assert run_main("check", str(recording), "--against", "three_dof") == 1  # another arm: drift, not "no such file"
    assert "a re-run of three_dof" in capsys.readouterr().out


def test_an_out_folder_that_cannot_be_made_says_so(capsys):
    assert run_main("run", "paper", "--out", "/proc/ppc-mujoco-x", "-q") == 4
    line = one_line(capsys)
    assert "cannot make its folder /proc/ppc-mujoco-x" in line and "gone" not in line, line


@pytest.mark.parametrize("command", ["check", "plot", "diff"])
def test_an_rrd_given_for_a_recording_points_to_the_mcap_beside_it(recording, tmp_path, capsys, command):
    rrd = recording.with_suffix(".rrd")
    rrd.write_bytes(b"RRF2" + bytes(100))
    argv = [command, str(rrd)] + ([str(recording)] if command == "diff" else []) + (["--out", str(tmp_path / "f")] if command == "plot" else [])
    assert run_main(*argv) == 2
    line = one_line(capsys)
    assert f"{rrd}: a Rerun file, not an MCAP recording" in line and f"({recording}, written with it)" in line, line


def test_a_recording_and_a_sweep_print_in_a_line(recording):
    # printed in a notebook, they flooded 11 150 and 27 262 characters
    assert len(repr(read_recording(recording))) < 400
    sweep = load_sweep(ROOT / "scenarios" / "sweeps" / "phi_hat0.yaml")
    fake_rows = [{"run": i, "bound_held": True, "max_ratio": 0.9} for i in range(1000)]
    shown = repr(SweepRows(sweep, fake_rows, {"runs": 1000, "violations": 0, "rate": 0.0, "ci": (0.0, 0.0038)}, None, None))
    assert len(shown) < 300 and "1000 of" in shown and "rate 0.000" in shown, shown


def test_what_runs_write_in_any_folder_of_the_checkout_is_ignored():
    if not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    for path in ("runs/paper.mcap", "examples/runs/paper.rrd"):
        proc = subprocess.run(["git", "check-ignore", "-q", path], cwd=ROOT)
        assert proc.returncode == 0, f"{path} is not ignored"


def test_ci_runs_exactly_the_readme_test_command():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    command = next(line.strip() for line in readme.splitlines() if "pip install -e '.[test]'" in line and "pytest" in line)
    assert command.replace("pip install", "pip install -q") in ci, (command, ci)


def test_view_with_a_stale_display_is_one_line(tmp_path):
    # a DISPLAY that no X server answers: the native viewer fails; Rerun's own log lines
    # (INFO, the container warning) came before our line
    env = dict(os.environ, DISPLAY=":97", WAYLAND_DISPLAY="")
    env.pop("WAYLAND_DISPLAY")
    proc = subprocess.run([sys.executable, "-m", "ppc_mujoco", "view", str(ROOT / "recordings" / "paper.mcap")],
                          capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.splitlines() == ["ppc-mujoco: error: the native viewer could not open a window (no usable display or GPU "
                                        "here): use --web to serve the web viewer and open the printed URL"], proc.stderr


def test_ctrl_c_while_the_loop_compiles_stops_at_once_and_keeps_the_earlier_recording(recording, tmp_path):
    # an empty cache: the run compiles; Ctrl-C once it says so stops it then (not after the
    # compilation, tens of seconds later), removes its unfinished files and keeps the earlier ones
    out = tmp_path / "out"
    out.mkdir()
    earlier = recording.read_bytes()
    (out / "short.mcap").write_bytes(earlier)
    scenario = recording.parent / "short.yaml"
    env = dict(os.environ, PPC_MUJOCO_CACHE_DIR=str(tmp_path / "cache"))
    proc = subprocess.Popen([sys.executable, "-m", "ppc_mujoco", "run", str(scenario), "--out", str(out), "--no-rrd"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path)
    assert proc.stderr is not None
    first = proc.stderr.readline()
    assert first.startswith("ppc-mujoco: compiling the control loop once"), first
    time.sleep(0.5)
    signalled = time.monotonic()
    proc.send_signal(signal.SIGINT)
    _stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 130, stderr
    assert time.monotonic() - signalled < 20, "the run went on compiling"
    assert stderr.strip().splitlines()[-1] == "ppc-mujoco: interrupted" and "Traceback" not in stderr, stderr
    assert (out / "short.mcap").read_bytes() == earlier  # not replaced by a recording of no step
    assert not list(out.glob("*.partial"))


def test_a_sigint_the_caller_ignores_leaves_the_run_alone(short_scenario, tmp_path):
    # a process started with '&' from a script ignores SIGINT; the run must not take it up
    proc = subprocess.Popen([sys.executable, "-m", "ppc_mujoco", "run", str(short_scenario(30.0)), "--out", str(tmp_path),
                             "--no-rrd"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    deadline = time.monotonic() + 300
    while not any(p.stat().st_size > 200_000 for p in tmp_path.glob("short.*.mcap.partial")):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the run wrote no steps"
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr
    assert "completed (30000 steps" in stdout, stdout
