"""Sweeps that outgrow one machine: rows in run order whatever the executor, a Ray sweep's
rows equal to the local sweep's bit for bit (on a private Ray instance with 2 CPUs on
127.0.0.1, a worker killed midway included), a SIGKILLed sweep resumed to exactly the rows
of an uninterrupted one, a resume refused against changed files, the Parquet file and its
metadata, the one-line answer when Ray is missing."""

import csv
import json
import os
import signal
import subprocess
import sys
import threading
import time

import mujoco
import pyarrow.parquet as pq
import pytest

from ppc_mujoco import __version__
from ppc_mujoco.apps.executors import RayExecutor
from ppc_mujoco.apps.sweep import ResumeError, load_sweep, run_sweep
from ppc_mujoco.apps.sweep_files import SweepPaths

from .conftest import ROOT
from .test_sweep import assert_rows_equal_single_runs, write_sweep

# 24 runs of every ending (held, left, stopped) over a grid and a draw, 1 s each
SMALL = """
seed: 7
n: 6
batch: 5
set: {duration: 1.0, control_period: 0.002}
vary:
  physics.kv: [[2000, 600], [2, 0.6]]
  on_violation: [continue, stop]
  controller.phi_hat0: uniform([0.1, 0.1], [1.0, 1.0])
"""


def files_of(rows_path):
    p = SweepPaths.of(rows_path)
    return p.csv.read_bytes(), pq.read_table(p.parquet)


def assert_same_files(a, b):
    (csv_a, table_a), (csv_b, table_b) = files_of(a), files_of(b)
    assert csv_a == csv_b
    assert table_a.equals(table_b, check_metadata=True)


def cli(*args, **kw):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "ppc_mujoco", *args], capture_output=True, text=True, env=env, **kw)


@pytest.fixture(scope="module")
def local_small(tmp_path_factory):
    """The small sweep run locally: (sweep, result, rows path)."""
    tmp = tmp_path_factory.mktemp("local")
    sweep = load_sweep(write_sweep(tmp, SMALL, name="small"))
    res = run_sweep(sweep, rows_path=tmp / "small.csv", out=tmp, threads=1)
    return sweep, res, tmp / "small.csv"


def test_local_rows_files_and_metadata(local_small):
    sweep, res, rows_path = local_small
    assert not res.interrupted and res.computed == len(res.rows) == 24
    assert_rows_equal_single_runs(sweep, res.rows)
    with open(rows_path) as f:
        assert [int(r["run"]) for r in csv.DictReader(f)] == list(range(24))  # run order
    table = pq.read_table(SweepPaths.of(rows_path).parquet)
    assert table.column_names == list(res.rows[0])
    assert table.to_pylist() == [{k: (None if k == "first_crossing" and v == "" else v) for k, v in r.items()} for r in res.rows]
    meta = {k.decode(): v.decode() for k, v in table.schema.metadata.items()}
    assert meta["sweep_file"] == sweep.path.read_text() and meta["base_scenario"] == sweep.base_path.read_text()
    assert meta["ppc_mujoco"] == __version__ and meta["mujoco"] == mujoco.__version__
    assert json.loads(meta["runs"]) == 24 and set(json.loads(meta["sha256"])) == {"sweep file", "base scenario", "model"}
    prov = json.loads(SweepPaths.of(rows_path).provenance.read_text())
    assert prov["sweep_sha256"] == meta["sweep_sha256"]


# -- Ray --------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def ray_instance():
    """A private Ray instance with 2 CPUs on 127.0.0.1 for this module's tests (the sweeps
    join it, as they would join any running instance)."""
    import ray

    with RayExecutor(cpus=2) as ex:
        assert {n["NodeManagerAddress"] for n in ray.nodes()} == {"127.0.0.1"}
        assert ray.get_runtime_context().gcs_address.startswith("127.0.0.1:")
        assert ray.cluster_resources()["CPU"] == 2
        yield ex
    assert not ray.is_initialized()


def test_ray_sweep_gives_the_local_rows_bit_for_bit(ray_instance, local_small, tmp_path):
    sweep, local, local_rows = local_small
    seen = []
    res = run_sweep(sweep, rows_path=tmp_path / "small.csv", out=tmp_path, executor=RayExecutor(), progress=seen.append)
    assert res.rows == local.rows
    assert_same_files(tmp_path / "small.csv", local_rows)  # in run order, though batches finish in any order
    assert sum(seen) == 24  # one bar: every run counted once


def test_ray_worker_unlike_the_driver_refuses_in_one_line(ray_instance, local_small):
    from ppc_mujoco.apps.executors import ExecutorError
    from ppc_mujoco.apps.sweep import run_batch, versions
    from ppc_mujoco.simulation.signals import Interruption

    sweep = local_small[0]
    driver = {**versions(), "mujoco": "0.0.1"}  # as if the driver ran another MuJoCo
    with pytest.raises(ExecutorError) as exc:  # the worker's error itself, not Ray's wrapper of it
        list(ray_instance.run(run_batch, (sweep, driver), [(0, [(0, {"controller.phi_hat0": [0.5, 0.5]})])],
                              on_progress=lambda key, runs: None, interruption=Interruption()))
    assert "\n" not in str(exc.value) and "MuJoCo 0.0.1" in str(exc.value) and f"MuJoCo {mujoco.__version__}" in str(exc.value)


def _our_workers(temp_dir):
    """PIDs of Ray workers running a sweep's batch, children of the raylet of ``temp_dir``'s instance."""
    pids = []
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            title = open(f"/proc/{d}/cmdline", "rb").read().split(b"\0")[0]
            if title != b"ray::_remote_batch":
                continue
            ppid = open(f"/proc/{d}/stat").read().rsplit(")", 1)[1].split()[1]
            if temp_dir.encode() in open(f"/proc/{ppid}/cmdline", "rb").read():
                pids.append(int(d))
        except OSError:
            continue
    return pids


def test_ray_worker_killed_midway_its_batch_is_run_again(ray_instance, tmp_path):
    # 24 runs of 20 s in tasks of 3 (60,000 steps): a task lasts long enough to be caught running
    sweep = load_sweep(write_sweep(tmp_path, "seed: 2\nn: 24\nvary:\n  controller.phi_hat0: uniform([0.2, 0.2], [0.9, 0.9])\n",
                                   name="kill"))
    killed = []
    stop = threading.Event()

    def killer():
        while not stop.is_set() and not killed:
            for pid in _our_workers(ray_instance._temp_dir):
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
                break
            time.sleep(0.005)

    t = threading.Thread(target=killer)
    t.start()
    try:
        res = run_sweep(sweep, rows_path=tmp_path / "ray.csv", out=tmp_path, executor=RayExecutor())
    finally:
        stop.set()
        t.join()
    assert killed, "no worker was caught running a batch"
    local = run_sweep(sweep, rows_path=tmp_path / "local.csv", out=tmp_path, threads=1)
    assert res.rows == local.rows and len(res.rows) == 24  # none lost, none twice
    with open(tmp_path / "ray.csv") as f:
        assert [int(r["run"]) for r in csv.DictReader(f)] == list(range(24))


# -- resume -------------------------------------------------------------------------------------

def test_sigkilled_sweep_resumes_to_exactly_the_uninterrupted_rows(tmp_path):
    # 40 runs of 20 s in batches of 2 (~0.1 s each): killed after three batches are on disk
    body = "seed: 5\nn: 40\nbatch: 2\nvary:\n  controller.phi_hat0: uniform([0.2, 0.2], [0.9, 0.9])\n"
    path = write_sweep(tmp_path, body, name="long")
    rows_path = tmp_path / "killed" / "long.csv"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    p = subprocess.Popen([sys.executable, "-m", "ppc_mujoco", "sweep", str(path), "--rows", str(rows_path), "--threads", "1", "-q"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    deadline = time.time() + 120
    while time.time() < deadline and (not rows_path.exists() or rows_path.read_bytes().count(b"\n") < 7):
        time.sleep(0.01)
    p.send_signal(signal.SIGKILL)
    p.communicate(timeout=60)
    assert p.returncode == -signal.SIGKILL
    data = rows_path.read_bytes()
    kept = [int(r["run"]) for r in csv.DictReader(data[: data.rfind(b"\n") + 1].decode().splitlines())]
    assert 6 <= len(kept) < 40 and kept == list(range(len(kept)))  # whole batches, in order
    assert not SweepPaths.of(rows_path).parquet.exists()  # a Parquet file holds a whole sweep only

    r = cli("sweep", str(path), "--resume", str(rows_path), "--threads", "1")
    assert r.returncode == 0, r.stderr
    assert f"{40 - len(kept)} runs in" in r.stdout and f"{len(kept)} rows resumed" in r.stdout

    sweep = load_sweep(path)
    whole = run_sweep(sweep, rows_path=tmp_path / "whole" / "long.csv", out=tmp_path / "whole", threads=1)
    assert_same_files(rows_path, tmp_path / "whole" / "long.csv")
    table = files_of(rows_path)[1]
    assert all(r["bound_held"] for r in whole.rows) and str(table.schema.field("first_crossing").type) == "double"
    # resuming a finished sweep computes nothing and leaves the same files
    again = run_sweep(sweep, rows_path=rows_path, out=tmp_path, resume=True)
    assert again.computed == 0 and again.rows == whole.rows
    assert_same_files(rows_path, tmp_path / "whole" / "long.csv")


def test_torn_last_line_is_dropped_and_rows_end_in_run_order(local_small, tmp_path):
    # rows as a Ray sweep leaves them (batches in the order they finished), the last line torn by the kill
    sweep, local, local_rows = local_small
    rows_path = tmp_path / "small.csv"
    header, *lines = local_rows.read_bytes().split(b"\n")[:-1]
    torn = [header, *lines[12:22], *lines[0:5], lines[5][: len(lines[5]) // 2]]  # runs 12-21, 0-4, half of run 5
    rows_path.write_bytes(b"\n".join(torn))
    SweepPaths.of(rows_path).provenance.write_bytes(SweepPaths.of(local_rows).provenance.read_bytes())
    res = run_sweep(sweep, rows_path=rows_path, out=tmp_path, threads=1, resume=True)
    assert res.resumed == 15 and res.computed == 9 and res.rows == local.rows
    assert_same_files(rows_path, local_rows)


def _copy_rows(src, dst_dir):
    a, b = SweepPaths.of(src), SweepPaths.of(dst_dir / src.name)
    for x, y in ((a.csv, b.csv), (a.provenance, b.provenance)):
        y.write_bytes(x.read_bytes())
    return b.csv


def test_resume_against_changed_files_or_versions_is_refused(local_small, tmp_path):
    sweep, _, local_rows = local_small
    # the sweep file edited (another seed): refused, on one line naming what changed
    edited = write_sweep(tmp_path, SMALL.replace("seed: 7", "seed: 8"), name="small")
    rows = _copy_rows(local_rows, tmp_path)
    with pytest.raises(ResumeError, match="sweep file changed since"):
        run_sweep(load_sweep(edited), rows_path=rows, out=tmp_path, resume=True)
    r = cli("sweep", str(edited), "--resume", str(rows))
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert r.stderr.startswith("ppc-mujoco: error: ") and "sweep file changed since" in r.stderr and "without --resume" in r.stderr
    # the base scenario edited
    base = tmp_path / "paper_edited.yaml"
    base.write_text((ROOT / "scenarios" / "paper.yaml").read_text().replace("model: ../models/", f"model: {ROOT}/models/")
                    .replace("duration: 20.0", "duration: 20.5"))
    other = tmp_path / "other"
    other.mkdir()
    moved = write_sweep(other, SMALL, name="small", base=base)
    with pytest.raises(ResumeError, match="base scenario changed since"):
        run_sweep(load_sweep(moved), rows_path=_copy_rows(local_rows, other), out=other, resume=True)
    # rows made by another MuJoCo
    prov_path = SweepPaths.of(rows).provenance
    prov = json.loads(prov_path.read_text())
    prov["mujoco"] = "0.0.1"
    prov_path.write_text(json.dumps(prov))
    with pytest.raises(ResumeError, match="MuJoCo 0.0.1"):
        run_sweep(sweep, rows_path=rows, out=tmp_path, resume=True)
    # rows without their provenance: nothing says which sweep made them
    prov_path.unlink()
    with pytest.raises(ResumeError, match="no small.sweep.json beside it"):
        run_sweep(sweep, rows_path=rows, out=tmp_path, resume=True)


def test_executor_ray_without_ray_is_one_line(tmp_path, monkeypatch, capsys):
    from ppc_mujoco import cli as cli_module

    path = write_sweep(tmp_path, "set: {duration: 0.1}\nvary:\n  controller.k: [1, 2]\n")
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError
    code = cli_module.main(["sweep", str(path), "--out", str(tmp_path), "--executor", "ray", "-q"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "pip install 'ppc-mujoco[ray]'" in err, err
    assert cli_module.main(["sweep", str(path), "--out", str(tmp_path), "--address", "auto", "-q"]) == 2
    assert "--address" in capsys.readouterr().err
