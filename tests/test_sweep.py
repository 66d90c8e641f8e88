"""Sweeps: each row equals the single run (``ppc-mujoco run``, one ``simulate``) of the same
scenario, bit for bit, for every kind of scenario the batched engine serves; the file
format, the CLI, and an interrupt keeping finished rows."""

import csv
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from ppc_mujoco.apps.sweep import load_sweep, row_of, run_sweep, scenario_of, scenarios
from ppc_mujoco.errors import ScenarioError
from ppc_mujoco.maths.stats import wilson_interval
from ppc_mujoco.simulation.engine import group_key, run_scenarios, simulate
from ppc_mujoco.simulation.prepare import prepare

from .conftest import ROOT, SCENARIOS


def write_sweep(tmp_path, body: str, name="s", base="paper.yaml"):
    path = tmp_path / f"{name}.yaml"
    path.write_text(f"name: {name}\nbase: {SCENARIOS / base}\n" + body)
    return path


def single_row(sweep, i, values):
    """The row of run ``i`` as ``ppc-mujoco run`` of its scenario would give it."""
    return row_of(i, values, simulate(scenario_of(sweep, i), keep_log=False))


def assert_rows_equal_single_runs(sweep, rows):
    runs = list(scenarios(sweep))
    assert [r["run"] for r in rows] == [i for i, _, _ in runs]
    for (i, values, _), row in zip(runs, rows):
        want = single_row(sweep, i, values)
        assert row == want, (i, {k: (row.get(k), want.get(k)) for k in set(row) | set(want) if row.get(k) != want.get(k)})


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
    # one batch: the runs share a model structure and a controller
    assert len({group_key(prepare(s)) for _, _, s in runs}) == 1
    results = dict(run_scenarios((s for _, _, s in runs), threads=2))
    assert sorted(results) == list(range(24))
    statuses = set()
    for i, values, _ in runs:
        row, want = row_of(i, values, results[i]), single_row(sweep, i, values)
        assert row == want, (i, {k: (row[k], want[k]) for k in row if row[k] != want[k]})
        statuses.add((row["status"], row["bound_held"]))
    # the sweep covered completed-and-held, completed-and-left and stopped runs
    assert {("completed", True), ("completed", False), ("stopped", False)} <= statuses


SENSING_LATENCY = ("set:\n  duration: 1.5\n  sensing: {seed: 4, camera: {latency: 0.003, sample_period: 0.002, "
                   "dropout: 0.2, noise: 0.0005}, encoder: {noise: 0.0001}}\n"
                   "vary:\n  sensing.seed: [4, 5, 6]\n")

KINDS = {
    "paper": ("paper.yaml", "set: {duration: 1.5}\nvary:\n  controller.k: [0.5, 2.0]\n"),
    "constant_gain": ("paper_constant_gain.yaml", "set: {duration: 1.5}\nvary:\n  controller.kappa: [0.5, 0.825, 3.0]\n"),
    "funnel": ("funnel.yaml", "set: {duration: 1.5}\nvary:\n  controller.k: [0.5, 2.0]\n"),
    "sensing": ("paper.yaml", "set:\n  duration: 1.5\n  sensing: {seed: 3, camera: {noise: 0.005}}\n"
                              "vary:\n  controller.k: [1.0, 2.0]\n"),
    "camera_latency_sample_dropout_encoder": ("paper.yaml", SENSING_LATENCY),
    "three_dof": ("three_dof.yaml", "set: {duration: 1.5}\nvary:\n  controller.k: [0.5, 2.0]\n"),
    "redundant": ("three_link_redundant.yaml", "set: {duration: 1.5}\nvary:\n  controller.null_gain: [0.0, 0.5]\n"),
    "kinematic_engine": ("paper.yaml", "set: {duration: 1.5, engine: kinematic}\nvary:\n  controller.k: [0.5, 2.0]\n"),
    "kv_x_control_period": ("paper.yaml", "set: {duration: 1.0}\nvary:\n  physics.kv: [[2000, 600], [20, 6]]\n"
                                          "  control_period: [0.001, 0.002]\n"),
}


@pytest.mark.parametrize("kind", list(KINDS))
def test_every_kind_of_scenario_gives_the_rows_of_single_runs(tmp_path, kind):
    base, body = KINDS[kind]
    sweep = load_sweep(write_sweep(tmp_path, body, name=kind, base=base))
    res = run_sweep(sweep, rows_path=tmp_path / "rows.csv", out=tmp_path / "out", threads=2)
    assert not res.interrupted and len(res.rows) == sweep.n_runs >= 2
    assert_rows_equal_single_runs(sweep, res.rows)
    if kind == "sensing":
        # 5 mm of camera noise against a 1 cm bound: the plant leaves the envelope, and the row says so
        assert all(not r["bound_held"] and r["max_ratio"] > 1.0 for r in res.rows)
    if kind == "paper":
        assert all(r["bound_held"] and r["status"] == "completed" for r in res.rows)


def test_row_is_judged_on_the_true_error_not_the_measured_one(tmp_path):
    sweep = load_sweep(write_sweep(tmp_path, KINDS["sensing"][1], name="truth"))
    res = run_sweep(sweep, rows_path=tmp_path / "rows.csv", out=tmp_path / "out", threads=2)
    for (i, _, _), row in zip(scenarios(sweep), res.rows):
        single = simulate(scenario_of(sweep, i))
        log = single.log
        lower = single.scenario.bounds.lower
        delta = log.column("delta")  # the upper bound active at each step; the lower one is lower * delta
        true, seen = (np.where(e >= 0, e / delta, -e / (lower * delta)).max(axis=0)
                      for e in (log.column("e_true"), log.column("e")))
        assert np.any(log.column("e") != log.column("e_true"))
        for k in range(2):
            assert row[f"max_ratio_e{k + 1}"] == true[k] == single.metrics.max_ratio[k]
        assert row["max_ratio"] == true.max()
        assert row["max_ratio"] != seen.max()  # the measured error is not what is judged
        assert row["bound_held"] == bool(np.all(single.metrics.held)) == bool(true.max() < 1.0)
        assert row["rms_e1"] == single.metrics.rms_e[0]
        np.testing.assert_allclose(single.metrics.rms_e, np.sqrt((log.column("e_true") ** 2).mean(axis=0)), rtol=1e-12)


def test_grid_scalar_applies_to_every_component_and_draws_are_seeded(tmp_path):
    path = write_sweep(tmp_path, "seed: 3\nn: 2\nvary:\n  controller.k: [0.5, 2]\n  controller.phi_hat0: normal([0.5, 0.4], 0.01)\n")
    sweep = load_sweep(path)
    ks = [tuple(s.controller_params.k) for _, _, s in scenarios(sweep)]
    assert ks == [(0.5, 0.5), (0.5, 0.5), (2.0, 2.0), (2.0, 2.0)]
    a = [s.controller_params.phi_hat0 for _, _, s in scenarios(sweep)]
    b = [s.controller_params.phi_hat0 for _, _, s in scenarios(load_sweep(path))]
    assert a == b and len({tuple(v) for v in a}) == 4


def test_a_scalar_draw_applies_to_every_component(tmp_path):
    path = write_sweep(tmp_path, "seed: 3\nn: 3\nvary:\n  controller.k: uniform(0.5, 2)\n")
    ks = [tuple(s.controller_params.k) for _, _, s in scenarios(load_sweep(path))]
    assert len(set(ks)) == 3 and all(k[0] == k[1] and 0.5 <= k[0] < 2 for k in ks)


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
    return subprocess.run([sys.executable, "-m", "ppc_mujoco", *args], capture_output=True, text=True, env=env, **kw)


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
    # the CSV holds the rows of single runs (floats written exactly, as repr)
    sweep = load_sweep(path)
    for (i, values, _), x in zip(scenarios(sweep), rows):
        want = single_row(sweep, i, values)
        assert float(x["max_ratio"]) == want["max_ratio"] and x["status"] == want["status"]


def test_cli_sweep_bad_file_is_one_line_exit_2(tmp_path):
    r = cli("sweep", str(write_sweep(tmp_path, "vary:\n  controller.k: 3\n")))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "vary.controller.k" in r.stderr


def test_interrupted_sweep_keeps_finished_rows(tmp_path):
    # 100 runs of 20 s in batches of 2: several seconds of work, so the signal lands well inside
    path = write_sweep(tmp_path, "seed: 1\nn: 100\nbatch: 2\nset: {duration: 20.0}\nvary:\n  controller.phi_hat0: uniform([0.2, 0.2], [0.8, 0.8])\n")
    rows_path = tmp_path / "rows.csv"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    p = subprocess.Popen([sys.executable, "-m", "ppc_mujoco", "sweep", str(path), "--rows", str(rows_path), "--batch", "2"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.time() + 60

    def written():  # the rows are appended to rows.csv batch by batch (a resume continues them)
        return rows_path.read_text().count("\n") if rows_path.exists() else 0

    while time.time() < deadline and written() < 3:
        time.sleep(0.05)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert not list(tmp_path.glob("*.partial"))
    with open(rows_path) as f:
        rows = list(csv.DictReader(f))
    assert 2 <= len(rows) < 100 and all(r["status"] == "completed" for r in rows)
    assert [int(r["run"]) for r in rows] == list(range(len(rows)))  # the finished runs, in order, none lost
    assert "interrupted" in err and f"{len(rows)} of 100 runs finished" in out


def test_signal_in_the_last_block_of_a_batch_still_ends_the_sweep(tmp_path):
    # SIGINT while the last block of the first batch is stepped (delivered from the progress
    # callback, which the engine calls after each block): every run of that batch finishes
    # in that block, and the sweep must still end there, keeping their rows.
    path = write_sweep(tmp_path, "seed: 1\nn: 20\nbatch: 2\nset: {duration: 2.0}\nvary:\n  controller.phi_hat0: uniform([0.2, 0.2], [0.8, 0.8])\n")
    sweep = load_sweep(path)
    seen = []

    def progress(runs):  # whole runs done: after each of the batch's two blocks of 1000 steps, one more run's worth
        seen.append(runs)
        if sum(seen) == 2:  # the first batch's last block has just been stepped
            signal.raise_signal(signal.SIGINT)

    try:
        res = run_sweep(sweep, rows_path=tmp_path / "rows.csv", out=tmp_path / "out", threads=1, progress=progress)
    except KeyboardInterrupt:  # reported as this test's failure, not as the end of the session
        pytest.fail("SIGINT escaped run_sweep as KeyboardInterrupt")
    assert seen == [1, 1]  # the signal was sent after the first batch's second (last) block, and nothing ran after it
    assert res.interrupted and res.signum == signal.SIGINT, (res.interrupted, len(res.rows))
    assert [r["run"] for r in res.rows] == [0, 1]  # the batch's finished runs, and no other
