"""Hostile input and half-finished writes (issue 23): a run's files put in place together or
not at all, resumed rows verified, bounded reading, counts in range, ``check`` of the
container. Real runs, real files, the real command line in child processes."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ppc_mujoco.apps import estimate
from ppc_mujoco.apps.sweep import ResumeError, load_sweep, run_sweep
from ppc_mujoco.apps.sweep_files import SweepPaths, _digest, row_key
from ppc_mujoco.errors import PpcError, RecordingError, ScenarioError, WriteError
from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.simulation.prepare import prepare
from ppc_mujoco.sinks import files
from ppc_mujoco.sinks.mcap import McapSink, read_recording
from ppc_mujoco.sinks.replay import check_recording
from ppc_mujoco.sinks.rerun import RerunSink
from ppc_mujoco.spec.scenario import load_scenario

from .conftest import ROOT
from .mcap_edit import edited_copy

EXIT_BAD_INPUT = 2
EXIT_WRITE_FAILED = 4


def run_cli(*args, timeout=300, cwd=None):
    return subprocess.run([sys.executable, "-m", "ppc_mujoco", *args], capture_output=True, text=True,
                          env=dict(os.environ, PYTHONPATH=str(ROOT)), timeout=timeout, cwd=cwd)


def one_line(stderr: str) -> str:
    assert "Traceback" not in stderr and stderr.count("\n") == 1, stderr
    return stderr.strip()


def contents(folder: Path) -> dict[str, bytes]:
    return {f.name: (f.read_bytes() if f.is_file() else b"<folder>") for f in sorted(folder.iterdir())}


# -- a run's files together or not at all ------------------------------------------------------

@pytest.fixture
def earlier_run(short_scenario, tmp_path):
    """A folder with an earlier run's ``run.mcap`` and ``run.rrd`` (0.2 s); returns (the scenario
    of a new run of the same name, 0.3 s: other files; the folder)."""
    out = tmp_path / "out"
    simulate(load_scenario(short_scenario(0.2, name="run")), sinks=[McapSink(out / "run.mcap"),
                                                                 RerunSink(out / "run.rrd")], keep_log=False)
    return short_scenario(0.3, name="run"), out


def test_a_destination_that_is_a_folder_is_refused_before_anything_moves(earlier_run):
    """``X/run.rrd`` a folder beside an earlier ``X/run.mcap``: exit 4, and the earlier
    ``.mcap`` is still there (it was replaced by the new run's while the line said it was kept)."""
    path, out = earlier_run
    (out / "run.rrd").unlink()
    (out / "run.rrd").mkdir()
    before = contents(out)
    proc = run_cli("run", str(path), "--out", str(out), "-q")
    assert proc.returncode == EXIT_WRITE_FAILED, proc.stderr
    line = one_line(proc.stderr)
    assert f"cannot write {out / 'run.rrd'}: it is a folder" in line, line
    assert contents(out) == before


class FolderAtEnd:
    """A sink that, when the run ends, makes a folder where another sink's file is to go (the
    destination changes while the run goes)."""

    def __init__(self, where: Path):
        self.where = where

    def begin(self, setup): pass
    def write(self, block): pass
    def event(self, ev): pass

    def end(self, result):
        self.where.mkdir()


def test_a_destination_turned_into_a_folder_during_the_run_moves_nothing(earlier_run):
    path, out = earlier_run
    (out / "run.rrd").unlink()
    before = contents(out)
    sinks = [McapSink(out / "run.mcap"), RerunSink(out / "run.rrd"), FolderAtEnd(out / "run.rrd")]
    with pytest.raises(WriteError, match="it is a folder.*earlier files are left as they were"):
        simulate(load_scenario(path), sinks=sinks, keep_log=False)
    assert {k: v for k, v in contents(out).items() if k != "run.rrd"} == before


def test_an_immutable_earlier_file_leaves_both_earlier_files_as_they_were(earlier_run):
    """The ``.rrd`` cannot be replaced (``chattr +i``): the new ``.mcap``, moved first, is taken
    back and the earlier one restored; nothing else is left in the folder."""
    path, out = earlier_run
    chattr = shutil.which("chattr")
    if chattr is None or os.geteuid() != 0:
        pytest.skip("needs chattr and root")
    target = out / "run.rrd"
    if subprocess.run([chattr, "+i", str(target)], capture_output=True).returncode != 0:
        pytest.skip("this filesystem has no immutable files")
    try:
        before = contents(out)
        proc = run_cli("run", str(path), "--out", str(out), "-q")
        assert proc.returncode == EXIT_WRITE_FAILED, proc.stderr
        line = one_line(proc.stderr)
        assert f"cannot write {target}: Operation not permitted" in line, line
        assert "earlier files are left as they were" in line
        assert contents(out) == before
    finally:
        subprocess.run([chattr, "-i", str(target)], capture_output=True)


# -- resumed rows verified ----------------------------------------------------------------------

ROWS_SWEEP = "seed: 3\nn: 4\nbatch: 2\nset: {duration: 0.2}\nvary:\n  controller.phi_hat0: uniform([0.2, 0.2], [0.8, 0.8])\n"


@pytest.fixture(scope="module")
def finished_rows(tmp_path_factory):
    """A finished 4-run sweep: (sweep file, its rows CSV)."""
    from .test_sweep import write_sweep

    tmp = tmp_path_factory.mktemp("rows")
    path = write_sweep(tmp, ROWS_SWEEP, name="r")
    run_sweep(load_sweep(path), rows_path=tmp / "r.csv", out=tmp, threads=1)
    return path, tmp / "r.csv"


def copy_rows(finished, dst: Path, edit=None, edit_provenance=None) -> Path:
    """The finished rows (and provenance) copied into ``dst``, the CSV's text through ``edit``."""
    _, rows = finished
    a, b = SweepPaths.of(rows), SweepPaths.of(dst / rows.name)
    data = a.csv.read_bytes()
    b.csv.write_bytes(edit(data) if edit else data)
    prov = a.provenance.read_bytes()
    b.provenance.write_bytes(edit_provenance(prov) if edit_provenance else prov)
    return b.csv


def first_row_cell(data: bytes, column: str, new: str) -> bytes:
    lines = data.decode().split("\n")
    header = lines[0].split(",")
    cells = lines[1].split(",")
    cells[header.index(column)] = new
    lines[1] = ",".join(cells)
    return "\n".join(lines).encode()


def swap_cells(data: bytes, a: str, b: str) -> bytes:
    lines = data.decode().split("\n")
    header = lines[0].split(",")
    cells = lines[1].split(",")
    i, j = header.index(a), header.index(b)
    cells[i], cells[j] = cells[j], cells[i]
    lines[1] = ",".join(cells)
    return "\n".join(lines).encode()


def test_a_finished_rows_file_resumes_to_the_same_rows(finished_rows, tmp_path):
    path, rows = finished_rows
    again = run_sweep(load_sweep(path), rows_path=copy_rows(finished_rows, tmp_path), out=tmp_path, threads=1, resume=True)
    assert again.resumed == 4 and again.computed == 0
    assert SweepPaths.of(tmp_path / rows.name).csv.read_bytes() == rows.read_bytes()


@pytest.mark.parametrize("edit, says", [
    (lambda d: first_row_cell(d, "max_ratio_e1", "0.999999999"), "line 2 (run '0'): its cells do not match its digest"),
    (lambda d: first_row_cell(d, "bound_held", "False"), "line 2 (run '0'): its cells do not match its digest"),
    (lambda d: first_row_cell(d, "status", "stopped"), "line 2 (run '0'): its cells do not match its digest"),
    (lambda d: first_row_cell(d, "steps", "7"), "line 2 (run '0'): its cells do not match its digest"),
    (lambda d: d.replace(b"max_ratio_e1", b"max_ratio_e9", 1), "its cells do not match its digest"),
    (lambda d: swap_cells(d, "rms_e1", "rms_e2"), "line 2 (run '0'): its cells do not match its digest"),
    (lambda d: b"\n".join(line[: line.rfind(b",", 0, line.rfind(b","))] if k == 2 else line
                          for k, line in enumerate(d.split(b"\n"))), "line 3 (run '1') has"),
    (lambda d: d.replace(b"\n", b"\xff\xfe\n", 2), "not UTF-8 text"),
    (lambda d: d.replace(b"completed", b"comp\x00leted", 1), "line 2 (run '0'): its cells do not match its digest"),
    (lambda d: first_row_cell(d, "bound_held", "Yes"), "its cells do not match its digest"),
    (lambda d: first_row_cell(d, "rms_e1", "abc"), "its cells do not match its digest"),
    (lambda d: d.replace(b",digest\r\n", b"\r\n", 1), "does not end with its 'digest' column"),
], ids=["result number", "bound_held", "status", "steps", "renamed header", "cells moved", "row cut short",
        "invalid UTF-8", "NUL byte", "Yes", "abc", "header without digest"])
def test_edited_or_malformed_rows_are_refused_in_one_line(finished_rows, tmp_path, edit, says):
    path, _ = finished_rows
    rows = copy_rows(finished_rows, tmp_path, edit)
    with pytest.raises(PpcError) as info:
        run_sweep(load_sweep(path), rows_path=rows, out=tmp_path, threads=1, resume=True)
    line = str(info.value)
    assert line.startswith(f"{rows}: ") and says in line and "\n" not in line, line


def test_a_forged_digest_on_malformed_cells_is_one_line_not_a_traceback(finished_rows, tmp_path):
    """Cells that carry a right digest but no value of their column ('Yes', 'abc') are refused
    in one line naming the run and the column (was KeyError: 'Yes', ValueError)."""
    path, _ = finished_rows
    key = row_key(json.loads(SweepPaths.of(finished_rows[1]).provenance.read_text()))
    for column, bad in (("bound_held", "Yes"), ("rms_e1", "abc"), ("steps", "1.5")):
        def forge(data: bytes, column=column, bad=bad) -> bytes:
            lines = data.decode().split("\n")
            header = lines[0].split(",")
            cells = lines[1].split(",")
            cells[header.index(column)] = bad
            cells[-1] = _digest(key, header[:-1], cells[:-1])
            lines[1] = ",".join(cells)
            return "\n".join(lines).encode()

        rows = copy_rows(finished_rows, tmp_path, forge)
        with pytest.raises(ResumeError, match=f"run 0, column {column}: '{bad}' is not a value of that column"):
            run_sweep(load_sweep(path), rows_path=rows, out=tmp_path, threads=1, resume=True)


@pytest.mark.parametrize("edit, says", [
    (lambda p: p.replace(b'"sha256": {', b'"sha256": "x", "was": {', 1), "sha256: expected an object, got 'x'"),
    (lambda p: p.replace(b'"runs": 4', b'"runs": "4"', 1), "runs: expected a int, got '4'"),
    (lambda p: p.replace(b"ppc-mujoco sweep rows 2", b"ppc-mujoco sweep rows 1", 1),
     "rows written by an earlier ppc-mujoco (format 'ppc-mujoco sweep rows 1'): its rows carry no digests"),
    (lambda p: b"[" * 100_000, "cannot read it"),
    (lambda p: b"\xff" + p, "cannot read it"),
], ids=["sha256 a string", "runs a string", "format 1", "deep json", "not UTF-8"])
def test_malformed_provenance_is_refused_in_one_line(finished_rows, tmp_path, edit, says):
    path, _ = finished_rows
    rows = copy_rows(finished_rows, tmp_path, edit_provenance=edit)
    with pytest.raises(PpcError) as info:
        run_sweep(load_sweep(path), rows_path=rows, out=tmp_path, threads=1, resume=True)
    line = str(info.value)
    assert says in line and "\n" not in line, line


def test_an_edited_row_on_the_command_line_is_one_line_exit_2(finished_rows, tmp_path):
    path, _ = finished_rows
    rows = copy_rows(finished_rows, tmp_path, lambda d: first_row_cell(d, "max_ratio_e1", "0.999999999"))
    proc = run_cli("sweep", str(path), "--resume", str(rows), "--threads", "1")
    assert proc.returncode == EXIT_BAD_INPUT
    assert "line 2 (run '0'): its cells do not match its digest" in one_line(proc.stderr)
    assert not SweepPaths.of(rows).parquet.exists()


# -- bounded reading ----------------------------------------------------------------------------

@pytest.mark.parametrize("command", [["run"], ["validate"], ["check"], ["diff", "/dev/zero"], ["plot"], ["sweep"],
                                     ["view"], ["study"]])
def test_a_device_given_as_a_file_is_one_line_saying_so(command):
    """``/dev/zero`` was read without end (2 GB, then MemoryError or the OOM killer); ``view``
    said 'no such file'."""
    proc = run_cli(*command, "/dev/zero", timeout=120)
    assert proc.returncode == EXIT_BAD_INPUT, proc.stderr
    assert "character device" in one_line(proc.stderr)


def test_fifo_dev_null_and_oversized_files_are_refused_without_reading(tmp_path, short_scenario):
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)
    big = tmp_path / "big.yaml"
    big.write_bytes(b"name: big\n" + b"# " + b"x" * (5 * 2**20) + b"\n")
    model_null = short_scenario(0.1, name="nullmodel")
    model_null.write_text(model_null.read_text().replace(f"model: {ROOT / 'models' / 'two_link.xml'}", "model: /dev/null"))
    sweep = tmp_path / "s.yaml"
    sweep.write_text("name: s\nbase: /dev/zero\nn: 2\nvary:\n  controller.phi_hat0: uniform([0.2, 0.2], [0.8, 0.8])\n")
    proc = run_cli("validate", str(fifo), str(big), "/dev/null", str(model_null), timeout=120)
    assert proc.returncode == EXIT_BAD_INPUT and "Traceback" not in proc.stderr
    lines = proc.stderr.strip().split("\n")
    assert len(lines) == 4, proc.stderr
    assert f"{fifo}: cannot read: it is a FIFO (named pipe), not a regular file" in lines[0]
    assert f"{big}: cannot read: 5.0 MiB, more than the 4.0 MiB an input file may hold" in lines[1]
    assert "/dev/null: cannot read: it is a character device" in lines[2]
    assert "model: expected an MJCF file, but /dev/null is a character device" in lines[3]
    proc = run_cli("sweep", str(sweep), timeout=120)
    assert proc.returncode == EXIT_BAD_INPUT
    assert "base: cannot read the base scenario /dev/zero: it is a character device" in one_line(proc.stderr)


def test_resume_of_a_device_says_what_it_is(finished_rows):
    path, _ = finished_rows
    proc = run_cli("sweep", str(path), "--resume", "/dev/zero", timeout=120)
    assert proc.returncode == EXIT_BAD_INPUT
    assert "--resume /dev/zero: it is a character device, not a file" in one_line(proc.stderr)


BOMB = "".join(f"l{k}: &l{k} [{', '.join([f'*l{k - 1}'] * 9)}]\n" for k in range(1, 10))


@pytest.mark.parametrize("where", ["scenario", "sweep"])
def test_a_yaml_alias_bomb_is_refused_at_once(tmp_path, short_scenario, where):
    """'Billion laughs': nine lines that expand to 9^9 values hung the key walk at 100 % CPU."""
    bomb = "l0: &l0 [x]\n" + BOMB
    if where == "scenario":
        path = short_scenario(0.1, name="bomb")
        path.write_text(path.read_text() + bomb)
    else:
        path = tmp_path / "bomb.yaml"
        path.write_text(f"name: bomb\nbase: {ROOT / 'scenarios' / 'paper.yaml'}\nn: 2\n{bomb}")
    proc = run_cli("validate" if where == "scenario" else "sweep", str(path), timeout=60)
    assert proc.returncode == EXIT_BAD_INPUT
    assert "an alias (*l0) is not accepted here" in one_line(proc.stderr)


def test_numbers_written_1e7_are_numbers(short_scenario):
    """YAML 1.1 reads ``1e7`` and ``2.0e0`` as strings ('expected a number, got '2.0e0'')."""
    path = short_scenario(0.5, name="expo")
    path.write_text(path.read_text().replace("duration: 0.5", "duration: 5e-1"))
    assert load_scenario(path).duration == 0.5


# -- counts in range ----------------------------------------------------------------------------

@pytest.mark.parametrize("old, new, key", [
    ("timestep: 0.001 ", "timestep: 5.0e-324 ", "timestep: control_period 0.001 s is inf physics steps"),
    ("timestep: 0.001 ", "timestep: 1.0e-300 ", "timestep: control_period 0.001 s is 1e+297 physics steps"),
    ("duration: 1.0 ", "duration: 1.0e+308 ", "duration: 1e+308 s is inf control steps"),
    ("duration: 1.0 ", "duration: 1.0e+300 ", "duration: 1e+300 s is 1e+303 control steps"),
], ids=["timestep 5e-324", "timestep 1e-300", "duration 1e308", "duration 1e300"])
def test_counts_out_of_range_are_one_line_naming_the_key(short_scenario, old, new, key):
    """Were OverflowError tracebacks (exit 1, check's code for drift) or 'ok' from validate."""
    path = short_scenario(1.0, name="counts")
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(ScenarioError) as info:
        prepare(load_scenario(path))
    assert f"{path}: {key}" in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("output, says", [
    ("output: {every: 99999999999999999999999}", "output.every: expected a number <= 9.0072e+15"),
    ("output: {period: 1.0e+300}", "output.period: 1e+300 s is 1e+300 control periods; at most 2^53"),
])
def test_recording_rates_out_of_range_are_one_line(short_scenario, output, says):
    path = short_scenario(1.0, name="rate", **{"control_period: 0.001": "control_period: 1.0"})
    path.write_text(path.read_text() + f"\n{output}\n")
    with pytest.raises(ScenarioError, match=re.escape(says)):
        load_scenario(path)


def test_huge_every_and_a_sweep_over_a_tiny_timestep_are_exit_2(short_scenario, tmp_path):
    proc = run_cli("run", str(short_scenario(0.1, name="every")), "--every", "99999999999999999999999", "--out",
                   str(tmp_path / "out"), "-q", timeout=120)
    assert proc.returncode == EXIT_BAD_INPUT and "output.every: expected a whole number of control steps from 1 to 2^53" \
        in one_line(proc.stderr)
    sweep = tmp_path / "tiny.yaml"
    sweep.write_text(f"name: tiny\nbase: {ROOT / 'scenarios' / 'paper.yaml'}\nvary:\n  timestep: [0.001, 5.0e-324]\n")
    proc = run_cli("sweep", str(sweep), "--out", str(tmp_path / "out"), timeout=120)
    assert proc.returncode == EXIT_BAD_INPUT
    assert "timestep" in one_line(proc.stderr) and "physics steps" in proc.stderr


# -- check verifies the container ---------------------------------------------------------------

@pytest.fixture(scope="module")
def short_recording(tmp_path_factory):
    """A finished 0.2 s recording of the paper scenario."""
    from .conftest import short_scenario_text

    tmp = tmp_path_factory.mktemp("rec")
    path = tmp / "short.yaml"
    path.write_text(short_scenario_text(0.2).replace("name: paper\n", "name: short\n", 1)
                    .replace("model: ../models/two_link.xml", f"model: {ROOT / 'models' / 'two_link.xml'}"))
    simulate(load_scenario(path), sinks=[McapSink(tmp / "short.mcap")], keep_log=False)
    return tmp / "short.mcap"


def test_a_finished_recording_passes_check(short_recording):
    res = check_recording(short_recording)
    assert res.recording.damage is None and res.comparison.ok


def test_bytes_after_the_end_are_damage_and_check_refuses(short_recording, tmp_path):
    """1000 bytes of garbage after the closing magic passed check, diff, view and plot."""
    bad = tmp_path / "tail.mcap"
    bad.write_bytes(short_recording.read_bytes() + b"\x00garbage" * 125)
    assert "1000 bytes after the end of the MCAP data" in read_recording(bad).damage
    proc = run_cli("check", str(bad), timeout=120)
    assert proc.returncode == EXIT_BAD_INPUT
    assert "1000 bytes after the end of the MCAP data" in one_line(proc.stderr) and "PASS" not in proc.stdout


def test_a_damaged_attachment_fails_its_crc(short_recording, tmp_path):
    data = bytearray(short_recording.read_bytes())
    at = data.find(b"application/yaml") + len("application/yaml") + 8 + 30  # inside the scenario's text
    data[at] = ord("#") if data[at] != ord("#") else ord(" ")
    bad = tmp_path / "crc.mcap"
    bad.write_bytes(bytes(data))
    assert "attachment 'short.yaml': its CRC does not match its bytes" in read_recording(bad).damage


@pytest.mark.parametrize("change, says", [
    (lambda m: m["ppc_mujoco"].update(contract_version="99"), "MCAP contract version '99', which this ppc-mujoco does not know"),
    (lambda m: m["ppc_mujoco"].update(contract_version="3"), "made under MCAP contract version 3"),
    (lambda m: m["ppc_mujoco.result"].update(steps="-5"), "result steps is '-5', expected a whole number"),
    (lambda m: m["ppc_mujoco.result"].update(status="done"), "result status is 'done'"),
    (lambda m: m["ppc_mujoco.result"].update({"metric.u_peak": "lots"}), "result metric.u_peak is 'lots'"),
    (lambda m: m["ppc_mujoco"].update(record_every="9" * 30), "metadata record_every is '999"),
], ids=["contract 99", "contract 3", "steps -5", "status", "metric", "record_every"])
def test_check_refuses_a_recording_it_cannot_vouch_for(short_recording, tmp_path, change, says):
    bad = edited_copy(short_recording, tmp_path / "meta.mcap", edit_metadata=change)
    with pytest.raises(RecordingError, match=re.escape(says)):
        check_recording(bad)


def test_a_partial_file_is_never_taken_for_a_recording(short_recording, tmp_path):
    left = tmp_path / "short.1234-abcd.mcap.partial"
    left.write_bytes(short_recording.read_bytes())
    proc = run_cli("check", str(left), timeout=120)
    assert proc.returncode == EXIT_BAD_INPUT and "the unfinished output of a run" in one_line(proc.stderr)


# -- work estimated before it starts ------------------------------------------------------------

def huge_grid_sweep(tmp_path, body: str = "") -> Path:
    """A sweep over a 10^12-run grid (four grids of 1000 values, runs of 0.01-0.09 s)."""
    kv = ", ".join(f"[{1000 + i}, {600 + i}]" for i in range(1000))
    q = ", ".join(f"[0.{i % 9 + 1}, 0.{i % 7 + 1}]" for i in range(1000))
    lines = f"  physics.kv: [{kv}]\n  controller.phi_hat0: [{q}]\n"
    k = ", ".join(f"[{1 + i / 1000}, 1.0]" for i in range(1000))
    dur = ", ".join(f"0.0{i % 9 + 1}" for i in range(1000))
    path = tmp_path / "huge.yaml"
    path.write_text(f"name: huge\nbase: {ROOT / 'scenarios' / 'paper.yaml'}\nbatch: 2\n{body}vary:\n{lines}"
                    f"  controller.k: [{k}]\n  duration: [{dur}]\n")
    return path


def test_a_run_that_cannot_fit_is_refused_before_it_starts(short_scenario, tmp_path):
    """``duration: 1.0e+7`` passed validate and wrote about 1 GB a minute until the disk was full."""
    path = short_scenario(1.0e7, name="long")
    proc = run_cli("run", str(path), "--out", str(tmp_path / "out"), "-q", timeout=120)
    assert proc.returncode == EXIT_BAD_INPUT
    line = one_line(proc.stderr)
    assert f"{path}: duration: this asks for 1e+10 control steps" in line
    assert "more than the 1e+09 control steps a run may take" in line and "--allow-large" in line
    assert not (tmp_path / "out").exists()
    tiny = short_scenario(20.0, name="tiny", **{"timestep: 0.001 ": "timestep: 1.0e-9 "})
    proc = run_cli("validate", str(tiny), timeout=120)
    assert proc.returncode == EXIT_BAD_INPUT and "more than the 1e+10 physics steps a run may take" in proc.stderr
    proc = run_cli("validate", str(tiny), "--allow-large", timeout=120)
    assert proc.returncode == 0 and "2e+10 physics steps" in proc.stdout, proc.stdout + proc.stderr


def test_output_larger_than_the_free_space_is_refused(tmp_path):
    free = estimate.free_space(tmp_path)
    assert free is not None
    work = estimate.Work(1, 1000, 1000, free + 1, tmp_path, (estimate.RUN_STEPS, estimate.RUN_PHYSICS), "duration")
    with pytest.raises(ScenarioError, match=f"more than the .* free in {re.escape(str(tmp_path))}"):
        estimate.check(work, "x.yaml", allow=False)
    estimate.check(work, "x.yaml", allow=True)


@pytest.mark.parametrize("body, says", [("n: 100000000\n", "n: this asks for 1e+08 runs"), ("", "vary: this asks for 1e+12 runs")])
def test_a_sweep_too_large_is_refused_at_once(tmp_path, body, says):
    """A sweep of n: 10^8 or of a 10^12-run grid built every run's scenario first (a silent hang)."""
    if body:
        path = tmp_path / "n8.yaml"
        path.write_text(f"name: n8\nbase: {ROOT / 'scenarios' / 'paper.yaml'}\n{body}"
                        "vary:\n  controller.phi_hat0: uniform([0.2, 0.2], [0.8, 0.8])\n")
    else:
        path = huge_grid_sweep(tmp_path)
    proc = run_cli("sweep", str(path), "--out", str(tmp_path / "out"), timeout=180)
    assert proc.returncode == EXIT_BAD_INPUT
    assert f"{path}: {says}" in one_line(proc.stderr) and "--allow-large" in proc.stderr


def test_a_huge_grid_confirmed_starts_at_once_batch_by_batch(tmp_path):
    path = huge_grid_sweep(tmp_path)
    rows = tmp_path / "rows.csv"
    p = subprocess.Popen([sys.executable, "-m", "ppc_mujoco", "sweep", str(path), "--rows", str(rows), "--allow-large",
                          "--threads", "1", "-q"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                         env=dict(os.environ, PYTHONPATH=str(ROOT)))
    try:
        deadline = time.time() + 240
        while time.time() < deadline and (not rows.exists() or rows.read_bytes().count(b"\n") < 3):
            time.sleep(0.1)
        assert rows.exists() and rows.read_bytes().count(b"\n") >= 3, "no rows: the sweep did not start its batches"
    finally:
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err


def test_a_nul_character_in_a_path_is_one_line(short_scenario, tmp_path):
    """Found by tests/test_fuzz_inputs.py: ``base: "\\x00"`` was ValueError: embedded null byte."""
    sweep = tmp_path / "nul.yaml"
    sweep.write_text('name: nul\nbase: "a\\x00b"\nvary:\n  controller.k: [[1.0, 1.0], [2.0, 2.0]]\n')
    with pytest.raises(ScenarioError, match="base: expected the path of a scenario file"):
        load_sweep(sweep)
    path = short_scenario(0.1, name="nulmodel")
    path.write_text(path.read_text().replace(f"model: {ROOT / 'models' / 'two_link.xml'}", 'model: "a\\x00b"'))
    with pytest.raises(ScenarioError, match="model: .*a path cannot hold a NUL character"):
        load_scenario(path)


# -- stale partial files ------------------------------------------------------------------------

def start_writing(path: Path, out: Path) -> subprocess.Popen:
    """A long run (killed by the test) writing its partial files: ``--allow-large``, so that its
    output estimate (GBs for the whole duration) is not refused on a machine with less free disk."""
    proc = subprocess.Popen([sys.executable, "-m", "ppc_mujoco", "run", str(path), "--out", str(out), "-q", "--allow-large"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONPATH=str(ROOT)))
    deadline = time.time() + 120
    while len(list(out.glob(f"*.{proc.pid}-*.partial"))) < 2:
        if proc.poll() is not None:
            pytest.fail(f"the run did not start writing: it exited {proc.returncode}: {proc.stderr.read() if proc.stderr else ''}")
        assert time.time() < deadline, "the run did not start writing in 120 s"
        time.sleep(0.05)
    return proc


def test_the_next_run_removes_the_partial_files_of_a_dead_one_only(short_scenario, tmp_path):
    out = tmp_path / "out"
    dead = start_writing(short_scenario(6000.0, name="dead"), out)
    alive = start_writing(short_scenario(6000.0, name="alive"), out)
    try:
        dead.kill()
        dead.wait(timeout=60)
        left = list(out.glob(f"dead.{dead.pid}-*.partial"))
        assert len(left) == 2  # its .mcap.partial and .rrd.partial
        time.sleep(files.STALE_AFTER + 0.5)
        proc = run_cli("run", str(short_scenario(0.1, name="next")), "--out", str(out), "-q", timeout=120)
        assert proc.returncode == 0, proc.stderr
        assert not any(p.exists() for p in left), "the dead run's partial files are still there"
        assert alive.poll() is None, alive.communicate()
        assert len(list(out.glob(f"alive.{alive.pid}-*.partial"))) == 2, "a live run's files were removed"
    finally:
        for p in (dead, alive):
            if p.poll() is None:
                p.kill()
            p.wait(timeout=60)


# -- a signal while the files are finished ------------------------------------------------------

class SignalAtEnd:
    """A sink that sends this process SIGTERM when the run ends (while the files are finished)."""

    def begin(self, setup): pass
    def write(self, block): pass
    def event(self, ev): pass

    def end(self, result):
        signal.raise_signal(signal.SIGTERM)


def test_sigterm_while_finishing_is_not_swallowed(short_scenario, tmp_path):
    """It ended 0 with complete files (2 of 10 trials); it must end 143, the files whole."""
    path = tmp_path / "fin.mcap"
    result = simulate(load_scenario(short_scenario(0.2, name="fin")), sinks=[McapSink(path), SignalAtEnd()],
                      keep_log=False)
    assert result.signum == signal.SIGTERM and result.status == "completed"
    rec = read_recording(path)
    assert rec.damage is None and rec.n_steps == 200


# -- the model: non-finite parameters, MuJoCo's log -----------------------------------------------

@pytest.mark.parametrize("old, new, says", [
    ('mass="1.2"', 'mass="nan"', "<geom name='link1'> mass='nan'"),
    ('size="0.022"', 'size="inf"', "<geom name='link2'> size='inf'"),
    ('pos="0 0 -0.04"', 'pos="0 0 -1e999"', "<geom name='base'> pos='0 0 -1e999'"),
])
def test_non_finite_model_parameters_are_refused(short_scenario, tmp_path, old, new, says):
    """``mass="nan"`` ran with exit 0 (and 1.81 kg)."""
    xml = (ROOT / "models" / "two_link.xml").read_text()
    assert old in xml
    model = tmp_path / "nan.xml"
    model.write_text(xml.replace(old, new, 1))
    path = short_scenario(0.1, name="nanmodel")
    path.write_text(path.read_text().replace(f"model: {ROOT / 'models' / 'two_link.xml'}", f"model: {model}"))
    with pytest.raises(ScenarioError) as info:
        prepare(load_scenario(path))
    assert f"model: MJCF {model}: {says}: model parameters must be finite numbers" in str(info.value)


def test_mujoco_log_is_kept_out_of_the_working_directory(short_scenario, tmp_path):
    """An unstable run wrote MUJOCO_LOG.TXT into the working directory."""
    path = short_scenario(0.2, name="unstable")
    path.write_text(path.read_text() + "\nphysics:\n  kv: [1.0e+12, 1.0e+12]\n")
    work = tmp_path / "cwd"
    work.mkdir()
    proc = run_cli("run", str(path), "--out", str(tmp_path / "out"), "-q", timeout=120, cwd=work)
    assert proc.returncode == 3 and "Traceback" not in proc.stderr, proc.stderr
    assert sorted(p.name for p in work.iterdir()) == []


# -- resource failures --------------------------------------------------------------------------

def test_an_address_space_too_small_is_one_line_naming_it_exit_3(tmp_path):
    """600 MB of address space: an ImportError traceback ('failed to map segment')."""
    import resource

    def lower():
        resource.setrlimit(resource.RLIMIT_AS, (600 * 2**20, 600 * 2**20))

    proc = subprocess.run([sys.executable, "-m", "ppc_mujoco", "validate", "paper"], capture_output=True, text=True,
                          env=dict(os.environ, PYTHONPATH=str(ROOT)), timeout=300, preexec_fn=lower)
    if proc.returncode == 0:
        pytest.skip("600 MB of address space is enough here")
    assert proc.returncode == 3, proc.stderr
    line = one_line(proc.stderr)
    assert line.startswith("ppc-mujoco: error: out of memory: ") and "address space" in line


def test_mujoco_out_of_memory_compiling_is_not_blamed_on_the_input(monkeypatch, short_scenario, capsys):
    """At 2 GB of address space MuJoCo's failure to allocate was 'MJCF does not compile' (exit 2)."""
    import mujoco

    from ppc_mujoco import cli

    def refuse(*args, **kwargs):
        raise ValueError("Error: Could not allocate memory")

    monkeypatch.setattr(mujoco.MjSpec, "from_file", refuse)
    assert cli.main(["validate", str(short_scenario(0.1, name="mem"))]) == 3
    assert "out of memory: MuJoCo could not allocate memory" in capsys.readouterr().err
    assert cli.main(["run", str(short_scenario(0.1, name="mem")), "-q", "--no-mcap", "--no-rrd"]) == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "out of memory: MuJoCo could not allocate memory" in err and "ulimit" in err


# -- memory of the .rrd sink --------------------------------------------------------------------

def test_the_rrd_sink_keeps_a_bounded_sample_not_every_send(short_scenario, tmp_path):
    """The τ and κ samples kept for the final y ranges were strided views, each keeping its
    whole send alive: about 30 MB per 10^6 steps (peak RSS 356 -> 422 MB from 200 to 2000 s)."""
    sink = RerunSink(tmp_path / "long.rrd")
    simulate(load_scenario(short_scenario(1000.0, name="long")), sinks=[sink], keep_log=False)
    held = {id(a.base if a.base is not None else a): (a.base if a.base is not None else a).nbytes
            for a in sink._tau_samples + sink._kappa_samples}
    assert sum(held.values()) < 8e6, f"{sum(held.values()) / 1e6:.1f} MB held for 200,000 sampled rows"


def test_a_parquet_file_that_cannot_be_written_says_resume_finishes_it(tmp_path):
    from .test_sweep import write_sweep

    path = write_sweep(tmp_path, ROWS_SWEEP, name="pq")
    paths = SweepPaths.of(tmp_path / "pq.csv")
    done = []

    def progress(runs):  # the last run done: a folder where the Parquet file is to go
        done.append(runs)
        if sum(done) == 4:
            paths.parquet.mkdir()

    with pytest.raises(WriteError) as info:
        run_sweep(load_sweep(path), rows_path=paths.csv, out=tmp_path, threads=1, progress=progress)
    line = str(info.value)
    assert f"cannot write {paths.parquet}: it is a folder" in line
    assert f"every row is kept in {paths.csv}; ppc-mujoco sweep {path} --resume {paths.csv} writes the rest" in line
    paths.parquet.rmdir()
    again = run_sweep(load_sweep(path), rows_path=paths.csv, out=tmp_path, threads=1, resume=True)
    assert again.computed == 0 and again.resumed == 4 and paths.parquet.is_file()
