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

from ppc_mujoco.apps.sweep import ResumeError, load_sweep, parse_record, record_choice, row_of, run_sweep, scenario_of, scenarios
from ppc_mujoco.apps.sweep_files import SweepPaths
from ppc_mujoco.errors import ScenarioError
from ppc_mujoco.maths.stats import wilson_interval
from ppc_mujoco.simulation.engine import group_key, run_scenarios, simulate
from ppc_mujoco.simulation.prepare import prepare
from ppc_mujoco.spec.scenario import loads_scenario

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
    ("vary:\n  controller.kk: [1, 2]\n", "vary.controller.kk"),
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


# -- bad sweep input: one line naming the sweep file and the key, before anything runs or is written

TINY = "set: {duration: 0.2}\nvary:\n  controller.k: [1, 2]\n"


def sweep_error(tmp_path, body, name="s") -> str:
    with pytest.raises(ScenarioError) as exc:
        load_sweep(write_sweep(tmp_path, body, name=name))
    text = str(exc.value)
    assert "\n" not in text and text.startswith(f"{tmp_path / name}.yaml: "), text
    return text.removeprefix(f"{tmp_path / name}.yaml: ")


def main_sweep(capsys, *argv) -> tuple[int, str]:
    from ppc_mujoco import cli as cli_module

    code = cli_module.main(["sweep", *map(str, argv), "-q"])
    err = capsys.readouterr().err
    return code, err


@pytest.mark.parametrize("draw, words", [
    ("uniform([1.0, 1.0], [0.1, 0.1])", "uniform(lo, hi): lo[0] = 1 is above hi[0] = 0.1"),
    ("uniform(0.5, 0.1)", "uniform(lo, hi): lo = 0.5 is above hi = 0.1"),
    ("normal([0.5, 0.5], [-0.1, 0.1])", "normal(mean, std): std[0] = -0.1 is negative"),
    ("normal([0.5, 0.5], [0.1, 0.1, 0.1])", "mean has 2 values, std 3"),
    ("uniform([0.1, 0.1], [1, .inf])", "hi must be finite"),
    ("normal(a, 0.1)", "mean must be a number or a list of numbers"),
    ("uniform([0.1, 0.1, 0.1], [1, 1, 1])", "run 0 draws [0."),  # a draw of the wrong size: the scenario's own check
])
def test_every_draw_is_checked_at_load(tmp_path, draw, words):
    msg = sweep_error(tmp_path, f"n: 2\nvary:\n  controller.phi_hat0: {draw}\n")
    assert msg.startswith("vary.controller.phi_hat0: ") and words in msg, msg


@pytest.mark.parametrize("body, line", [
    ("seeds: 1\n" + TINY, "seeds: unknown key; did you mean 'seed'? (valid here: name, description, base, seed, n, batch, set, "
                          "vary, output)"),
    ("output: {dri: out}\n" + TINY, "output.dri: unknown key; did you mean 'dir'? (valid here: dir)"),
    ("batch: 0\n" + TINY, "batch: expected a number >= 1, got 0"),
    ("n: 2.5\n" + TINY, "n: expected an integer, got 2.5"),
    ("seed: -1\n" + TINY, "seed: expected a number >= 0, got -1"),
    ("vary: [1, 2]\n", "vary: expected a mapping of keys, got [1, 2]"),
])
def test_a_bad_sweep_key_is_one_line_naming_the_file_and_the_key(tmp_path, body, line):
    """The sweep file's own keys are checked like a scenario file's (spec.sweep.SweepFile)."""
    assert sweep_error(tmp_path, body) == line


def test_every_problem_of_a_sweep_file_is_listed(tmp_path):
    with pytest.raises(ScenarioError) as exc:
        load_sweep(write_sweep(tmp_path, "seeds: 1\nbatch: 0\n" + TINY))
    assert sorted(key for key, _ in exc.value.problems) == ["batch", "seeds"]
    assert str(exc.value).count("\n") == 1 and str(exc.value).startswith(f"{tmp_path / 's.yaml'}: ")


@pytest.mark.parametrize("body", ["vary: {}\n", "set: {duration: 0.2}\n", "vary:\n"])
def test_a_sweep_that_varies_nothing_is_refused(tmp_path, body):
    assert sweep_error(tmp_path, body).startswith("vary: nothing varies; ")


def test_yaml_syntax_error_is_the_scenario_loaders_line(tmp_path):
    msg = sweep_error(tmp_path, "vary:\n  controller.k: [1, 2\n")
    assert msg.startswith("YAML syntax error: line ") and "<unicode string>" not in msg, msg
    with pytest.raises(ScenarioError) as exc:  # the very line the scenario loader gives for the same text
        loads_scenario(write_sweep(tmp_path, "vary:\n  controller.k: [1, 2\n").read_text(), path="x.yaml")
    assert str(exc.value) == f"x.yaml: {msg}"


@pytest.mark.parametrize("body, line", [
    ("set: {duraton: 0.2}\nvary: {controller.k: [1, 2]}\n", "set.duraton: unknown key; did you mean 'duration'?"),
    # a key both fixed and varied: vary won silently
    ("set: {duration: 0.2}\nvary: {duration: [0.1, 0.3]}\n", "set.duration: also in vary (vary.duration would replace it"),
    # the typo first, though n: 2 repeats identical runs
    ("n: 2\nvary: {controller.Gama: [1, 2]}\n", "vary.controller.Gama: unknown key; did you mean 'Gamma'?"),
    ("vary: {physic.kv: [[20, 6]]}\n", "vary.physic.kv: physic: unknown key; did you mean 'physics'?"),
    ("set: {duration: -1}\nvary: {controller.k: [1, 2]}\n", "set.duration: expected a number > 0, got -1 (base paper.yaml)"),
    ("set: {duration: 0.2}\nvary: {controller.k: [1, -2]}\n", "vary.controller.k[1]: expected a number > 0, got -2 (run 1, base "),
    ("vary:\n  controller.k: [1, 2]\n  physics.kv: [[2000, 600], [20, -6]]\n", "vary.physics.kv[1]: "),
    ("vary: {model: [../models/two_link.xml, nothere.xml]}\n", "vary.model[1]: no such model file "),
    # through a value that is not a mapping: the message of the one dotted-key setter (spec.variants.set_key)
    ("set: {duration.x: 1}\nvary: {controller.k: [1, 2]}\n",
     "set.duration.x: cannot set 'duration.x': 'duration' is not a mapping in the base scenario paper.yaml"),
    # an empty part of a dotted key: was blamed on base ("base: paper.yaml: controller['']: unknown key")
    ("vary: {controller.: [1, 2]}\n", "vary.controller.: a dotted scenario key names a key at every dot"),
    ("set: {controller..k: [1, 1]}\nvary: {duration: [0.1, 0.2]}\n", "set.controller..k: a dotted scenario key"),
])
def test_sweep_keys_are_set_and_vary_paths(tmp_path, body, line):
    msg = sweep_error(tmp_path, body)
    assert msg.startswith(line), msg


def test_bad_grid_value_one_line_naming_its_index_nothing_written(tmp_path, capsys):
    # run 0 is valid, run 1 is not: refused at load, before the rows file is opened
    path = write_sweep(tmp_path, "set: {duration: 0.2}\nvary: {controller.k: [1, -2]}\n", name="bad_val")
    code, err = main_sweep(capsys, path, "--out", tmp_path / "out")
    assert code == 2 and err.count("\n") == 1, err
    assert f"{path}: vary.controller.k[1]: expected a number > 0, got -2 (run 1, base paper.yaml)" in err
    assert "k[0]" not in err and "bad_val-00001.yaml" not in err
    assert not (tmp_path / "out").exists()


def test_model_refused_by_the_engine_leaves_no_files(tmp_path, capsys):
    # a model file that is there but does not compile is found when the batch is prepared: no rows, no files
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body><joint name='j1' type='hinge'/></body></worldbody></mujoco>\n")
    path = write_sweep(tmp_path, f"set: {{duration: 0.2}}\nvary: {{model: [{ROOT / 'models' / 'two_link.xml'}, {bad}]}}\n")
    code, err = main_sweep(capsys, path, "--out", tmp_path / "out", "--threads", 1)
    assert code == 2 and err.count("\n") == 1, err
    assert err.startswith(f"ppc-mujoco: error: {path}: vary.model[1]: MJCF {bad} does not compile: ") and "(run 1, " in err, err
    assert list((tmp_path / "out").glob("*")) == []


@pytest.mark.parametrize("option", [
    ("--batch", -1), ("--batch", 0), ("--threads", -2),
    ("--record", "worstt"), ("--record", "worst:0"), ("--record", "worst:-1"), ("--record", "worst:3"),
    ("--record", "99"), ("--record", "0,2"), ("--record", "0,,1"),
])
def test_bad_sweep_options_are_refused_before_running(tmp_path, capsys, option):
    code, err = main_sweep(capsys, write_sweep(tmp_path, TINY), "--out", tmp_path / "out", *option)
    assert code == 2 and err.count("\n") == 1 and err.startswith(f"ppc-mujoco: error: {option[0]}"), err
    assert not (tmp_path / "out").exists()


def test_record_choices():
    rows = [{"run": i, "max_ratio": r} for i, r in enumerate([0.5, 0.9, 0.1, 0.7])]
    assert record_choice("worst", rows) == [1]
    assert record_choice("worst:2", rows) == [1, 3]
    assert record_choice("3,0,3", rows) == [3, 0]
    assert parse_record("worst:4", 4) == (4, [])


@pytest.mark.parametrize("resume", ["nowhere/", "nowhere", "folder", "folder/", "notrows.csv"])
def test_resume_needs_a_rows_file_a_sweep_wrote(tmp_path, capsys, resume):
    (tmp_path / "folder").mkdir()
    (tmp_path / "notrows.csv").write_text("a,b\n1,2\n")
    before = sorted(tmp_path.rglob("*"))
    path = write_sweep(tmp_path, TINY)
    code, err = main_sweep(capsys, path, "--resume", f"{tmp_path}/{resume}")
    assert code == 2 and err.count("\n") == 1 and f"--resume {tmp_path}/{resume}: " in err, err
    assert sorted(tmp_path.rglob("*")) == sorted([*before, path])  # nothing written
    with pytest.raises(ResumeError):
        run_sweep(load_sweep(path), rows_path=tmp_path / resume, out=tmp_path, resume=True)


def test_resume_with_out_or_rows_is_refused(tmp_path, capsys):
    path = write_sweep(tmp_path, TINY)
    rows = tmp_path / "rows.csv"
    rows.write_text("")
    SweepPaths.of(rows).provenance.write_text("{}")
    for option in ("--out", "--rows"):
        code, err = main_sweep(capsys, path, "--resume", rows, option, tmp_path / "elsewhere")
        assert code == 2 and err.count("\n") == 1 and err.startswith(f"ppc-mujoco: error: {option} "), err
    assert not (tmp_path / "elsewhere").exists()


def test_a_sweep_varies_q0_over_keyframe_names_when_the_base_gives_numbers(tmp_path):
    """A keyframe's name is not broadcast over the base's list of joint positions (it became
    ['start', 'start']: "vary.q0[0]: expected a number, got 'start'")."""
    model = (ROOT / "models" / "two_link.xml").read_text().replace(
        "</mujoco>", '<keyframe><key name="start" qpos="0.135 1.82"/><key name="near" qpos="0.14 1.81"/></keyframe></mujoco>')
    (tmp_path / "two_link.xml").write_text(model)
    scenario = (SCENARIOS / "paper.yaml").read_text()
    scenario = "\n".join(f"model: {tmp_path / 'two_link.xml'}" if line.startswith("model:") else line
                         for line in scenario.splitlines())
    (tmp_path / "base.yaml").write_text(scenario)
    path = tmp_path / "s.yaml"
    path.write_text(f"name: s\nbase: {tmp_path / 'base.yaml'}\nset: {{duration: 0.05}}\nvary:\n  q0: [start, near]\n")
    sweep = load_sweep(path)
    runs = list(scenarios(sweep))
    assert [run.keyframe for _, _, run in runs] == ["start", "near"]
    started = [prepare(run).scenario.q0 for _, _, run in runs]
    assert np.array_equal(started[0], [0.135, 1.82]) and np.array_equal(started[1], [0.14, 1.81])
