"""Studies: what physics, sensing and sampling do to the paper's guarantee, as distributions.

``ppc-mujoco study NAME [--out DIR]`` reads ``scenarios/studies/NAME.yaml`` (by name, from
``./scenarios/studies/`` or the shipped files): a base scenario,
a population of draws (initial estimate φ̂(0), joint angles q0, sensing seed), and blocks
of analysis, each run on the batched engine (``simulation.engine.run_scenarios``, all runs of a
round in one batch):

* ``threshold``: per draw, the first failure of a knob (control period, servo gain, torque
  limit, camera noise, latency): the smallest integer level that breaks, by scanning every
  level from the lowest up, all draws of a level in one batch (``apps.level_scan``; breaking
  is not monotone in the level, so no bisection), for each condition (gains, engine, a
  latency under noise); the first ``whole_grid`` draws on every level (P(break | level));
* ``rate``: P(break) of each law of ``laws.yaml`` (the paper's law, the constant gain, the
  rivals, the robust modifications, the mitigations) at fixed levels, on the same draws;
* ``pareto``: the constant gain over a grid of gains, and the laws, on the same draws
  (P(break) against noise amplification: chatter, peak |u|, feedback effort);
* ``points``: single runs of the paper's start (tables of steady error, drift, forces);
* ``match``: constant gains matched to the paper run by a figure (``apps.baseline``);
* ``tune``: every rival's gain per axis tuned by one rule on the paper's start (matched
  margin: per axis the smallest gain of a grid that holds with at least PPC's margin on
  that axis); the tuned laws (``*_matched`` of ``laws.yaml``) copy its table.

Every run stops at its first crossing of the bound (``UNTIL_CROSSING``), so the figures of
a broken run are those up to its first crossing, never of the motion after the break.

Each block writes ``DIR/NAME_BLOCK.csv`` (``DIR``: ``runs/studies/`` unless given; the
committed tables ``recordings/studies/`` and figures ``docs/figures/`` only through
``ppc-mujoco golden update --studies``) (one row per run or per draw; ``simulation.results``
metrics rounded to 6 significant digits), the study a figure ``DIR/NAME.png`` and a summary
(``summarise``: per condition n, P(break) with its Wilson interval, the thresholds'
median and 5–95 % quantiles, first-crossing times and margins) computed from the rows
alone, so ``--from DIR`` prints it again from committed tables. A run is a pure function of
its scenario: a subset of draws (``draws=``) gives the very rows of the full study.
"""

from __future__ import annotations

import copy
import csv
import io
import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np

from ..arm.model import load_arm
from ..errors import ScenarioError
from ..maths.stats import exact_mcnemar, holm, kaplan_meier, wilson_interval
from ..reading import kind_of, read_text
from ..simulation.engine import Batch, group_key, run_scenarios
from ..simulation.prepare import prepare
from ..simulation.results import RunResult
from ..sinks.files import atomic_write
from ..spec import shipped
from ..spec.scenario import Scenario, parse_scenario
from ..spec.shipped import study_names
from ..spec.study import (
    BetweenBlock,
    MatchBlock,
    ParetoBlock,
    PointsBlock,
    PopulationFile,
    RateBlock,
    StudyFile,
    ThresholdBlock,
    TuneBlock,
    parse_study,
)
from ..spec.validation import parse_yaml
from ..spec.variants import load_document, set_key
from ..version import __version__, dependency_versions
from .baseline import constant_gain_overrides, match_baseline
from .between_samples import judge_run
from .level_scan import ABOVE, BELOW, INSIDE, scan_levels
from .study_data import (
    COLUMNS,
    KEY_COLUMNS,
    KNOBS,
    Knob,
    break_curve,
    estimate_mismatch,
    median_interval,
    parse_cell,
    planar_curvature,
    quantiles,
    rate_of,
    regressor_norm2,
    sampled_data_bound,
    table_text,
    whole_grid_rows,
)
from .study_figures import FIGURES, draw_study, missing_blocks

__all__ = ["OUT_DIR", "COMMITTED_TABLE_DIR", "COMMITTED_FIGURE_DIR", "StudyFile", "StudyResult", "Runner", "COLUMNS", "KEY_COLUMNS",
           "load_study", "run_study", "draw_figure", "summarise", "read_tables", "study_names"]

#: Where a study writes by default, relative to the working directory: ``runs/studies/`` is
#: git-ignored, so a study never rewrites the committed tables (``recordings/studies/``) or
#: figures (``docs/figures/``) unless asked to (``--out``, or ``ppc-mujoco golden update --studies``).
OUT_DIR = Path("runs") / "studies"
#: The committed references a ``golden update --studies`` rewrites.
COMMITTED_TABLE_DIR = Path("recordings") / "studies"
COMMITTED_FIGURE_DIR = Path("docs") / "figures"
#: Beside a study's tables, the versions that made them (``NAME_versions.json``: ppc-mujoco,
#: MuJoCo, numba, NumPy): a table reproduces bit for bit only on the same versions.
VERSIONS_SUFFIX = "_versions.json"
#: Every run of a study stops at its first crossing of the bound (the loop's ``on_violation:
#: stop``): a broken run's figures (margins, peaks, effort, chatter, forces) are those up to
#: and including the step of its first crossing, never of the motion after the break.
UNTIL_CROSSING = {"on_violation": "stop"}


@dataclass
class StudyResult:
    name: str
    tables: dict[str, list[dict]]
    summary: list[str]
    files: list[Path] = field(default_factory=list)


# -- the runs ------------------------------------------------------------------------------

def _figures(result: RunResult) -> dict[str, Any]:
    """The figures of a run kept in a row (all judged on the true error)."""
    m = result.metrics
    held = bool(result.status == "completed" and np.all(m.held))
    crossing = float(np.nanmin(m.first_crossing)) if np.any(~np.isnan(m.first_crossing)) else math.nan
    row: dict[str, Any] = {"held": int(held), "status": result.status, "reason": result.reason,
                           "first_crossing": crossing, "margin_min": m.margin_min}
    for i, v in enumerate(m.margin):
        row[f"margin_{i + 1}"] = float(v)
    for i, v in enumerate(m.kappa_peak):
        row[f"kappa_peak_{i + 1}"] = float(v)
    row["kappa_e_peak"] = float(np.max(m.kappa_e_peak))
    for j, v in enumerate(m.u_peak):
        row[f"u_peak_{j + 1}"] = float(v)
    row.update(effort=m.effort, feedback_effort=m.feedback_effort, chatter=m.chatter)
    for j, v in enumerate(m.tau_acting_peak):
        row[f"tau_acting_peak_{j + 1}"] = float(v)
    for j, v in enumerate(m.tau_servo_peak):
        row[f"tau_servo_peak_{j + 1}"] = float(v)
    for j, v in enumerate(m.tau_acting_rms):
        row[f"tau_acting_rms_{j + 1}"] = float(v)
    for i, v in enumerate(m.rms_e):
        row[f"rms_e_{i + 1}"] = float(v)
    for j, v in enumerate(m.phi_final - result.setup.phi_true):
        row[f"phi_err_{j + 1}"] = float(v)
    return row


class Runner:
    """Builds the scenarios of a study (parsed from the base document with the overrides,
    no YAML round trip) and runs them in batches."""

    def __init__(self, sf: StudyFile, path: Path, *, threads: int, say: Callable[[str], None], base: Optional[str] = None,
                 population: Optional[PopulationFile] = None, key: str = "population", base_key: str = "base"):
        self.sf = sf
        self.path = path
        self.base_path = (path.parent / (base or sf.base)).resolve()
        self.base = load_document(self.base_path)
        self.population = population or sf.population
        self.key = key
        self.base_key = base_key
        laws_path = (path.parent / sf.laws).resolve()
        try:
            text = read_text(laws_path)
        except (OSError, UnicodeDecodeError) as exc:
            raise ScenarioError(f"cannot read the laws file: {exc}", path=str(laws_path)) from None
        laws = parse_yaml(text, path=laws_path)
        if not isinstance(laws, dict) or not all(isinstance(v, dict) for v in laws.values()):
            raise ScenarioError("expected a mapping of law labels to scenario keys", path=str(laws_path))
        self.laws: dict[str, dict] = laws
        self.threads = threads
        self.say = say
        nominal = self.scenario({})  # the base is a scenario (one line if not) before its sizes are read
        self.fits(self.population, key)
        arm = load_arm(nominal)
        self.nominal = nominal
        self.values = {"timestep": nominal.timestep, "control_period": nominal.control_period,
                       "kv": arm.model.actuator_gainprm[:, 0].tolist()}
        self.runs = 0
        self.wall = 0.0

    def fits(self, pop: PopulationFile, key: str) -> None:
        """The population ``pop`` (at ``key`` of the study file) has a box and spread of one
        value per link and per joint of this runner's base."""
        sizes = [("phi_hat0", pop.phi_hat0 and pop.phi_hat0[0], self.base["controller"]["phi_hat0"], "link (phi_hat0)"),
                 ("q0_spread", pop.q0_spread, self.base["q0"], "joint (q0)")]
        for name, given, of_base, what in sizes:
            if given is not None and len(given) != len(of_base):
                raise ScenarioError(f"expected one value per {what} of {self.base_path.name}, {len(of_base)}, got {len(given)}",
                                    path=str(self.path), key=f"{key}.{name}")

    def law(self, label: str) -> dict:
        if label not in self.laws:
            raise ScenarioError(f"unknown law {label!r}; laws: {', '.join(self.laws)}", key="laws")
        return self.laws[label]

    def scenario(self, overrides: dict, *, duration: Optional[float] = None) -> Scenario:
        doc = copy.deepcopy(self.base)
        for key, value in {**self.sf.set, **overrides, **UNTIL_CROSSING, "duration": duration or self.sf.duration}.items():
            set_key(doc, key, value)
        try:  # anchored at the base file, so that its model path resolves as it does there
            return parse_scenario(doc, path=self.base_path)
        except ScenarioError as exc:
            key, message = exc.problems[0]
            raise ScenarioError(f"{self.base_path}: {key + ': ' if key else ''}{message} (the base with this study's set, law and draw)",
                                path=str(self.path), key=self.base_key) from None

    def run(self, overrides: Sequence[dict], *, duration: Optional[float] = None, label: str = "") -> list[RunResult]:
        scenarios = [self.scenario(o, duration=duration) for o in overrides]
        out: list[Optional[RunResult]] = [None] * len(scenarios)
        t0 = time.perf_counter()
        for i, r in run_scenarios(scenarios, threads=self.threads, batch=max(1, len(scenarios))):
            out[i] = r
        dt = time.perf_counter() - t0
        self.runs += len(scenarios)
        self.wall += dt
        self.say(f"  {label}: {len(scenarios)} runs in {dt:.1f} s")
        return [r for r in out if r is not None]

    def logged(self, overrides: Sequence[dict], *, duration: Optional[float] = None) -> list[RunResult]:
        """Runs with their step logs (one batch; keep it to a few hundred runs)."""
        scenarios = [self.scenario(o, duration=duration) for o in overrides]
        arms: dict[str, Any] = {}
        setups = []
        for sc in scenarios:
            key = sc.physics.model_dump_json() + sc.engine
            if key not in arms:
                arms[key] = load_arm(sc)
            setups.append(prepare(sc, arm=arms[key]))
        t0 = time.perf_counter()
        out = []
        for group in _groups(setups):
            batch = Batch([setups[i] for i in group], threads=self.threads, recorded=range(len(group)), keep_events=False)
            out += list(zip(group, batch.run(keep_log=range(len(group)))))
        self.runs += len(setups)
        self.wall += time.perf_counter() - t0
        return [r for _, r in sorted(out, key=lambda p: p[0])]

    def starts(self, start: str, draws: dict[int, dict], first: Optional[int] = None) -> dict[int, dict]:
        """The runs of a condition: ``draws`` (those with index below ``first``, if given); the
        base's start alone (``paper``: draw -1); or the base's start with each draw's sensing
        seed (``paper_seeds``)."""
        if start == "paper":
            return {-1: {}}
        chosen = {i: d for i, d in draws.items() if first is None or i < first}
        if start == "paper_seeds":
            return {i: {"sensing.seed": i} for i in chosen}
        return chosen

    def draw_columns(self, i: int, draw: dict) -> dict:
        phi = draw.get("controller.phi_hat0", self.base["controller"]["phi_hat0"])
        q = draw.get("q0", self.base["q0"])
        return {"draw": i, **{f"phi_hat0_{j + 1}": float(v) for j, v in enumerate(phi)},
                **{f"q0_{j + 1}": float(v) for j, v in enumerate(q)}}

    def draws(self, indices: Sequence[int], *, population: Optional[PopulationFile] = None,
              overrides: Optional[dict] = None, key: Optional[str] = None) -> dict[int, dict]:
        """The draws ``indices`` of this runner's population (or of ``population``, at ``key``
        of the study file), the start rule judged on the scenario with ``overrides``: ``{i: overrides}``."""
        pop = population or self.population
        overrides = overrides or {}
        reference = self.scenario(overrides)
        q0 = np.asarray(self.base["q0"], dtype=float)
        phi0 = np.asarray(self.base["controller"]["phi_hat0"], dtype=float)
        arm = load_arm(reference)
        x_d0 = np.asarray(reference.trajectory.evaluate(0.0)[0])
        bounds = reference.bounds
        out = {}
        for i in indices:
            rng = np.random.default_rng([pop.seed, i])
            for _ in range(1000):
                phi = rng.uniform(np.asarray(pop.phi_hat0[0]), np.asarray(pop.phi_hat0[1])) if pop.phi_hat0 is not None else phi0
                q = q0 + (rng.uniform(-np.asarray(pop.q0_spread), pop.q0_spread) if pop.q0_spread is not None else 0.0)
                e0 = x_d0 - arm.x0(q)
                bound = np.where(e0 >= 0, bounds.rho0, bounds.rho0 * bounds.lower)
                if np.all(np.abs(e0) < pop.start_within * bound):
                    draw = {"controller.phi_hat0": [float(v) for v in phi], "q0": [float(v) for v in q], "sensing.seed": i}
                    try:
                        prepare(self.scenario({**overrides, **draw}), arm=arm)
                    except ScenarioError:
                        continue
                    out[i] = draw
                    break
            else:
                raise ScenarioError(f"draw {i}: no start inside {pop.start_within:g} of the bounds in 1000 tries",
                                    path=str(self.path), key=f"{key or self.key}.start_within")
        return out

    def redrawn(self, draws: dict[int, dict], population: Optional[PopulationFile], overrides: dict,
                key: Optional[str] = None) -> dict[int, dict]:
        """The draws of a block or condition: the study's ``draws``, or the same indices drawn
        again from its own ``population`` (another box, another start rule) or when its
        ``overrides`` move what the start rule is relative to (the bounds, the path's start)."""
        reference = self.scenario(overrides)
        moved = [(reference.bounds.rho0, self.nominal.bounds.rho0), (reference.bounds.lower, self.nominal.bounds.lower),
                 (reference.trajectory.evaluate(0.0)[0], self.nominal.trajectory.evaluate(0.0)[0])]
        if population is None and all(np.array_equal(np.asarray(a), np.asarray(b)) for a, b in moved):
            return draws
        return self.draws(list(draws), population=population, overrides=overrides, key=key)


def _groups(setups: Sequence[Any]) -> list[list[int]]:
    """Indices of the runs that can share a batch (``simulation.engine.group_key``)."""
    groups: dict[tuple, list[int]] = {}
    for i, s in enumerate(setups):
        groups.setdefault(group_key(s), []).append(i)
    return list(groups.values())


# -- the blocks ---------------------------------------------------------------------------

def _threshold(runner: Runner, block: ThresholdBlock, draws: dict[int, dict]) -> list[dict]:
    knob = KNOBS[block.knob]
    nv = runner.values
    lo, hi = block.levels
    rows = []
    for j, cond in enumerate(block.conditions):
        fixed = {**runner.law(cond.law), **cond.set}
        chosen = runner.starts("draws", draws, cond.first)
        if cond.start == "draws":  # the paper's start, and its seeds, take nothing of the draws' starts
            chosen = runner.redrawn(chosen, cond.population, fixed, key=f"blocks.{block.name}.conditions[{j}].population")
        mine = runner.starts(cond.start, chosen)

        def evaluate(pairs, fixed=fixed, cond=cond, mine=mine):
            res = runner.run([{**fixed, **knob.keys(level, nv), **mine[d]} for d, level in pairs],
                             duration=block.duration, label=f"{block.name} / {cond.label}")
            return [(bool(f["held"]), f) for f in map(_figures, res)]

        order = list(mine)
        # by the draw's index, as ``first``: a subset of draws gives the very rows of the full study
        whole = [d for d in order if block.whole_grid is None or d < block.whole_grid]
        found = scan_levels(evaluate, order, lo, hi, whole_grid=whole)
        for d, th in found.items():
            base = th.results[lo]
            above = th.held_above
            row = {"condition": cond.label, **runner.draw_columns(d, mine[d]), "where": th.where,
                   "held_level": th.last_held, "broken_level": th.broken,
                   "held_value": knob.value(th.last_held, nv) if th.where != BELOW else math.nan,
                   "broken_value": knob.value(th.broken, nv) if th.where != ABOVE else math.nan,
                   "evaluations": th.evaluations, "outcomes": th.outcomes,
                   "held_above": math.nan if above is None else above,
                   "base_margin_1": base["margin_1"], "base_margin_2": base["margin_2"],
                   "base_u_peak_1": base["u_peak_1"], "base_u_peak_2": base["u_peak_2"],
                   "base_tau_acting_peak_1": base["tau_acting_peak_1"], "base_tau_acting_peak_2": base["tau_acting_peak_2"],
                   "base_tau_acting_rms_1": base["tau_acting_rms_1"], "base_tau_acting_rms_2": base["tau_acting_rms_2"],
                   **{f"base_{c}_3": base[f"{c}_3"] for c in ("margin", "u_peak") if f"{c}_3" in base}}
            if th.where != BELOW:
                at = th.results[th.last_held]
                row.update(held_margin_min=at["margin_min"], held_kappa_peak_1=at["kappa_peak_1"],
                           held_kappa_peak_2=at["kappa_peak_2"])
            if th.where != ABOVE:
                row["broken_first_crossing"] = th.results[th.broken]["first_crossing"]
            rows.append(row)
        own = [r for r in rows if r["condition"] == cond.label]
        if block.long_check is not None:
            checked = [r for r in own if r["draw"] < block.long_check.draws and r["where"] != BELOW]
            res = runner.run([{**fixed, **knob.keys(r["held_level"], nv), **mine[r["draw"]]} for r in checked],
                             duration=block.long_check.duration, label=f"{block.name} / {cond.label}: long check")
            for r, result in zip(checked, res):
                f = _figures(result)
                r.update(held_long=f["held"], long_first_crossing=f["first_crossing"])
        if block.bound:
            _bound(runner, fixed, {**knob.keys(lo, nv)}, mine, own, duration=block.duration)
    return rows


def _bound(runner: Runner, fixed: dict, keys: dict, draws: dict[int, dict], rows: list[dict], *,
           duration: Optional[float]) -> None:
    """The sampled-data bound of each draw from its run at the finest level, made again with
    its log (in chunks: a log is ~0.5 MB a run): the largest estimate mismatch ρ and
    regressor ``‖W‖²`` over the run, its margins, the gains."""
    chunk = 20
    for start in range(0, len(rows), chunk):
        part = rows[start:start + chunk]
        logs = runner.logged([{**fixed, **keys, **draws[r["draw"]]} for r in part], duration=duration)
        for r, res in zip(part, logs):
            log = res.kept_log()
            q, u, phi = log.column("q_true"), log.column("u"), res.setup.phi_true
            rho = float(np.max(estimate_mismatch(q, log.column("phi_hat"), phi)))
            w2 = float(np.max(regressor_norm2(u)))
            xddot_d = np.gradient(log.column("xdot_d"), res.scenario.control_period, axis=0)
            remainder = 0.5 * float(np.max(np.linalg.norm(xddot_d - planar_curvature(q, u, phi), axis=1)))
            params: Any = res.scenario.controller_params
            peak = np.max(np.abs(log.column("e_true")), axis=0)
            t_b, t_a = sampled_data_bound(peak, res.scenario.bounds.rho0, params.k, params.Gamma, rho, w2, remainder)
            r.update(rho_max=rho, w2_max=w2, remainder=remainder, t_barrier=t_b, t_adaptation=t_a)


def _between(runner: Runner, block: BetweenBlock, draws: dict[int, dict]) -> list[dict]:
    """The first draws at each level, judged at their control instants and between them
    (``apps.between_samples``: the motion of a hold rebuilt from the run's log under the
    kinematic engine, the physics steps replayed under MuJoCo)."""
    knob = KNOBS[block.knob]
    chosen = runner.starts("draws", draws, block.first)
    rows = []
    chunk = 20  # a log is ~0.5 MB a run
    for level in block.levels:
        keys = {**block.set, **knob.keys(level, runner.values)}
        order = list(chosen)
        for start in range(0, len(order), chunk):
            part = order[start:start + chunk]
            t0 = time.perf_counter()
            logs = runner.logged([{**keys, **chosen[d]} for d in part], duration=block.duration)
            for d, res in zip(part, logs):
                b = judge_run(res, block.samples)
                f = _figures(res)
                rows.append({"level": level, "value": knob.value(level, runner.values), **runner.draw_columns(d, chosen[d]),
                             "held": f["held"], "first_crossing": f["first_crossing"], "dense_first_crossing": b.crossing_dense,
                             "ratio_samples": b.ratio_samples, "ratio_between": b.ratio_between, "rebuilt": b.rebuilt})
            runner.say(f"  {block.name} at level {level}: {len(part)} runs judged between samples in "
                       f"{time.perf_counter() - t0:.1f} s")
    return rows


def _rate(runner: Runner, block: RateBlock, draws: dict[int, dict]) -> list[dict]:
    rows = []
    levels: list[Optional[tuple[str, int]]] = list(block.at) or [None]
    # a block's own population is its runner's (run_study makes one for it): its draws are drawn
    # again only when the block's set moves what the start rule is judged on
    draws = runner.redrawn(runner.starts("draws", draws, block.first), None, {**block.set},
                           key=f"blocks.{block.name}.population")
    for at in levels:
        keys = KNOBS[at[0]].keys(at[1], runner.values) if at else {}
        for law in block.laws:
            fixed = {**runner.law(law), **block.set, **keys}
            res = runner.run([{**fixed, **draws[d]} for d in draws], duration=block.duration,
                             label=f"{block.name} / {law}" + (f" at {at[0]} {at[1]}" if at else ""))
            mine = [{"law": law, "knob": at[0] if at else "", "level": at[1] if at else "",
                     "value": KNOBS[at[0]].value(at[1], runner.values) if at else "", "draw": d, **_figures(r)}
                    for d, r in zip(draws, res)]
            if block.long_check is not None:
                checked = [r for r in mine if r["draw"] < block.long_check.draws and r["held"]]
                longer = runner.run([{**fixed, **draws[r["draw"]]} for r in checked], duration=block.long_check.duration,
                                    label=f"{block.name} / {law}: long check")
                for r, result in zip(checked, longer):
                    f = _figures(result)
                    r.update(held_long=f["held"], long_first_crossing=f["first_crossing"])
            rows += mine
    return rows


def _pareto(runner: Runner, block: ParetoBlock, draws: dict[int, dict]) -> list[dict]:
    rows = []
    params: Any = runner.nominal.controller_params
    k = np.asarray(params.k, dtype=float)
    runs: list[tuple[str, float, dict]] = [("constant_gain", c, constant_gain_overrides(c * k)) for c in block.gains]
    runs += [(law, math.nan, runner.law(law)) for law in block.laws]
    for label, c, keys in runs:
        fixed = {**keys, **block.set}
        res = runner.run([{**fixed, **draws[d]} for d in draws], duration=block.duration,
                         label=f"{block.name} / {label}" + (f" c = {c:g}" if not math.isnan(c) else ""))
        for d, r in zip(draws, res):
            rows.append({"law": label, "gain_scale": c, "draw": d, **_figures(r)})
    return rows


def _points(runner: Runner, block: PointsBlock) -> list[dict]:
    res = runner.run([{**runner.law(c.law), **c.set} for c in block.runs], duration=block.duration, label=block.name)
    return [{"run": c.label, **_figures(r)} for c, r in zip(block.runs, res)]


def _match(runner: Runner, block: MatchBlock) -> list[dict]:
    rows = []
    # match_baseline stops every run at its first crossing itself (UNTIL_CROSSING's rule)
    overrides = {**runner.sf.set, "duration": block.duration or runner.sf.duration}
    (ref,) = runner.run([{}], duration=block.duration, label=f"{block.name}: the reference")
    rows.append({"run": "ppc", "match": "", "kappa_1": math.nan, "kappa_2": math.nan, **_figures(ref)})
    for match in block.matches:
        try:
            b = match_baseline(runner.base_path, match, overrides=overrides)
        except ScenarioError as exc:  # a broken run stops at its crossing: its effort is cut short, and may match none
            rows.append({"run": f"constant_gain matched {match}", "match": match, "kappa_1": math.nan, "kappa_2": math.nan,
                         "held": math.nan, "status": "no match", "reason": str(exc).replace("--match: ", "")})
            runner.say(f"  {block.name}: {match}: {exc}")
            continue
        rows.append({"run": f"constant_gain matched {match}", "match": match, "kappa_1": float(b.kappa[0]),
                     "kappa_2": float(b.kappa[1]), "evaluations": b.evaluations, **_figures(b.matched)})
        runner.say(f"  {block.name}: {match}: kappa {np.round(b.kappa, 4).tolist()} ({b.evaluations} runs)")
    return rows


def tuned_gain(level: int, per_octave: int) -> float:
    """The gain of level ``j`` of a ``tune`` block, ``2^(j/per_octave)`` (what ``laws.yaml`` copies)."""
    return float(2.0 ** (level / per_octave))


def _tune(runner: Runner, block: TuneBlock) -> list[dict]:
    """Matched margin, one rule for every law: per axis the smallest level ``j`` of
    ``block.levels`` whose run holds with at least the reference's margin on that axis,
    every level scanned (no monotonicity assumed), the other axis at its current level;
    both axes from the highest level, updated together, until the pair repeats."""
    (ref,) = runner.run([runner.law(block.reference)], duration=block.duration, label=f"{block.name}: {block.reference}")
    target = [float(v) for v in ref.metrics.margin]
    axes = range(len(target))
    lo, hi = block.levels
    rows = [{"law": block.reference, "label": block.reference, **_figures(ref)}]
    for tuned in block.laws:
        base = runner.law(tuned.law)
        chosen: list[int] = [hi] * len(target)
        seen: list[list[int]] = []
        evaluations, rounds, converged, short = 0, 0, False, ""
        while rounds < block.rounds:
            rounds += 1
            pairs = [(axis, j) for axis in axes for j in range(lo, hi + 1)]
            gains = [[tuned_gain(j if a == axis else c, block.per_octave) for a, c in enumerate(chosen)] for axis, j in pairs]
            res = runner.run([{**base, tuned.key: g} for g in gains], duration=block.duration,
                             label=f"{block.name} / {tuned.law}: round {rounds}")
            evaluations += len(res)
            new: list[int] = []
            for axis in axes:
                ok = [j for (a, j), r in zip(pairs, res) if a == axis and r.status == "completed"
                      and bool(np.all(r.metrics.held)) and float(r.metrics.margin[axis]) >= target[axis]]
                if not ok:
                    short = (f"no gain in [{tuned_gain(lo, block.per_octave):.4g}, {tuned_gain(hi, block.per_octave):.4g}] "
                             f"on axis {axis + 1} holds with margin >= {target[axis]:.4g}")
                    break
                new.append(min(ok))
            if short:
                break
            converged = new == chosen
            if converged or new in seen:
                chosen = new
                break
            seen.append(chosen)
            chosen = new
        row: dict[str, Any] = {"law": tuned.law, "label": tuned.label, "key": tuned.key, "rounds": rounds,
                               "evaluations": evaluations, "converged": int(converged),
                               **{f"target_margin_{i + 1}": v for i, v in enumerate(target)}}
        if short:
            rows.append({**row, "status": "no match", "reason": short})
            runner.say(f"  {block.name}: {tuned.law}: {short}")
            continue
        (final,) = runner.run([{**base, tuned.key: [tuned_gain(j, block.per_octave) for j in chosen]}], duration=block.duration,
                              label=f"{block.name} / {tuned.law}: tuned")
        rows.append({**row, **{f"level_{i + 1}": j for i, j in enumerate(chosen)},
                     **{f"gain_{i + 1}": tuned_gain(j, block.per_octave) for i, j in enumerate(chosen)}, **_figures(final)})
    return rows


# -- tables -------------------------------------------------------------------------------

def read_tables(sf: StudyFile, name: str, folder: Path) -> dict[str, list[dict]]:
    """A study's tables read back from ``folder`` (``NAME_BLOCK.csv``), values parsed."""
    out = {}
    for block in sf.blocks:
        path = Path(folder) / f"{name}_{block.name}.csv"
        try:
            with open(path, newline="") as f:
                out[block.name] = [{k: parse_cell(v) for k, v in r.items()} for r in csv.DictReader(f)]
        except OSError as exc:
            raise ScenarioError(f"cannot read the table: {exc.strerror or exc}", path=str(path)) from None
    return out


# -- the summary ----------------------------------------------------------------------------

def _fmt_q(q: tuple[float, float, float], factor: float = 1.0, digits: str = ".3g") -> str:
    if math.isnan(q[1]):
        return "-"
    return f"{q[1] * factor:{digits}} [{q[0] * factor:{digits}}, {q[2] * factor:{digits}}]"


def _fmt_rate(s: dict) -> str:
    return (f"{s['broken']}/{s['n']} = {100 * s['p']:.1f} % [{100 * s['ci'][0]:.1f}, {100 * s['ci'][1]:.1f}] %; "
            f"first crossing {_fmt_q(s['crossing'])} s; margin of the held {_fmt_q(s['margin'])}")


def summarise(sf: StudyFile, tables: dict[str, list[dict]]) -> list[str]:
    """The study's numbers, from its rows alone: per condition n, P(break) and Wilson 95 %
    interval, quantiles (median [5 %, 95 %]) of thresholds, first crossings and margins."""
    lines = [f"{sf.study}: a population of {sf.population.n} draws (seed {sf.population.seed}), of which each block or "
             f"condition runs the first n it states; runs of {sf.duration:g} s unless stated; median [5 %, 95 %]; P(break) "
             "with its 95 % Wilson interval"]
    for block in sf.blocks:
        rows = tables.get(block.name, [])
        dur = getattr(block, "duration", None) or sf.duration
        if isinstance(block, ThresholdBlock):
            knob = KNOBS[block.knob]
            lines.append(f"{block.name}: first failure of {knob.name} per draw (the smallest level that breaks, every "
                         f"level scanned from {block.levels[0]} up to {block.levels[1]}; breaking is not monotone in the "
                         f"level; {dur:g} s runs, each stopped at its first crossing)")
            for cond in block.conditions:
                rs = [r for r in rows if r["condition"] == cond.label]
                inside = [r for r in rs if r["where"] == INSIDE]
                below = sum(r["where"] == BELOW for r in rs)
                above = sum(r["where"] == ABOVE for r in rs)
                # the first level that breaks; a draw that holds at the highest level counts as above
                # it (inf), one broken at the lowest level at the lowest
                thresholds = [r["broken_value"] if r["where"] != ABOVE else math.inf for r in rs]
                q = quantiles(thresholds)
                mid = median_interval(thresholds)
                lines.append(f"  {cond.label}: n = {len(rs)}; first failure {knob.name} = {_show_q(knob, q)} (median's 95 % "
                             f"interval {_show_q(knob, (mid[0], q[1], mid[1]))}); "
                             f"{below} break at the lowest level, {above} hold at the highest; "
                             "first crossing at the first broken level "
                             f"{_fmt_q(quantiles([r['broken_first_crossing'] for r in inside]))} s")
                lines += _non_monotone(knob, block, rs)
                if inside:  # the distributions are lumpy: how many draws share the commonest threshold
                    values = [r["broken_value"] for r in inside]
                    mode = max(sorted(set(values)), key=values.count)
                    lines.append(f"    commonest threshold {knob.show(mode)} on {values.count(mode)} of {len(rs)} draws")
                peaks = [max(r["base_tau_acting_peak_1"], r["base_tau_acting_peak_2"]) for r in rs]
                if any(v > 0 for v in peaks):  # a servo (MuJoCo): the force that acts at the lowest level
                    lines.append(f"    force that acts at level {block.levels[0]} (larger joint): peak |tau_acting| "
                                 f"{_fmt_q(quantiles(peaks))} N m, RMS "
                                 f"{_fmt_q(quantiles([max(r['base_tau_acting_rms_1'], r['base_tau_acting_rms_2']) for r in rs]))} N m")
                lines += _threshold_horizon(knob, rs, dur, block.long_check.duration if block.long_check else math.nan)
                if block.bound and rs:
                    ratio = [r["broken_value"] / min(r["t_barrier"], r["t_adaptation"]) for r in inside]
                    t_b = [min(r["t_barrier"], r["t_adaptation"]) for r in rs]
                    lines.append(f"    sampled-data estimate min(T_barrier, T_adaptation) (a heuristic and a necessary "
                                 f"frozen-time condition, not a bound) = {_fmt_q(quantiles(t_b), 1e3)} ms; "
                                 f"T*/estimate = {_fmt_q(quantiles(ratio))}; draws with T* <= estimate: "
                                 f"{sum(v <= 1.0 for v in ratio)} of {len(ratio)}")
                    barrier = sum(r["t_barrier"] < r["t_adaptation"] for r in rs)
                    lines.append(f"    T_barrier < T_adaptation on {barrier} of {len(rs)} draws; T*/T_adaptation = "
                                 f"{_fmt_q(quantiles([r['broken_value'] / r['t_adaptation'] for r in inside]))}")
                    tk = [r["held_value"] * max(r["held_kappa_peak_1"], r["held_kappa_peak_2"]) for r in inside]
                    # the incremental gain g = κ (1 + 2π ξ² tan(π ξ²/2)) at the run's peak ξ = max |e|/Δ
                    xi2 = [(1.0 - r["held_margin_min"]) ** 2 for r in inside]
                    tg = [v * (1.0 + 2.0 * math.pi * x * math.tan(0.5 * math.pi * x)) for v, x in zip(tk, xi2)]
                    lines.append(f"    at the last held T: T kappa_peak = {_fmt_q(quantiles(tk))}; T g at the peak ratio "
                                 f"(g = kappa (1 + 2 pi xi^2 tan(pi xi^2 / 2))) = {_fmt_q(quantiles(tg))}")
            for a, b in block.paired:
                lines.append(f"  paired: {_paired(knob, rows, a, b)}")
        elif isinstance(block, RateBlock):
            lines.append(f"{block.name}: P(break) per law ({dur:g} s runs)")
            changes = [f"{k} = {v}" for k, v in block.set.items()]
            if block.population is not None:  # its own starts: what differs from the study's
                study = sf.population.model_dump()
                changes += [f"population.{k} = {v}" for k, v in block.population.model_dump().items() if v != study[k]]
            levels: list[Optional[tuple[str, int]]] = [*block.at] if block.at else [None]
            for at in levels:
                here = [r for r in rows if not at or (r["knob"] == at[0] and r["level"] == at[1])]
                if at and here:
                    lines.append(f"  at {KNOBS[at[0]].name} = {KNOBS[at[0]].show(here[0]['value'])} (level {at[1]}):")
                elif not at:
                    lines.append(f"  at {', '.join(changes)}:" if changes else "  nominal:")
                else:
                    lines.append(f"  at {at[0]} level {at[1]}: no rows")
                for law in block.laws:
                    rs = [r for r in here if r["law"] == law]
                    if rs:
                        longs = [v for v in (r.get("held_long", math.nan) for r in rs) if not math.isnan(v)]
                        late = (f"; long check: {sum(v == 0 for v in longs)} of {len(longs)} held draws break in "
                                f"{block.long_check.duration:g} s runs") if longs and block.long_check else ""
                        lines.append(f"    {law}: {_fmt_rate(rate_of(rs))}{late}")
                        if longs and block.long_check:
                            lines.append(_survival(rs, dur, block.long_check.duration))
                lines += _against_ppc(here, block.laws)
        elif isinstance(block, BetweenBlock):
            lines += _between_lines(block, rows, dur)
        elif isinstance(block, ParetoBlock):
            lines.append(f"{block.name}: constant gain κ = c k and the laws ({dur:g} s runs, {block.set})")
            labels = [("constant_gain", c) for c in block.gains] + [(law, math.nan) for law in block.laws]
            for law, c in labels:
                rs = [r for r in rows if r["law"] == law and (math.isnan(c) or r["gain_scale"] == c)]
                if rs:
                    s = rate_of(rs)
                    # The magnitudes over the held runs only: a broken run stops at its crossing, so
                    # its chatter and effort cover a shorter run and are not on the same axes.
                    held = [r for r in rs if r["held"]]
                    rate = (f"  {law}{'' if math.isnan(c) else f' c = {c:g}'}: P(break) {s['broken']}/{s['n']} "
                            f"[{100 * s['ci'][0]:.1f}, {100 * s['ci'][1]:.1f}] %")
                    lines.append(rate + (f"; over its {len(held)} held runs: chatter "
                                         f"{_fmt_q(quantiles([r['chatter'] for r in held]))} rad/s; peak |u| "
                                         f"{_fmt_q(quantiles([max(r['u_peak_1'], r['u_peak_2']) for r in held]))} rad/s; "
                                         f"feedback effort {_fmt_q(quantiles([r['feedback_effort'] for r in held]))} rad^2/s"
                                         if held else "; no run held"))
            named = [{**r, "law": r["law"] if r["law"] != "constant_gain" else f"constant_gain c = {r['gain_scale']:g}"}
                     for r in rows]
            lines += _against_ppc(named, [f"constant_gain c = {c:g}" for c in block.gains] + list(block.laws))
        elif isinstance(block, TuneBlock):
            lines += _tune_lines(block, rows, dur)
        else:
            lines.append(f"{block.name}: the paper's start ({dur:g} s runs)")
            for r in rows:
                if r.get("status") == "no match":
                    lines.append(f"  {r['run']}: no match ({r['reason']})")
                    continue
                kap = f"kappa ({r['kappa_1']:.4g}, {r['kappa_2']:.4g}); " if "kappa_1" in r and not math.isnan(r["kappa_1"]) else ""
                lines.append(f"  {r['run']}: {kap}held {r['held']}, margin {r['margin_min']:+.3f} ({r['margin_1']:.3f}, "
                             f"{r['margin_2']:.3f}), first crossing {r['first_crossing']:.4g} s, effort {r['effort']:.4g}, "
                             f"feedback effort {r['feedback_effort']:.4g} rad^2/s, peak |kappa e| {r['kappa_e_peak']:.4g} m/s, "
                             f"chatter {r['chatter']:.3g} rad/s, RMS e ({1e3 * r['rms_e_1']:.3g}, {1e3 * r['rms_e_2']:.3g}) mm, "
                             f"phi_hat - phi ({1e3 * r['phi_err_1']:.3g}, {1e3 * r['phi_err_2']:.3g}) mm, peak tau acting "
                             f"({r['tau_acting_peak_1']:.3g}, {r['tau_acting_peak_2']:.3g}) / servo "
                             f"({r['tau_servo_peak_1']:.3g}, {r['tau_servo_peak_2']:.3g}) N m, RMS tau acting "
                             f"({r['tau_acting_rms_1']:.3g}, {r['tau_acting_rms_2']:.3g}) N m")
    return lines


def _between_lines(block: BetweenBlock, rows: Sequence[dict], duration: float) -> list[str]:
    """Per level: the verdicts at the control instants and on the motion between them."""
    knob = KNOBS[block.knob]
    lines = [f"{block.name}: the bound at the control instants and between them (kinematic engine: {block.samples} points "
             f"a hold; MuJoCo: every physics step; {duration:g} s runs, each stopped at its first crossing at an instant)"]
    for level in block.levels:
        rs = [r for r in rows if r["level"] == level]
        if not rs:
            continue
        held = [r for r in rs if r["held"]]
        dense_broke = [r for r in held if not math.isnan(r["dense_first_crossing"])]
        broken = [r for r in rs if not r["held"]]
        earlier = [r["first_crossing"] - r["dense_first_crossing"] for r in broken]
        # the motion left the bound before the hold that ends at the instant that saw it
        sooner = sum(v > r["value"] * (1 + 1e-9) for v, r in zip(earlier, broken))
        gap = [r["ratio_between"] - r["ratio_samples"] for r in held]
        lines.append(f"  {knob.name} = {knob.show(rs[0]['value'])}: n = {len(rs)}; broken at the instants {len(broken)}, "
                     f"on the motion {len(broken) + len(dense_broke)}; held at every instant but crossed between two: "
                     f"{len(dense_broke)} of {len(held)}")
        lines.append(f"    largest ratio |e_i|/bound_i of the held: between samples minus at samples "
                     f"{_fmt_q(quantiles(gap))}, largest between samples {max((r['ratio_between'] for r in held), default=math.nan):.4g}; "
                     f"of the broken, the motion crossed {_fmt_q(quantiles(earlier), 1e3)} ms before the instant that "
                     f"saw it ({sooner} of {len(broken)} more than one hold before); rebuilt x_true at the instants off the "
                     "recorded by at most "
                     f"{max(r['rebuilt'] for r in rs):.3g} m")
    return lines


def _threshold_horizon(knob: Knob, rows: Sequence[dict], duration: float, long: float) -> list[str]:
    """The horizon of the first failures: the long-checked draws ran their last held level for
    ``long`` s; one that broke there has a first failure over ``long`` s at or below that level
    (the levels below it ran ``duration`` s only: still an upper bound). Every checked run is
    followed to ``long`` s, so the Kaplan–Meier P(break by ``long`` s) at that level is the plain
    proportion; its Wilson interval."""
    checked = [r for r in rows if isinstance(r.get("held_long"), int)]
    if not checked:
        return []
    late = [r for r in checked if r["held_long"] == 0]
    lo, hi = wilson_interval(len(late), len(checked))
    short = [r["broken_value"] if r["where"] != ABOVE else math.inf for r in checked]
    longer = [r["held_value"] if r["held_long"] == 0 else v for r, v in zip(checked, short)]
    times = quantiles([r["long_first_crossing"] for r in late])
    return [f"    long check: {len(late)} of {len(checked)} draws ({100 * len(late) / len(checked):.0f} % [{100 * lo:.0f}, "
            f"{100 * hi:.0f}] %) break at their last held level in {long:g} s runs (at t = {_fmt_q(times)} s): for them the "
            f"{duration:g} s first failure is an upper bound; median first failure of the {len(checked)} checked draws "
            f"{_show_q(knob, quantiles(short))} over {duration:g} s, at most {_show_q(knob, quantiles(longer))} over {long:g} s"]


def _tune_lines(block: TuneBlock, rows: Sequence[dict], duration: float) -> list[str]:
    """The tuned gains and what they give on the paper's start, against the reference."""
    lines = [f"{block.name}: every law's gain per axis tuned to {block.reference}'s margin on the paper's start ({duration:g} s "
             f"runs; per axis the smallest gain 2^(j/{block.per_octave}), j = {block.levels[0]}..{block.levels[1]}, that holds "
             f"with at least {block.reference}'s margin on that axis)"]
    for r in rows:
        if r["law"] == block.reference:
            lines.append(f"  {r['law']}: margins ({r['margin_1']:.3f}, {r['margin_2']:.3f}), feedback effort "
                         f"{r['feedback_effort']:.4g} rad^2/s, chatter {r['chatter']:.3g} rad/s, peak kappa "
                         f"({r['kappa_peak_1']:.4g}, {r['kappa_peak_2']:.4g}) 1/s")
        elif r.get("status") == "no match":
            lines.append(f"  {r['law']} -> {r['label']}: no match ({r['reason']}; {r['evaluations']} runs)")
        else:
            lines.append(f"  {r['law']} -> {r['label']}: {r['key']} = ({r['gain_1']:.4g}, {r['gain_2']:.4g}) (levels "
                         f"{r['level_1']}, {r['level_2']}); margins ({r['margin_1']:.3f}, {r['margin_2']:.3f}) against "
                         f"({r['target_margin_1']:.3f}, {r['target_margin_2']:.3f}); feedback effort {r['feedback_effort']:.4g} "
                         f"rad^2/s, chatter {r['chatter']:.3g} rad/s; {r['evaluations']} runs in {r['rounds']} rounds, "
                         f"{'converged' if r['converged'] else 'stopped on a repeated pair or the round limit'}")
    return lines


def _survival(rows: Sequence[dict], duration: float, long: float) -> str:
    """P(break by t) = 1 − S(t), Kaplan–Meier: a run's first crossing is its event time; a run
    that held is censored at its end (``duration``), or, if its long check ran, at the long
    run's end (``long``) or at the long run's first crossing (an event)."""
    times, events = [], []
    for r in rows:
        if not r["held"]:
            times.append(r["first_crossing"])
            events.append(True)
        elif isinstance(r.get("held_long"), int):
            broke = r["held_long"] == 0
            times.append(r["long_first_crossing"] if broke else long)
            events.append(broke)
        else:
            times.append(duration)
            events.append(False)
    (s1, lo1, hi1), (s2, lo2, hi2) = kaplan_meier(times, events, [duration, long])
    followed = sum(t > duration for t in times)
    late = sum(e and t > duration for t, e in zip(times, events))

    def shown(s: float, lo: float, hi: float) -> str:  # Greenwood's interval has no width without an event
        return f"{100 * (1 - s):.1f} % (no break: no Greenwood interval)" if s == 1.0 else \
            f"{100 * (1 - s):.1f} [{100 * (1 - hi):.1f}, {100 * (1 - lo):.1f}] %"
    return (f"      survival (Kaplan–Meier over {len(rows)} runs, held runs censored at {duration:g} s, the long-checked at "
            f"{long:g} s): P(break by {duration:g} s) = {shown(s1, lo1, hi1)}, by {long:g} s = {shown(s2, lo2, hi2)}; "
            f"{followed} runs followed past {duration:g} s, {late} of them broke there (the interval at {long:g} s widens "
            "only with a break past it)")


def _against_ppc(rows: Sequence[dict], laws: Sequence[str], reference: str = "ppc") -> list[str]:
    """Every law against ``reference`` on the draws both ran: the discordant pairs, the exact
    McNemar p-value and Holm's adjustment over the laws compared."""
    ref = {r["draw"]: r["held"] for r in rows if r["law"] == reference}
    if not ref:
        return []
    pairs = []
    for law in laws:
        mine = {r["draw"]: r["held"] for r in rows if r["law"] == law}
        common = sorted(set(ref) & set(mine))
        if law == reference or not common:
            continue
        only_ref = sum(not ref[d] and mine[d] for d in common)  # the reference broke, the law held
        only_law = sum(ref[d] and not mine[d] for d in common)
        pairs.append((law, len(common), only_ref, only_law, exact_mcnemar(only_ref, only_law)))
    adjusted = holm([p for *_, p in pairs])
    return [f"    {law} against {reference} on {n} paired draws: only {reference} broke {a}, only {law} broke {b}; exact "
            f"McNemar p = {p:.2g}, Holm-adjusted over {len(pairs)} laws p = {q:.2g}"
            for (law, n, a, b, p), q in zip(pairs, adjusted)]


def _non_monotone(knob: Knob, block: ThresholdBlock, rows: Sequence[dict]) -> list[str]:
    """How many draws scanned on every level hold again above their first failure, and the
    curve P(break | level) (Wilson 95 %) at up to 9 levels."""
    whole = whole_grid_rows(rows)
    if not whole:
        return []
    broke = [r for r in whole if r["where"] != ABOVE]
    again = sum(r["held_above"] > 0 for r in broke)
    lo, hi = wilson_interval(again, len(broke))
    curve = break_curve(rows, block.levels[0])
    step = max(1, math.ceil(len(curve) / 9))
    shown = "; ".join(f"{j}: {100 * b / n:.0f} [{100 * c[0]:.0f}, {100 * c[1]:.0f}]" for j, b, n, c in curve[::step])
    return [f"    not monotone: {again} of the {len(broke)} broken draws scanned on every level ({len(whole)} scanned so) "
            f"hold again at some level above their first failure ({100 * again / max(len(broke), 1):.0f} % "
            f"[{100 * lo:.0f}, {100 * hi:.0f}] %)",
            f"    P(break | level) on those {len(whole)} draws, level: % [95 % interval]: {shown}"]


def _paired(knob: Knob, rows: Sequence[dict], a: str, b: str) -> str:
    """The first broken levels of conditions ``a`` and ``b`` on the draws both ran: the
    distribution of ``level_a − level_b`` and a two-sided sign test."""
    la = {r["draw"]: r["broken_level"] for r in rows if r["condition"] == a}
    lb = {r["draw"]: r["broken_level"] for r in rows if r["condition"] == b}
    common = sorted(set(la) & set(lb))
    diff = [int(la[d] - lb[d]) for d in common]
    if not diff:
        return f"{a} against {b}: no common draws"
    counts = {v: diff.count(v) for v in sorted(set(diff))}
    up, down = sum(v > 0 for v in diff), sum(v < 0 for v in diff)
    n = up + down
    p = exact_mcnemar(up, down)
    shown = ", ".join(f"{v:+d}: {c}" for v, c in counts.items())
    return (f"{a} minus {b}, first broken level, on {len(common)} common draws: {shown}; higher in {up}, lower in "
            f"{down}, equal in {len(diff) - n} (sign test p = {p:.2g})")


def _show_q(knob: Knob, q: tuple[float, float, float]) -> str:
    if math.isnan(q[1]):
        return "-"
    return f"{knob.show(q[1])} [{knob.show(q[0])}, {knob.show(q[2])}]"


# -- running a study ----------------------------------------------------------------------

def load_study(name_or_path: str | Path) -> tuple[StudyFile, Path]:
    """A study file by path, or by name (``./scenarios/studies/NAME.yaml``, else the shipped one)."""
    path = shipped.find(name_or_path, "study")
    if path.exists() and not path.is_file():
        raise ScenarioError(f"it is {kind_of(path.stat().st_mode)}, not a study file", path=str(path))
    if not path.is_file():
        raise ScenarioError(f"no study file (shipped studies: {', '.join(study_names())})", path=str(path))
    try:
        text = read_text(path)
    except (OSError, UnicodeDecodeError) as exc:
        cause = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
        raise ScenarioError(f"cannot read it as a study file (YAML text): {cause}", path=str(path)) from None
    sf = parse_study(parse_yaml(text, path=path), path=path, studies=study_names())
    if sf.study not in FIGURES:
        raise ScenarioError(f"unknown study {sf.study!r} (it names the figure to draw); studies: {', '.join(FIGURES)}",
                            path=str(path), key="study")
    for key, what in (("base", "scenario file"), ("laws", "laws file")):
        target = path.parent / getattr(sf, key)
        if not target.is_file():
            raise ScenarioError(f"no {what} {target.resolve()} (relative to this file)", path=str(path), key=key)
    for block in sf.blocks:
        knobs = [block.knob] if isinstance(block, ThresholdBlock) else [k for k, _ in block.at] if isinstance(block, RateBlock) else []
        for knob in knobs:
            if knob not in KNOBS:
                raise ScenarioError(f"unknown knob {knob!r}; knobs: {', '.join(KNOBS)}", path=str(path), key=f"blocks.{block.name}")
        # a subset larger than the population would run the population silently as if it were that many;
        # the population of a block or condition with one of its own is that one
        where = f"blocks.{block.name}"
        own = getattr(block, "population", None)
        block_pop, block_key = (own, f"{where}.population.n") if own is not None else (sf.population, "population.n")
        firsts: list[tuple[str, Optional[int], PopulationFile, str]] = []
        if isinstance(block, (RateBlock, BetweenBlock)):
            firsts.append((f"{where}.first", block.first, block_pop, block_key))
        elif isinstance(block, ThresholdBlock):
            for c in block.conditions:
                at = f"{where}.conditions.{c.label}"
                pop, n_key = (c.population, f"{at}.population.n") if c.population else (block_pop, block_key)
                firsts.append((f"{at}.first", c.first, pop, n_key))
        for key, first, pop, n_key in firsts:
            if first is not None and first > pop.n:
                raise ScenarioError(f"first {first} is larger than the population ({n_key} = {pop.n})", path=str(path), key=key)
    return sf, path


def check_figure(sf: StudyFile, path: Path) -> None:
    """One line, before any run, when the figure that ``study:`` names draws blocks the file
    does not have (it was a traceback after every run of the study)."""
    missing = missing_blocks(sf)
    if missing:
        raise ScenarioError(f"the {sf.study} figure draws the blocks named {', '.join(missing)}, which this file does not "
                            "have: name its blocks so, or run it with --no-figure", path=str(path), key="study")


def draw_figure(sf: StudyFile, path: Path, tables: dict[str, list[dict]], target: Path, *, threads: int = 2,
                say: Callable[[str], None] = print) -> Path:
    """The figure of a study from its tables (a few single runs are made again for time traces)."""
    check_figure(sf, path)
    return draw_study(sf, Runner(sf, path, threads=threads, say=say), tables, target)


def _named_laws(block: Any) -> list[tuple[str, str]]:
    """``(key, law)``: every law of the laws file that ``block`` names, with its key in the block."""
    if isinstance(block, (RateBlock, ParetoBlock)):
        return [(f"laws[{j}]", law) for j, law in enumerate(block.laws)]
    if isinstance(block, (ThresholdBlock, PointsBlock)):
        return [(f"{field}[{j}].law", c.law) for field in ("conditions", "runs") for j, c in enumerate(getattr(block, field, []))]
    if isinstance(block, TuneBlock):
        return [("reference", block.reference), *((f"laws[{j}].law", t.law) for j, t in enumerate(block.laws))]
    return []


def run_study(name_or_path: str | Path, out: Path = OUT_DIR, *, figure_dir: Optional[Path] = None,
              draws: Optional[Sequence[int]] = None, threads: int = 2, figure: bool = True,
              say: Callable[[str], None] = print) -> StudyResult:
    """Run a study; write its tables into ``out`` and its figure into ``figure_dir`` (default
    ``out``), each file whole or not at all. ``draws``: only these draws of the population
    (their rows are those of the full study), and the single runs."""
    sf, path = load_study(name_or_path)
    name = path.stem
    runner = Runner(sf, path, threads=threads, say=say)
    indices = list(range(sf.population.n)) if draws is None else sorted(set(draws))
    population = runner.draws(indices)
    # the blocks on another arm (base, population of their own): their runners and draws, and
    # every block's checks, before any run
    own: dict[tuple, tuple[Runner, dict[int, dict]]] = {}
    chosen: dict[str, tuple[Runner, dict[int, dict]]] = {}
    for block in sf.blocks:
        if isinstance(block, (ThresholdBlock, RateBlock, BetweenBlock)) and (block.base or block.population):
            key = (block.base, block.population.model_dump_json() if block.population else None)
            if key not in own:
                other = Runner(sf, path, threads=threads, say=say, base=block.base, population=block.population,
                               key=f"blocks.{block.name}.population",
                               base_key=f"blocks.{block.name}.base" if block.base else "base")
                n = other.population.n
                own[key] = (other, other.draws(list(range(n)) if draws is None else sorted(i for i in set(draws) if i < n)))
            chosen[block.name] = own[key]
        else:
            chosen[block.name] = (runner, population)
        if isinstance(block, ThresholdBlock):  # a condition's own draws fit its block's arm too
            for j, cond in enumerate(block.conditions):
                if cond.population is not None:
                    chosen[block.name][0].fits(cond.population, f"blocks.{block.name}.conditions[{j}].population")
        for where, label in _named_laws(block):
            if label not in runner.laws:
                raise ScenarioError(f"unknown law {label!r}; laws: {', '.join(runner.laws)}", path=str(path),
                                    key=f"blocks.{block.name}.{where}")
    if figure:  # the last check before any run: the blocks' own problems first
        check_figure(sf, path)
    tables: dict[str, list[dict]] = {}
    for block in sf.blocks:
        say(f"{name}: {block.name} ({block.kind})")
        block_runner, block_draws = chosen[block.name]
        if isinstance(block, BetweenBlock):
            tables[block.name] = _between(block_runner, block, block_draws)
        elif isinstance(block, ThresholdBlock):
            tables[block.name] = _threshold(block_runner, block, block_draws)
        elif isinstance(block, RateBlock):
            tables[block.name] = _rate(block_runner, block, block_draws)
        elif isinstance(block, ParetoBlock):
            tables[block.name] = _pareto(runner, block, population)
        elif isinstance(block, PointsBlock):
            tables[block.name] = _points(runner, block)
        elif isinstance(block, TuneBlock):
            tables[block.name] = _tune(runner, block)
        else:
            tables[block.name] = _match(runner, block)
    out = Path(out)
    files = []
    for block in sf.blocks:
        target = out / f"{name}_{block.name}.csv"
        with atomic_write(target, "w", newline="") as f:
            f.write(table_text(block.kind, tables[block.name]))
        files.append(target)
    target = out / f"{name}{VERSIONS_SUFFIX}"
    with atomic_write(target, "w") as f:
        f.write(json.dumps({"ppc_mujoco": __version__, **dependency_versions()}, indent=1) + "\n")
    files.append(target)
    runners = [runner, *(r for r, _ in own.values())]
    say(f"{name}: {sum(r.runs for r in runners)} runs, {sum(r.wall for r in runners):.0f} s in the engine")
    # the summary from the tables as written (rounded), so that --from DIR prints the same
    written = {block.name: [{k: parse_cell(v) for k, v in r.items()} for r in csv.DictReader(io.StringIO(
        table_text(block.kind, tables[block.name])))] for block in sf.blocks}
    result = StudyResult(name, tables, summarise(sf, written), files)
    if figure:
        result.files.append(draw_study(sf, runner, tables, Path(figure_dir or out) / f"{name}.png"))
    return result
