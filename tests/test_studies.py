"""The committed study tables reproduce. A run is a pure function of its scenario, and a
draw's rows depend on that draw alone (its own scan, its own runs), so re-running a
few draws of every study (into a temporary folder, never over the committed files) must
give their committed rows byte for byte; the single runs of the paper's start (``points``,
``match``, the ``paper`` conditions) are re-run in full. The whole tables reproduce too,
behind an explicit switch (about half an hour on two cores):

    PPC_MUJOCO_FULL_STUDIES=1 python -m pytest tests/test_studies.py -k full

The figures are drawn again from the committed tables."""

from __future__ import annotations

import csv
import dataclasses
import os

import numpy as np
import pytest
import yaml

from ppc_mujoco.apps.studies import Runner, load_study, read_tables, run_study, summarise, tuned_gain
from ppc_mujoco.apps.study_data import KEY_COLUMNS
from ppc_mujoco.apps.study_figures import draw_study
from ppc_mujoco.arm.model import load_arm
from ppc_mujoco.cli import main
from ppc_mujoco.errors import ScenarioError
from ppc_mujoco.simulation.engine import simulate

from .conftest import ROOT
from .test_level_scan import bisected

TABLES = ROOT / "recordings" / "studies"
STUDIES = ROOT / "scenarios" / "studies"
NAMES = ["control_period", "servo", "camera", "baseline", "monte_carlo", "sensitivity", "arms"]
#: The draw re-run by default: one that is not the first, so that its rows come without the draws
#: before it being run (every block runs at least 10 draws, so it is in each; it is scanned on
#: every level where a block scans its first 10 or 20 so, and stops at its first failure in
#: servo's kv block, which scans its first 5 so).
SUBSET = (7,)


def _lines(path) -> tuple[str, list[str]]:
    text = path.read_text()
    header, *rows = text.splitlines()
    return header, rows


def _keyed(header: str, rows: list[str], kind: str) -> dict[tuple, str]:
    """Each row's text by its key columns (the text itself is compared)."""
    cols = next(csv.reader([header]))
    where = [cols.index(k) for k in KEY_COLUMNS[kind]]
    return {tuple(cells[i] for i in where): row for row, cells in zip(rows, csv.reader(rows))}


@pytest.mark.parametrize("name", NAMES)
def test_a_subset_of_draws_rewrites_its_committed_rows_byte_for_byte(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a warning of MuJoCo's writes MUJOCO_LOG.TXT into the working directory
    sf, _ = load_study(STUDIES / f"{name}.yaml")
    res = run_study(STUDIES / f"{name}.yaml", tmp_path / "out", draws=SUBSET, figure=False, say=lambda line: None)
    assert {f.parent for f in res.files} == {tmp_path / "out"}
    for block in sf.blocks:
        new_header, new_rows = _lines(tmp_path / "out" / f"{name}_{block.name}.csv")
        old_header, old_rows = _lines(TABLES / f"{name}_{block.name}.csv")
        assert new_header == old_header, f"{name}_{block.name}.csv: columns changed"
        old = _keyed(old_header, old_rows, block.kind)
        assert new_rows, f"{name}_{block.name}: no rows re-run"
        for key, row in _keyed(new_header, new_rows, block.kind).items():
            assert key in old, f"{name}_{block.name}.csv has no row {key}"
            assert row == old[key], f"recordings/studies/{name}_{block.name}.csv row {key} no longer reproduces"


def test_the_figures_draw_from_the_committed_tables(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for name in NAMES:
        sf, path = load_study(STUDIES / f"{name}.yaml")
        tables = read_tables(sf, name, TABLES)
        png = draw_study(sf, Runner(sf, path, threads=2, say=lambda line: None), tables, tmp_path / f"{name}.png")
        assert png.stat().st_size > 50_000


@pytest.mark.skipif(os.environ.get("PPC_MUJOCO_FULL_STUDIES") != "1", reason="the full tables: set PPC_MUJOCO_FULL_STUDIES=1")
@pytest.mark.parametrize("name", NAMES)
def test_full_study_rewrites_its_committed_tables_byte_for_byte(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    sf, _ = load_study(STUDIES / f"{name}.yaml")
    run_study(STUDIES / f"{name}.yaml", tmp_path / "out", figure=False, say=lambda line: None)
    for block in sf.blocks:
        assert (tmp_path / "out" / f"{name}_{block.name}.csv").read_bytes() == (TABLES / f"{name}_{block.name}.csv").read_bytes()


def _one_draw_study(tmp_path):
    """Draw 0 of the control period study (same population box and seed) under the kinematic
    engine: its scan over T = 1..64 ms, and its run at T = 33 ms."""
    path = tmp_path / "one_draw.yaml"
    path.write_text(f"""\
study: control_period
base: {ROOT / 'scenarios' / 'paper.yaml'}
laws: {STUDIES / 'laws.yaml'}
duration: 10.0
set: {{engine: kinematic}}
population: {{n: 1, seed: 1, phi_hat0: [[0.1, 0.1], [1.0, 1.0]], q0_spread: [0.02, 0.02], start_within: 0.9}}
blocks:
  - {{kind: threshold, name: period, knob: control_period, levels: [1, 64], conditions: [{{label: ppc}}]}}
  - {{kind: rate, name: at_33, laws: [ppc], at: [[control_period, 33]]}}
""")
    res = run_study(path, tmp_path / "out", figure=False, say=lambda line: None)
    return path, res.tables


def test_the_scan_finds_a_first_failure_below_the_bisected_threshold(tmp_path, monkeypatch):
    """Draw 0 breaks at T = 33 ms and holds again at 34 ms; a bisection of 1..64 ms never
    tries 33 and reports a later level (42 ms)."""
    monkeypatch.chdir(tmp_path)
    _, tables = _one_draw_study(tmp_path)
    (row,) = tables["period"]
    assert row["draw"] == 0 and len(row["outcomes"]) == 64 and row["evaluations"] == 64
    assert row["broken_level"] == row["outcomes"].index("b") + 1 == 33
    assert row["outcomes"][33] == "h" and row["held_above"] > 0  # holds again at 34 ms
    broke = {1 + j for j, c in enumerate(row["outcomes"]) if c == "b"}
    assert row["broken_level"] < bisected(broke, 1, 64) == 42


def test_a_broken_run_s_table_figures_stop_at_its_first_crossing(tmp_path, monkeypatch):
    """The row of a run that breaks holds its figures up to the step of its first crossing:
    the same run carried on past the break has a far lower margin and larger peaks."""
    monkeypatch.chdir(tmp_path)
    path, tables = _one_draw_study(tmp_path)
    (row,) = tables["at_33"]
    assert row["held"] == 0 and row["status"] == "stopped"
    sf, _ = load_study(path)
    runner = Runner(sf, path, threads=1, say=lambda line: None)
    stopped = runner.scenario({**runner.draws([0])[0], "control_period": 0.033})
    assert stopped.on_violation == "stop"
    full = simulate(dataclasses.replace(stopped, on_violation="continue"))
    log = full.kept_log()
    k = round(row["first_crossing"] / 0.033)  # the step of the first crossing, the last in the figures
    e, delta = log.column("e_true")[: k + 1], log.column("delta")[: k + 1]
    ratio = np.max(np.where(e >= 0, e / delta, -e / (np.asarray(stopped.bounds.lower) * delta)))
    assert row["margin_min"] == pytest.approx(1.0 - ratio, rel=1e-5)
    u_peak = np.max(np.abs(log.column("u")[: k + 1]), axis=0)
    assert [row["u_peak_1"], row["u_peak_2"]] == pytest.approx(u_peak.tolist(), rel=1e-5)
    after = full.metrics  # the motion after the break, which the table leaves out
    assert after.margin_min < row["margin_min"] - 0.1 and max(after.u_peak) > max(u_peak)


_HEAD = (f"base: {ROOT / 'scenarios' / 'paper.yaml'}\nlaws: {STUDIES / 'laws.yaml'}\nduration: 0.2\n"
         "set: {engine: kinematic}\npopulation: {n: 2, seed: 1}\nblocks:\n")


@pytest.mark.parametrize("text, key", [
    ("study: control_period\n" + _HEAD + "  - {kind: threshold, name: p, knob: control_period, levels: [5, 1], "
     "conditions: [{label: a}]}\n", "levels"),
    ("study: control_period\n" + _HEAD + "  - {kind: threshold, name: p, knob: control_period, levels: [1, 2], "
     "conditions: [{label: a}], paired: [[a, b]]}\n", "paired"),
    ("study: my_study\n" + _HEAD + "  - {kind: rate, name: r, laws: [ppc]}\n", "study"),
    # a population that does not fit the block's arm: two joints' spread for the 3-DOF arm
    ("study: arms\n" + _HEAD + f"  - {{kind: rate, name: r, laws: [ppc], base: {ROOT / 'scenarios' / 'three_dof.yaml'}, "
     "population: {n: 2, q0_spread: [0.02, 0.02]}}\n", "blocks.r.population.q0_spread"),
    ("study: arms\n" + _HEAD.replace("{n: 2, seed: 1}", "{n: 2, phi_hat0: [[0.1, 0.1, 0.1], [1.0, 1.0, 1.0]]}")
     + "  - {kind: rate, name: r, laws: [ppc]}\n", "population.phi_hat0"),
    ("study: arms\n" + _HEAD.replace("{n: 2, seed: 1}", "{n: 2, phi_hat0: [[0.5, 0.1], [0.2, 1.0]]}")
     + "  - {kind: rate, name: r, laws: [ppc]}\n", "phi_hat0"),
    ("study: sensitivity\n" + _HEAD + "  - {kind: rate, name: r, laws: [ppc], population: {n: 2, phi_hat0: [[0.5, 0.1], [0.2, 1.0]]}}\n",
     "population.phi_hat0"),
    ("study: sensitivity\n" + _HEAD + "  - {kind: threshold, name: p, knob: control_period, levels: [1, 2], "
     "conditions: [{label: a, population: {n: 2, start_within: 1.5}}]}\n", "population.start_within"),
    # a condition's own population that does not fit the arm (after the first block had run: a
    # broadcasting traceback, or "no start ... in 1000 tries" blamed on the study's population)
    ("study: sensitivity\n" + _HEAD + "  - {kind: rate, name: r, laws: [ppc]}\n  - {kind: threshold, name: p, knob: control_period, "
     "levels: [1, 2], conditions: [{label: a, population: {n: 2, q0_spread: [0.02, 0.02, 0.02]}}]}\n",
     "blocks.p.conditions[0].population.q0_spread"),
    ("study: sensitivity\n" + _HEAD + "  - {kind: rate, name: r, laws: [ppc]}\n  - {kind: threshold, name: p, knob: control_period, "
     "levels: [1, 2], conditions: [{label: a, population: {n: 2, phi_hat0: [[0.1, 0.1, 0.1], [1.0, 1.0, 1.0]]}}]}\n",
     "blocks.p.conditions[0].population.phi_hat0"),
    # a between block at level 0 ran the blocks before it, then blamed the scenario's control_period
    ("study: arms\n" + _HEAD + "  - {kind: rate, name: r, laws: [ppc]}\n  - {kind: between, name: b, levels: [0], first: 1}\n",
     "levels[0]"),
    # a block population's seed, spread or box out of range were NumPy tracebacks
    ("study: sensitivity\n" + _HEAD + "  - {kind: rate, name: r, laws: [ppc], population: {n: 2, seed: -1}}\n", "population.seed"),
    ("study: sensitivity\n" + _HEAD + "  - {kind: rate, name: r, laws: [ppc], population: {n: 2, q0_spread: [-0.1, 0.02]}}\n",
     "population.q0_spread"),
    ("study: sensitivity\n" + _HEAD + "  - {kind: rate, name: r, laws: [ppc], population: {n: 2, phi_hat0: [[0.1, 0.1], [.inf, 1.0]]}}\n",
     "population.phi_hat0"),
    # a tune block's unknown law or reference ran the blocks before it, then named neither file nor key
    ("study: baseline\n" + _HEAD + "  - {kind: rate, name: r, laws: [ppc]}\n  - {kind: tune, name: t, levels: [0, 2], "
     "laws: [{law: nolaw, label: x}]}\n", "blocks.t.laws[0].law"),
    ("study: baseline\n" + _HEAD + "  - {kind: rate, name: r, laws: [ppc]}\n  - {kind: tune, name: t, levels: [0, 2], "
     "reference: nolaw, laws: [{law: funnel_controller, label: x}]}\n", "blocks.t.reference"),
    ("study: baseline\n" + _HEAD + "  - {kind: rate, name: r, laws: [ppc]}\n  - {kind: rate, name: r2, laws: [ppc, nolaw]}\n",
     "blocks.r2.laws[1]"),
    # a tune block with no law, or one label twice, ran (an empty table; two tuned laws of one name)
    ("study: baseline\n" + _HEAD + "  - {kind: tune, name: t, levels: [0, 2], laws: []}\n", "tune.laws"),
    ("study: baseline\n" + _HEAD + "  - {kind: tune, name: t, levels: [0, 2], laws: [{law: funnel_controller, label: x}, "
     "{law: ppc, label: x}]}\n", "tune.laws"),
    # a block's duration 0 silently ran the study's duration
    ("study: arms\n" + _HEAD + "  - {kind: between, name: b, levels: [5], first: 1, duration: 0}\n", "between.duration"),
    # no start inside the start rule: the line names the file and the block's key (was "population: ...", no file)
    ("study: sensitivity\n" + _HEAD + "  - {kind: rate, name: r, laws: [ppc], population: {n: 2, start_within: 0.001}}\n",
     "blocks.r.population.start_within"),
    ("study: control_period\n" + _HEAD.replace(str(ROOT / "scenarios" / "paper.yaml"), "missing_scenario.yaml")
     + "  - {kind: rate, name: r, laws: [ppc]}\n", "base"),
    ("study: control_period\n" + _HEAD.replace(str(STUDIES / "laws.yaml"), "missing_rivals.yaml")
     + "  - {kind: rate, name: r, laws: [ppc]}\n", "laws"),
    ("study: control_period\n" + _HEAD + "  - {kind: rate, name: r, laws: [ppc], first: 5}\n", "blocks.r.first"),
    ("study: control_period\n" + _HEAD + "  - {kind: threshold, name: p, knob: control_period, levels: [1, 2], "
     "conditions: [{label: a, first: 3}]}\n", "blocks.p.conditions.a.first"),
])
def test_a_hostile_study_file_is_one_line_naming_the_file_and_the_key_before_any_run(text, key, tmp_path, monkeypatch,
                                                                                     capsys):
    """Reversed levels, a pairing of an unknown condition and a study that names no figure
    were tracebacks (the last after every run of the study); so were a population whose box
    or spread does not fit the arm (a NumPy broadcasting error); a box with lower > upper ran;
    a missing base or laws file was a line that named the missing file but not the study's key;
    a ``first`` above the population's n ran the population silently."""
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    assert main(["study", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(path) in err[0] and key in err[0], err
    assert not (tmp_path / "out").exists()


def test_a_first_is_judged_against_the_block_s_own_population(tmp_path):
    """A block with a population of its own (another arm) takes its first draws from it: a
    first above the study's n but within the block's is not refused (arms.yaml was), one
    above the block's is, naming the block's population."""
    good = tmp_path / "own.yaml"
    good.write_text("study: arms\n" + _HEAD + "  - {kind: rate, name: r, laws: [ppc], population: {n: 5, seed: 1}, first: 4}\n")
    load_study(good)
    bad = tmp_path / "over.yaml"
    bad.write_text("study: arms\n" + _HEAD + "  - {kind: rate, name: r, laws: [ppc], population: {n: 5, seed: 1}, first: 6}\n")
    with pytest.raises(ScenarioError, match=r"blocks\.r\.first: first 6 is larger than the population \(blocks\.r\.population\.n = 5\)"):
        load_study(bad)


def test_first_is_judged_against_the_population_of_its_block_or_condition(tmp_path):
    """A block or condition with a population of its own may run more draws than the study's
    population: the shipped arms study (blocks of 200 draws, a study population of 30) was refused
    ('first 100 is larger than the population (population.n = 30)'); above its own n it is refused."""
    load_study(STUDIES / "arms.yaml")
    own = "{n: 200, seed: 1}"
    ok = tmp_path / "ok.yaml"
    ok.write_text("study: arms\n" + _HEAD + f"  - {{kind: rate, name: r, laws: [ppc], first: 100, population: {own}}}\n"
                  f"  - {{kind: threshold, name: p, knob: control_period, levels: [1, 2], conditions: [{{label: a, first: 100, "
                  f"population: {own}}}]}}\n  - {{kind: between, name: b, levels: [5], first: 100, population: {own}}}\n")
    load_study(ok)
    bad = tmp_path / "bad.yaml"
    bad.write_text("study: arms\n" + _HEAD + "  - {kind: between, name: b, levels: [5], first: 300, population: {n: 200}}\n")
    with pytest.raises(ScenarioError, match="blocks.b.first"):
        load_study(bad)


def test_the_summary_calls_the_sampled_data_estimate_no_bound():
    """docs/sampled_data.md proves no sufficient condition: min(T_barrier, T_adaptation) is a
    heuristic and a necessary condition; the summary printed it as the 'sampled-data bound'."""
    sf, _ = load_study(STUDIES / "control_period.yaml")
    lines = [line for line in summarise(sf, read_tables(sf, "control_period", TABLES)) if "T_barrier, T_adaptation" in line]
    assert lines and all("not a bound" in line and "bound =" not in line and "<= bound" not in line for line in lines)


def test_a_block_base_that_is_not_a_scenario_is_one_line(tmp_path, monkeypatch, capsys):
    """A block's base: naming a study file was a KeyError traceback (the population's sizes were
    read from the base before it was parsed as a scenario)."""
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "bad.yaml"
    path.write_text("study: arms\n" + _HEAD + f"  - {{kind: rate, name: r, laws: [ppc], base: {STUDIES / 'sensitivity.yaml'}}}\n")
    assert main(["study", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a scenario file" in err[0], err
    assert not (tmp_path / "out").exists()


def test_a_fault_of_the_base_scenario_names_the_base_file_and_the_study_key(tmp_path, monkeypatch, capsys):
    """A base scenario the study cannot run was blamed on a file that does not exist
    (``bad-study.yaml: controller.k[1]: ...``); it names the study's ``base`` key (or the
    block's) and the base file that is there."""
    monkeypatch.chdir(tmp_path)
    base = tmp_path / "bad.yaml"
    base.write_text((ROOT / "scenarios" / "paper.yaml").read_text().replace("k: [1.0, 1.0]", "k: [1.0, -1.0]")
                    .replace("../models/", f"{ROOT / 'models'}/"))
    study = tmp_path / "s.yaml"
    study.write_text("study: arms\n" + _HEAD + f"  - {{kind: rate, name: r, laws: [ppc], base: {base}}}\n")
    assert main(["study", str(study), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "-study.yaml" not in err[0], err
    assert f"s.yaml: blocks.r.base: {base}: controller.k[1]: expected a number > 0" in err[0], err


def test_an_unknown_study_name_lists_the_studies_not_the_laws_file(tmp_path, monkeypatch, capsys):
    """``study NAME`` with a name found nowhere lists the shipped studies; the studies' folder's
    laws file is not one (``study laws`` says so), so it is not offered."""
    monkeypatch.chdir(tmp_path)
    assert main(["study", "no_such_study"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no shipped study of that name (shipped: arms, " in err[0], err
    assert "laws" not in err[0].split("shipped:")[1], err


def test_the_survival_line_shows_no_zero_width_interval_and_how_many_runs_were_followed_past_the_horizon():
    """Kaplan–Meier over the committed Monte Carlo rows: ppc breaks none of 200 starts, so
    Greenwood gives no interval (it printed [0.0, 0.0] %); the constant gain's interval at 20 s
    rests on the 19 held draws that were long-checked, which the line says."""
    sf, _ = load_study(STUDIES / "monte_carlo.yaml")
    lines = summarise(sf, read_tables(sf, "monte_carlo", TABLES))
    survival = {lines[i - 1].split(":")[0].strip(): line for i, line in enumerate(lines) if "Kaplan–Meier" in line}
    assert "[0.0, 0.0]" not in survival["ppc"] and "no break: no Greenwood interval" in survival["ppc"]
    assert "by 20 s = 7.5 [4.6, 12.1] %" in survival["constant_gain_peak_kappa"]
    assert "19 runs followed past 3 s, 0 of them broke there" in survival["constant_gain_peak_kappa"]


def test_the_pareto_magnitudes_are_over_held_runs_only():
    """A broken run stops at its first crossing, so its chatter and feedback effort cover a
    shorter run: the Pareto summary takes their medians over the held runs and says how many
    (κ = 0.5 c k holds on 5 of the 100 starts; over all 100 its chatter median was 0.00154,
    over the 5 held ones it is 0.00225 rad/s)."""
    sf, _ = load_study(STUDIES / "baseline.yaml")
    tables = read_tables(sf, "baseline", TABLES)
    line = next(s for s in summarise(sf, tables) if s.strip().startswith("constant_gain c = 0.5:"))
    held = [r["chatter"] for r in tables["pareto"] if r["law"] == "constant_gain" and r["gain_scale"] == 0.5 and r["held"]]
    assert len(held) == 5 and "over its 5 held runs" in line
    assert f"chatter {float(np.median(held)):.3g} [" in line, line


def test_a_condition_that_moves_the_bound_or_the_box_draws_its_starts_again_and_one_that_moves_omega_does_not(tmp_path):
    """The start rule is judged on the condition's own bound: with Δ / 2 the population's
    starts (within 0.9 of the paper's Δ) would leave the bound at t = 0 and refuse to run;
    a box or a start rule of its own draws inside it; ω keeps the very same starts."""
    sf, path = load_study(STUDIES / "sensitivity.yaml")
    runner = Runner(sf, path, threads=1, say=lambda line: None)
    population = runner.draws(range(10))
    cond = {c.label: c for b in sf.blocks if b.kind == "threshold" for c in b.conditions}
    half = cond["Δ / 2"]
    redrawn = runner.redrawn(population, half.population, half.set)
    reference = runner.scenario(half.set)
    arm = load_arm(reference)
    x_d0 = np.asarray(reference.trajectory.evaluate(0.0)[0])
    ratio = [np.max(np.abs(x_d0 - arm.x0(np.asarray(d["q0"]))) / reference.bounds.rho0) for d in redrawn.values()]
    assert max(ratio) < 0.9 and sorted(redrawn) == sorted(population)
    before = [np.max(np.abs(x_d0 - arm.x0(np.asarray(d["q0"]))) / reference.bounds.rho0) for d in population.values()]
    assert max(before) >= 1.0  # the population's own starts: some outside Δ / 2 at t = 0
    wide = cond["box [0.05, 1.5] m"]
    lo, hi = wide.population.phi_hat0
    inside = runner.redrawn(population, wide.population, wide.set)
    assert all(lo[j] <= d["controller.phi_hat0"][j] <= hi[j] for d in inside.values() for j in range(2))
    assert any(d["controller.phi_hat0"][0] > 1.0 for d in inside.values())  # beyond the population's box
    edge = cond["start within 0.5 Δ"]
    near = runner.redrawn(population, edge.population, edge.set)
    assert max(np.max(np.abs(x_d0 - arm.x0(np.asarray(d["q0"]))) / runner.nominal.bounds.rho0) for d in near.values()) < 0.5
    fast = cond["ω × 2"]
    assert runner.redrawn(population, fast.population, fast.set) is population


def test_the_matched_laws_are_the_tuning_block_s_gains():
    """Fair rivals: every ``*_matched`` law of laws.yaml is its base law with the gain per axis
    that the baseline study's ``tune`` block found (the committed table), so the tuning is
    reproducible (the subset test re-runs the block) and the rate blocks run what it found;
    each tuned run holds with at least PPC's margin on each axis of the paper's start."""
    sf, _ = load_study(STUDIES / "baseline.yaml")
    (block,) = [b for b in sf.blocks if b.kind == "tune"]
    rows = read_tables(sf, "baseline", TABLES)[block.name]
    laws = yaml.safe_load((STUDIES / "laws.yaml").read_text())
    for tuned in block.laws:
        (row,) = [r for r in rows if r["law"] == tuned.law]
        assert row["label"] == tuned.label and row["converged"] == 1 and row["held"] == 1
        assert row["margin_1"] >= row["target_margin_1"] and row["margin_2"] >= row["target_margin_2"]
        gains = [tuned_gain(row["level_1"], block.per_octave), tuned_gain(row["level_2"], block.per_octave)]
        assert laws[tuned.label] == {**laws[tuned.law], tuned.key: gains}, tuned.label


def test_the_threshold_summary_states_the_horizon_of_the_first_failures():
    """The long checks ran the first 30 draws at the level below their first failure for 20 s;
    8 broke there, so their 10 s first failure is an upper bound: the summary gives the share
    with its Wilson interval and the median with those draws moved down a level."""
    sf, _ = load_study(STUDIES / "control_period.yaml")
    tables = read_tables(sf, "control_period", TABLES)
    lines = summarise(sf, tables)
    at = next(i for i, line in enumerate(lines) if line.startswith("  ppc, kinematic engine:"))
    line = next(line for line in lines[at:] if line.strip().startswith("long check:"))
    checked = [r for r in tables["period"] if r["condition"] == "ppc, kinematic engine" and isinstance(r["held_long"], int)]
    late = sum(r["held_long"] == 0 for r in checked)
    assert (len(checked), late) == (30, 8)
    assert "8 of 30 draws (27 % [14, 44] %)" in line and "over 10 s, at most 42 ms [5 ms, 48 ms] over 20 s" in line, line


@pytest.mark.parametrize("figure", ["control_period", "servo", "camera", "baseline", "monte_carlo"])
def test_a_figure_whose_blocks_the_file_lacks_is_one_line_before_any_run(figure, tmp_path, monkeypatch, capsys):
    """A study file naming a figure without the blocks it draws was a traceback (StopIteration,
    KeyError) after every run of the study; --no-figure runs it."""
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "mine.yaml"
    path.write_text(f"study: {figure}\n" + _HEAD + "  - {kind: rate, name: r, laws: [ppc]}\n")
    assert main(["study", str(path), "--out", str(tmp_path / "out"), "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"ppc-mujoco: error: {path}: study: the {figure} figure draws the blocks named "), err
    assert not (tmp_path / "out").exists()
    if figure == "baseline":
        assert main(["study", str(path), "--out", str(tmp_path / "out"), "-q", "--no-figure"]) == 0
        assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["mine_r.csv", "mine_versions.json"]
