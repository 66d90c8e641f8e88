"""Hostile input and half-finished writes (issue 23): a run's files put in place together or
not at all, resumed rows verified, bounded reading, counts in range, ``check`` of the
container. Real runs, real files, the real command line in child processes."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from ppc_mujoco.errors import WriteError
from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.sinks.mcap import McapSink
from ppc_mujoco.sinks.rerun import RerunSink
from ppc_mujoco.spec.scenario import load_scenario

from .conftest import ROOT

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
