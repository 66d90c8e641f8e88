"""Sweeps: each row equals the single run of the same scenario, bit for bit; the file
format, the CLI, and an interrupt keeping finished rows."""

import csv
import os
import signal
import subprocess
import sys
import time

import pytest

from ppc_mujoco.batch import figures_from_result, group_key, run_batch
from ppc_mujoco.engines import simulate
from ppc_mujoco.errors import ScenarioError
from ppc_mujoco.sweep import load_sweep, row_of, scenario_of, scenarios, wilson_interval

from .conftest import ROOT, SCENARIOS


def write_sweep(tmp_path, body: str, name="s"):
    path = tmp_path / f"{name}.yaml"
    path.write_text(f"name: {name}\nbase: {SCENARIOS / 'paper.yaml'}\n" + body)
    return path


def test_rows_equal_single_runs_bit_for_bit(tmp_path):
    # Gains, servo stiffness, estimates, a stop rule and a control period that makes
    # some runs leave the envelope: every kind of ending inside one batch.
    path = write_sweep(tmp_path, """
seed: 7
n: 3
set: {duration: 1.5, control_period: 0.002}
vary:
  controller.k: [0.3, 2.0]
  physics.kv: [[2000, 600], [2, 0.6]]
  on_violation: [continue, stop]
  controller.phi_hat0: uniform([0.1, 0.1], [1.0, 1.0])
""")
    sweep = load_sweep(path)
    runs = list(scenarios(sweep))
    assert len(runs) == sweep.n_runs == 24
    assert len({group_key(s) for _, _, s in runs}) == 1
    figs = run_batch([s for _, _, s in runs], threads=2)
    statuses = set()
    for (i, values, s), fig in zip(runs, figs):
        single = simulate(scenario_of(sweep, i))
        ref = figures_from_result(single)
        row, want = row_of(i, values, fig), row_of(i, values, ref)
        assert row == want, (i, {k: (row[k], want[k]) for k in row if row[k] != want[k]})
        statuses.add((row["status"], row["bound_held"]))
    # the sweep covered completed-and-held, completed-and-left and stopped runs
    assert {("completed", True), ("completed", False), ("stopped", False)} <= statuses


def test_grid_scalar_applies_to_every_component_and_draws_are_seeded(tmp_path):
    path = write_sweep(tmp_path, "seed: 3\nn: 2\nvary:\n  controller.k: [0.5, 2]\n  controller.phi_hat0: normal([0.5, 0.4], 0.01)\n")
    sweep = load_sweep(path)
    ks = [tuple(s.controller_params.k) for _, _, s in scenarios(sweep)]
    assert ks == [(0.5, 0.5), (0.5, 0.5), (2.0, 2.0), (2.0, 2.0)]
    a = [s.controller_params.phi_hat0 for _, _, s in scenarios(sweep)]
    b = [s.controller_params.phi_hat0 for _, _, s in scenarios(load_sweep(path))]
    assert a == b and len({tuple(v) for v in a}) == 4


@pytest.mark.parametrize("body, key", [
    ("vary:\n  controller.k: uniform(1)\n", "vary.controller.k"),
    ("vary:\n  controller.kk: [1, 2]\n", "controller"),
    ("n: 5\nvary:\n  controller.k: [1, 2]\n", "n"),
    ("bogus: 1\n", "bogus"),
])
def test_bad_sweep_files_name_the_key(tmp_path, body, key):
    with pytest.raises(ScenarioError) as exc:
        load_sweep(write_sweep(tmp_path, body))
    assert key in str(exc.value) and str(tmp_path) in str(exc.value)


def test_wilson_interval():
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and 0.27 < hi < 0.28  # the known 0.2775 for 0/10
    lo, hi = wilson_interval(50, 100)
    assert lo == pytest.approx(0.4038, abs=1e-4) and hi == pytest.approx(0.5962, abs=1e-4)


def cli(*args, **kw):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "ppc_mujoco.cli", *args], capture_output=True, text=True, env=env, **kw)


def test_cli_sweep_writes_rows_table_and_records_the_worst(tmp_path):
    path = write_sweep(tmp_path, "seed: 1\nn: 4\nset: {duration: 1.0}\nvary:\n  controller.phi_hat0: uniform([0.1, 0.1], [1.0, 1.0])\n")
    r = cli("sweep", str(path), "--out", str(tmp_path / "out"), "--record", "worst")
    assert r.returncode == 0, r.stderr
    assert "Wilson CI" in r.stdout and "median" in r.stdout
    with open(tmp_path / "out" / "s.csv") as f:
        rows = list(csv.DictReader(f))
    assert [int(x["run"]) for x in rows] == [0, 1, 2, 3]
    worst = max(rows, key=lambda x: float(x["max_ratio"]))
    assert (tmp_path / "out" / f"s-{int(worst['run']):05d}.mcap").stat().st_size > 0
    assert all(x["steps"] == "1000" for x in rows)


def test_cli_sweep_bad_file_is_one_line_exit_2(tmp_path):
    r = cli("sweep", str(write_sweep(tmp_path, "vary:\n  controller.k: 3\n")))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "vary.controller.k" in r.stderr


def test_interrupted_sweep_keeps_finished_rows(tmp_path):
    path = write_sweep(tmp_path, "seed: 1\nn: 40\nbatch: 2\nset: {duration: 2.0}\nvary:\n  controller.phi_hat0: uniform([0.2, 0.2], [0.8, 0.8])\n")
    rows_path = tmp_path / "rows.csv"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    p = subprocess.Popen([sys.executable, "-m", "ppc_mujoco.cli", "sweep", str(path), "--rows", str(rows_path), "--batch", "2"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.time() + 60
    while time.time() < deadline and (not rows_path.exists() or rows_path.read_text().count("\n") < 3):
        time.sleep(0.05)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    with open(rows_path) as f:
        rows = list(csv.DictReader(f))
    assert 2 <= len(rows) < 40 and all(r["status"] == "completed" for r in rows)
    assert "interrupted" in err and f"{len(rows)} of 40 runs finished" in out
