"""Sweeps: many variations of one scenario, run together, one row per run.

A sweep file (YAML, read and checked as ``spec.sweep.SweepFile``, where an example is) names
a base scenario, ``set`` (fixed overrides), ``vary`` (grids and draws), ``n``, ``seed``, ``batch``.
The keys of ``set`` and ``vary`` are dotted paths into the scenario file (``controller.k``, ``duration``,
``control_period``, ``timestep``, ``q0``, ``bounds.Delta``, ``trajectory.omega``, ``physics.kv``,
``model``...). A grid is a list of values; a scalar value for a key whose base value is
a list is applied to every component (``controller.k: [0.5, 1]`` means ``[0.5, 0.5]``,
then ``[1, 1]``). A draw is ``uniform(lo, hi)`` or ``normal(mean, std)`` with scalars
or lists. The runs are the product of the grids, ``n`` draws at each point, in that
order; run ``i`` is an ordinary scenario (``scenario_of(sweep, i)``), and its row equals
the figures of ``ppc-mujoco run`` on it, bit for bit.

``run_sweep`` cuts the runs into batches, has an executor run them (``apps.executors``: in
this process, or as Ray tasks on a cluster; either way each batch is one call of the batched
engine, ``simulation.engine.run_scenarios``, in ``run_batch``) and appends each finished batch's
rows to the rows file (``apps.sweep_files``: CSV, then Parquet, and the provenance a resume
checks). Rows do not depend on how runs are batched nor where: a resumed or a Ray sweep
ends with the rows of an uninterrupted local one, bit for bit, in run order.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import itertools
import math
import platform
import re
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Optional

import mujoco
import numpy as np
import yaml

from ..compile_cache import source_digest
from ..errors import PpcError, ScenarioError, WriteError
from ..maths.stats import wilson_interval
from ..reading import kind_of, read_text
from ..reals import MAX_COUNT
from ..simulation.engine import run_scenarios, simulate
from ..simulation.results import RunResult
from ..simulation.signals import Interruption, interruptions
from ..sinks.mcap import McapSink
from ..spec.scenario import Scenario, control_steps, parse_scenario
from ..spec.sweep import MAX_BATCH, Draw, parse_sweep_file
from ..spec.validation import parse_yaml, show
from ..spec.variants import set_key
from ..version import __version__
from .estimate import mean_steps
from .executors import Executor, ExecutorError, LocalExecutor
from .sweep_files import RowsJournal, SweepPaths, cell, read_journal, read_provenance, row_key, write_final

__all__ = ["Sweep", "SweepResult", "load_sweep", "scenario_of", "scenarios", "row_of", "aggregate", "format_aggregate",
           "run_sweep", "run_batch", "record_choice", "parse_record", "check_options", "resumable", "provenance",
           "input_digests", "versions", "ResumeError"]

@dataclass(frozen=True)
class Sweep:
    """A validated sweep file."""

    name: str
    description: str
    path: Path
    base_path: Path
    base: dict
    fixed: dict
    grid: dict  # key -> list of values
    draws: dict[str, Draw]
    n: int
    seed: int
    batch: int
    out_dir: str
    text: str = ""  # the sweep file as read
    base_text: str = ""  # the base scenario file as read
    run_steps: tuple[float, float] = (0.0, 0.0)  # mean control and physics steps of the runs checked (apps.estimate)

    @property
    def n_runs(self) -> int:
        return math.prod(len(v) for v in self.grid.values()) * self.n

    @property
    def varied(self) -> list[str]:
        return list(self.grid) + list(self.draws)


def _err(path, key, msg):
    return ScenarioError(msg, path=str(path), key=key)


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file: its keys, its draws, and every run's scenario (each an
    ordinary scenario of the base file with ``set`` and the run's ``vary`` values), so that a
    sweep that loads runs from its first run to its last. A problem is one ``ScenarioError``
    line naming the sweep file and the key (``set.duration``, ``vary.controller.k[1]``); a
    misspelt key is reported first."""
    path = Path(path)
    try:
        text = read_text(path)
    except FileNotFoundError:
        raise _err(path, None, "no such file") from None
    except IsADirectoryError:
        raise _err(path, None, "is a directory; expected a sweep YAML file") from None
    except OSError as exc:
        raise _err(path, None, f"cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise _err(path, None, f"cannot read: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    raw, vary = parse_sweep_file(parse_yaml(text, path=path), path=path)
    base_path = (path.parent / raw.base).resolve()
    try:
        base_text = read_text(base_path)
    except FileNotFoundError:
        raise _err(path, "base", f"cannot read the base scenario {base_path}: no such file") from None
    except OSError as exc:
        raise _err(path, "base", f"cannot read the base scenario {base_path}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise _err(path, "base", f"cannot read the base scenario {base_path}: not UTF-8 text ({exc.reason})") from None
    try:
        base = parse_yaml(base_text, path=base_path)
    except ScenarioError as exc:
        raise _err(path, "base", str(exc)) from None
    if not isinstance(base, dict):
        raise _err(path, "base", f"{base_path} is not a scenario mapping")
    sweep = Sweep(
        name=raw.name or path.stem, description=raw.description, path=path, base_path=base_path, base=base,
        fixed=raw.fixed, grid=vary.grid, draws=vary.draws, n=raw.n, seed=raw.seed, batch=raw.batch,
        out_dir=raw.output.dir, text=text, base_text=base_text,
    )
    if sweep.n_runs > MAX_COUNT:
        raise _err(path, "vary", f"{sweep.n_runs:.3g} runs (the grids' product times n): at most 2^53")
    return replace(sweep, run_steps=mean_steps(_check_runs(sweep)))


#: A sweep of at most this many runs has every run's scenario checked when it loads; a larger
#: one has its first ``CHECKED_RUNS`` and one run per grid value checked (the others are
#: checked as their batch is built: a problem there is the same one line, naming the run).
CHECKED_RUNS = 2_000


def _check_runs(sweep: Sweep) -> list[Scenario]:
    """The runs checked before a sweep starts (see ``CHECKED_RUNS``): each a valid scenario,
    its model file there (run 0 first: a misspelt key shows there; then ``n``, then the other
    runs). Returns their scenarios."""
    models: set[Path] = set()
    out: list[Scenario] = []

    def check(i: int, values: dict) -> None:
        scenario = _scenario(sweep, i, values)
        if scenario.model_path not in models:
            models.add(scenario.model_path)
            if not scenario.model_path.is_file():
                raise _run_error(sweep, i, values, [("model", f"no such model file {scenario.model_path}")])
        if i == 0 and sweep.n > 1 and not sweep.draws:
            raise _err(sweep.path, "n", "n > 1 repeats identical runs: vary something with uniform(...) or normal(...)")
        out.append(scenario)

    first: dict = {}
    for i, values in enumerate(itertools.islice(_parameters(sweep), CHECKED_RUNS)):
        check(i, values)
        first = first or values
    if sweep.n_runs > CHECKED_RUNS:  # every grid value once, the other grids at their first value
        keys, shape = list(sweep.grid), [len(v) for v in sweep.grid.values()]
        for g, key in enumerate(keys):
            for j in range(1, shape[g]):
                point = 0
                for h, size in enumerate(shape):
                    point = point * size + (j if h == g else 0)
                check(point * sweep.n, {**first, key: sweep.grid[key][j]})
    return out


def _parameters(sweep: Sweep) -> Iterator[dict]:
    """Each run's varied values, in run order."""
    rng = np.random.default_rng(sweep.seed)
    keys = list(sweep.grid)
    for point in itertools.product(*(sweep.grid[k] for k in keys)):
        for _ in range(sweep.n):
            values = dict(zip(keys, point))
            for key, draw in sweep.draws.items():
                values[key] = draw.sample(rng)
            yield values


def _grid_index(sweep: Sweep, i: int, key: str) -> int:
    """The position in ``vary.KEY``'s list of run ``i``'s value (the grids' product, the last
    grid fastest, ``n`` runs at each point)."""
    shape = tuple(len(v) for v in sweep.grid.values())
    return int(np.unravel_index(i // sweep.n, shape)[list(sweep.grid).index(key)])


def _owner(sweep: Sweep, key: str) -> Optional[tuple[str, str]]:
    """``("vary" | "set", KEY)``: the sweep key that put the scenario key ``key`` (or a key
    inside it, or around it) into the run; None: the base scenario's own."""
    for block, keys in (("vary", list(sweep.varied)), ("set", list(sweep.fixed))):
        for k in keys:
            if key == k or key.startswith((f"{k}.", f"{k}[")) or k.startswith(f"{key}."):
                return block, k
    return None


def _run_error(sweep: Sweep, i: int, values: dict, problems: list[tuple[Optional[str], str]]) -> ScenarioError:
    """One line for run ``i``'s scenario problems (a misspelt key first): the sweep file, the
    ``set.`` or ``vary.`` key (with the grid position, ``vary.controller.k[1]``), the run."""
    key, msg = sorted(problems, key=lambda p: not p[1].startswith("unknown key"))[0]
    key = key or ""
    base = sweep.base_path.name
    owner = _owner(sweep, key) if key else None
    if owner is None:
        run = f"run {i}, " if len(sweep.varied) else ""
        return _err(sweep.path, "base", f"{base}: {key + ': ' if key else ''}{msg} ({run}with this sweep's set and vary)")
    block, k = owner
    typo = msg.startswith("unknown key")
    around = not key.startswith(k)  # physic in physic.kv: the sweep's key is misspelt there
    inner = "" if around else key[len(k):]
    if around:
        msg = f"{key}: {msg}"
    if block == "set":
        return _err(sweep.path, f"set.{k}{inner}", msg if typo else f"{msg} (base {base})")
    if typo and not inner:
        return _err(sweep.path, f"vary.{k}", msg)
    if k in sweep.draws:
        return _err(sweep.path, f"vary.{k}", f"run {i} draws {show(values[k])}: {key}: {msg}")
    if inner.startswith("[") and not isinstance(values[k], list):  # a number given to every component
        inner = ""
    return _err(sweep.path, f"vary.{k}[{_grid_index(sweep, i, k)}]{inner}", f"{msg} (run {i}, base {base})")


def _scenario(sweep: Sweep, i: int, values: dict, *, with_text: bool = False) -> Scenario:
    doc = copy.deepcopy(sweep.base)
    for block, pairs in (("set", sweep.fixed.items()), ("vary", values.items())):
        for key, value in pairs:
            try:
                set_key(doc, key, value, broadcast=True)
            except ScenarioError as exc:
                raise _err(sweep.path, f"{block}.{key}", f"{exc.problems[0][1]} in the base scenario {sweep.base_path.name}") from None
    doc["name"] = f"{sweep.name}-{i:05d}"
    # The YAML text (for a recording's attachment) only where a recording is made.
    text = yaml.safe_dump(doc, sort_keys=False) if with_text else ""
    # Anchored at the base file, so that model paths resolve as they do there.
    anchor = sweep.base_path.parent / f"{doc['name']}.yaml"
    try:
        return parse_scenario(doc, path=anchor, text=text)
    except ScenarioError as exc:
        raise _run_error(sweep, i, values, exc.problems) from None


def scenarios(sweep: Sweep) -> Iterator[tuple[int, dict, Scenario]]:
    """``(index, varied values, scenario)`` for every run, in order."""
    for i, values in enumerate(_parameters(sweep)):
        yield i, values, _scenario(sweep, i, values)


def scenario_of(sweep: Sweep, index: int) -> Scenario:
    """Run ``index`` of ``sweep`` as a scenario of its own."""
    for i, values in enumerate(_parameters(sweep)):
        if i == index:
            return _scenario(sweep, i, values, with_text=True)
    raise IndexError(f"{sweep.name} has {sweep.n_runs} runs, no run {index}")


# -- rows -------------------------------------------------------------------------------

def _flat(key: str, value) -> dict:
    if isinstance(value, list):
        return {f"{key}[{j}]": v for j, v in enumerate(value)}
    return {key: value}


def row_of(index: int, values: dict, result: RunResult) -> dict:
    """One run's row: its parameters and figures (ratios to the active bound, times [s],
    lengths [m]), all judged on the true error."""
    m = result.metrics
    row: dict[str, Any] = {"run": index}
    for key, value in values.items():
        row.update(_flat(key, value))
    held = bool(np.all(m.held))
    row.update(status=result.status, reason=result.reason, steps=m.steps)
    for i, r in enumerate(m.max_ratio):
        row[f"max_ratio_e{i + 1}"] = float(r)
    row["max_ratio"] = float(m.max_ratio.max())
    row["bound_held"] = held
    row["first_crossing"] = "" if held else float(np.nanmin(m.first_crossing))
    for j, name in enumerate(result.setup.param_names):
        row[f"phi_err_{name}"] = float(m.phi_final[j] - result.setup.phi_true[j])
    for i, v in enumerate(m.rms_e):
        row[f"rms_e{i + 1}"] = float(v)
    for j, v in enumerate(m.u_peak):
        row[f"peak_u{j + 1}"] = float(v)
    return row


# -- aggregate --------------------------------------------------------------------------

def aggregate(rows: list[dict]) -> dict:
    n = len(rows)
    broke = sum(1 for r in rows if not r["bound_held"])
    ratios = np.array([r["max_ratio"] for r in rows]) if rows else np.zeros(0)
    q = np.quantile(ratios, [0.05, 0.5, 0.95]) if n else [math.nan] * 3
    return {
        "runs": n, "violations": broke, "rate": broke / n if n else math.nan, "ci": wilson_interval(broke, n),
        "stopped": sum(1 for r in rows if r["status"] != "completed"),
        "q05": q[0], "q50": q[1], "q95": q[2], "max": float(ratios.max()) if n else math.nan,
        "worst": int(rows[int(np.argmax(ratios))]["run"]) if n else None,
    }


def format_aggregate(sweep: Sweep, agg: dict, rows: list[dict]) -> str:
    lo, hi = agg["ci"]
    lines = [
        f"{sweep.name}: {agg['runs']} of {sweep.n_runs} runs finished, {agg['stopped']} stopped early",
        "",
        f"  bound left (any axis): {agg['violations']} / {agg['runs']} = {agg['rate']:.3f}   95 % Wilson CI [{lo:.3f}, {hi:.3f}]",
        f"  peak max|e_i|/Delta_i: 5 % {agg['q05']:.3f}   median {agg['q50']:.3f}   95 % {agg['q95']:.3f}   "
        f"max {agg['max']:.3f} (run {agg['worst']})",
    ]
    if sweep.grid and rows:
        keys = [k for k in rows[0] if any(k == g or k.startswith(g + "[") for g in sweep.grid)]
        lines += ["", "  " + "".join(f"{k:>22}" for k in keys) + f"{'runs':>6}{'left':>6}{'rate':>7}{'median ratio':>14}{'max ratio':>11}"]
        groups: dict = {}
        for r in rows:
            groups.setdefault(tuple(r[k] for k in keys), []).append(r)
        for key, rs in groups.items():
            left = sum(1 for r in rs if not r["bound_held"])
            ratios = [r["max_ratio"] for r in rs]
            lines.append(
                "  " + "".join(f"{v!s:>22}" for v in key)
                + f"{len(rs):>6}{left:>6}{left / len(rs):>7.2f}{float(np.median(ratios)):>14.3f}{max(ratios):>11.3f}"
            )
    return "\n".join(lines)


# -- provenance: what made the rows --------------------------------------------------------

@functools.lru_cache(maxsize=1)
def versions() -> dict[str, str]:
    """What decides a row's bits besides the sweep's files: this package's version and the
    digest of its compiled sources (with numba's version), MuJoCo's and NumPy's versions."""
    return {"ppc_mujoco": __version__, "compiled_sources": source_digest(), "mujoco": mujoco.__version__,
            "numpy": np.__version__}


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def input_digests(sweep: Sweep) -> dict[str, str]:
    """sha256 of the files the runs are made from, by role: the sweep file, its base
    scenario, the model (``model[k]`` for each value of a grid over ``model``)."""
    def model_bytes(path: Path) -> bytes:
        try:
            return path.read_bytes()
        except OSError:
            return b"<unreadable>"

    out = {"sweep file": _sha256(sweep.text.encode()), "base scenario": _sha256(sweep.base_text.encode()),
           "model": _sha256(model_bytes(scenario_of(sweep, 0).model_path))}
    for k, value in enumerate(sweep.grid.get("model", [])):
        m = Path(str(value)).expanduser()
        out[f"model[{k}]"] = _sha256(model_bytes(m if m.is_absolute() else (sweep.base_path.parent / m).resolve()))
    return out


def provenance(sweep: Sweep) -> dict[str, Any]:
    """What the rows file's provenance and the Parquet file's metadata hold: the sweep (path,
    name, runs, text, base scenario's text), the digests of its files (``sha256``, and one
    over them all, ``sweep_sha256``) and ``versions()``."""
    digests = input_digests(sweep)
    return {"sweep": str(sweep.path.resolve()), "name": sweep.name, "runs": sweep.n_runs,
            "sweep_sha256": _sha256("\n".join(f"{k} {v}" for k, v in digests.items()).encode()), "sha256": digests,
            **versions(), "sweep_file": sweep.text, "base_scenario": sweep.base_text}


def _describe(v: dict[str, Any]) -> str:
    return (f"ppc-mujoco {v.get('ppc_mujoco')} (compiled sources {v.get('compiled_sources')}), MuJoCo {v.get('mujoco')}, "
            f"NumPy {v.get('numpy')}")


# -- one batch: the task an executor runs ----------------------------------------------------

def run_batch(shared: tuple[Sweep, dict[str, str]], runs: list[tuple[int, dict]], *, threads: int = 0,
              progress: Optional[Callable[[float], None]] = None, interruption: Optional[Interruption] = None
              ) -> list[dict]:
    """The rows of ``runs`` (``(index, varied values)``) of the sweep ``shared[0]``, in run
    order: one call of the batched engine (``run_scenarios``) on ``threads`` threads.
    ``progress(runs)``: the runs done so far (a float: control steps done over the batch's).
    Runs a signal ended (``interruption``) have no row. ``shared[1]``: ``versions()`` where
    the sweep was started; a process unlike it refuses (its rows could differ)."""
    sweep, expected = shared
    here = versions()
    if here != expected:
        raise ExecutorError(f"worker {platform.node()} runs {_describe(here)}, the sweep's driver {_describe(expected)}: "
                            "every node needs the same (pip install the same ppc-mujoco and MuJoCo)")
    batch = [_scenario(sweep, i, values) for i, values in runs]
    # control steps of the batch, when every run's timing is in the file (else it comes from the
    # model, known only once the engine has prepared the run: progress at the batch's end)
    total = sum(control_steps(s.duration, s.control_period) for s in batch if s.control_period is not None) \
        if all(s.timestep is not None for s in batch) else 0
    advanced = 0

    def steps(k: int) -> None:
        nonlocal advanced
        advanced += k
        if progress is not None and total:
            progress(len(runs) * advanced / total)

    try:
        rows = [row_of(runs[j][0], runs[j][1], result)
                for j, result in run_scenarios(batch, threads=threads, batch=len(batch), progress=steps, interruption=interruption)
                if result.status != "interrupted"]
    except ScenarioError as exc:  # found as the engine prepares a run (the model, the start): named in the sweep file
        for (i, values), s in zip(runs, batch):
            if exc.path == str(s.source_path):
                raise _run_error(sweep, i, values, exc.problems) from None
        raise
    if progress is not None and not total:
        progress(len(rows))
    rows.sort(key=lambda r: r["run"])
    return rows


# -- resuming ------------------------------------------------------------------------------------

class ResumeError(PpcError):
    """A resume refused: the rows were made by another sweep, or by other versions."""


def _figure(column: str, text: str) -> Any:
    """A figure's value from its CSV cell (the inverse of ``sweep_files.cell`` on ``row_of``'s
    figures)."""
    if column in ("status", "reason"):
        return text
    if column in ("run", "steps"):
        return int(text)
    if column == "bound_held":
        return {"True": True, "False": False}[text]
    if column == "first_crossing" and text == "":
        return ""
    return float(text)


def _resume(sweep: Sweep, paths: SweepPaths, prov: dict[str, Any]) -> Optional[tuple[dict[int, dict], RowsJournal, bool]]:
    """The rows an interrupted run of ``sweep`` left in ``paths`` (by run), its rows file
    open to append the rest, and whether the file's rows are in run order; None if it left
    nothing (no rows file, no provenance). Rows made
    by another sweep file (or base scenario, or model) or by other ``versions()`` are refused
    with ``ResumeError``; a torn last line is dropped."""
    old = read_provenance(paths)
    where = paths.csv
    if old is None:
        if paths.csv.exists() and paths.csv.stat().st_size:
            raise ResumeError(f"{where}: no {paths.provenance.name} beside it, so nothing says which sweep made these rows: "
                              "run the sweep afresh (without --resume)")
        return None
    then, now = old.get("sha256") or {}, prov["sha256"]
    changed = [k for k in {**then, **now} if then.get(k) != now.get(k)]
    if changed:
        raise ResumeError(f"{where}: made from other files than {sweep.path} names now ({', '.join(changed)} changed since: "
                          f"sha256 {str(old.get('sweep_sha256'))[:12]}… then, {prov['sweep_sha256'][:12]}… now); "
                          "resume with the files the rows were made from, or run the sweep afresh without --resume")
    then_v = {k: old.get(k) for k in versions()}
    if then_v != versions():
        raise ResumeError(f"{where}: rows made with {_describe(then_v)}; this is {_describe(versions())}: "
                          "resuming would mix rows of two versions (run the sweep afresh without --resume)")
    signing = row_key(old)
    columns, cells, complete = read_journal(paths, signing)
    if cells and (not columns or columns[0] != "run"):
        raise ResumeError(f"{where}: the header does not start with 'run': not rows a sweep wrote")
    by_run: dict[int, list[str]] = {}
    for line in cells:
        try:
            i = int(line[0])
        except ValueError:
            raise ResumeError(f"{where}: run {line[0]!r} is not a run number") from None
        if i in by_run or not 0 <= i < sweep.n_runs:
            raise ResumeError(f"{where}: run {i} " + ("appears twice" if i in by_run else f"is not one of the sweep's {sweep.n_runs}"))
        by_run[i] = line
    done: dict[int, dict] = {}
    if by_run:
        last = max(by_run)
        for i, values in enumerate(_parameters(sweep)):
            if i in by_run:
                params = {"run": i}
                for key, value in values.items():
                    params.update(_flat(key, value))
                row, line = {}, by_run[i]
                for c, text in zip(columns, line):
                    try:
                        row[c] = params[c] if c in params else _figure(c, text)
                    except (KeyError, ValueError):
                        raise ResumeError(f"{where}: run {i}, column {c}: {text!r:.40} is not a value of that column: "
                                          "not rows this sweep wrote (run the sweep afresh without --resume)") from None
                    if cell(row[c]) != text:
                        raise ResumeError(f"{where}: run {i}, column {c}: {text!r} where this sweep gives {cell(row[c])!r}")
                if set(params) - set(row):
                    raise ResumeError(f"{where}: columns {sorted(set(params) - set(row))} of the sweep are missing")
                done[i] = row
            if i >= last:
                break
    return done, RowsJournal.reopen(paths, columns, complete, signing), list(by_run) == sorted(by_run)


# -- running a sweep -------------------------------------------------------------------------

class _Tally:
    """Runs done, for one progress bar: the finished batches' runs plus what the batches in
    flight report; ``progress(n)`` is given whole-run increments."""

    def __init__(self, progress: Optional[Callable[[int], None]], done: int):
        self.progress = progress
        self.done = done
        self.shown = done
        self.partial: dict[Any, float] = {}

    def report(self, key: Any, runs: float) -> None:
        self.partial[key] = runs
        self._show()

    def finish(self, key: Any, runs: int) -> None:
        self.partial.pop(key, None)
        self.done += runs
        self._show()

    def _show(self) -> None:
        n = int(self.done + sum(self.partial.values()))
        if n > self.shown and self.progress is not None:
            self.progress(n - self.shown)
            self.shown = n


def _batches(sweep: Sweep, done: Iterable[int], size: int) -> Iterator[list[tuple[int, dict]]]:
    """The runs not ``done``, ``(index, values)`` in run order, ``size`` at a time."""
    skip = set(done)
    chunk: list[tuple[int, dict]] = []
    for i, values in enumerate(_parameters(sweep)):
        if i in skip:
            continue
        chunk.append((i, values))
        if len(chunk) == size:
            yield chunk
            chunk = []
    if chunk:
        yield chunk
# -- running a sweep -------------------------------------------------------------------------

@dataclass
class SweepResult:
    """Rows of the finished runs (in run order; those a resume took from the rows file
    included), their aggregate, the wall time of the runs (``startup``: of connecting the
    executor, a Ray cluster's start-up), whether a signal ended the sweep (``signum``), the
    rows taken from the file (``resumed``), the files written, and the recordings made
    (``--record``)."""

    rows: list[dict]
    aggregate: dict
    wall: float
    rows_path: Path
    interrupted: bool = False
    signum: Optional[int] = None
    recorded: list[Path] = field(default_factory=list)
    resumed: int = 0
    startup: float = 0.0
    parquet_path: Optional[Path] = None

    @property
    def computed(self) -> int:
        """Rows computed by this call (not taken from the file)."""
        return len(self.rows) - self.resumed


_RECORD = re.compile(r"worst(?::([0-9]+))?|[0-9]+(?:,[0-9]+)*")


def parse_record(text: str, n_runs: int) -> tuple[int, list[int]]:
    """``--record``: ``worst`` (``(1, [])``), ``worst:K`` (``(K, [])``) or run numbers
    ``I,J,...`` (``(0, [I, J, ...])``) of a sweep of ``n_runs`` runs; anything else, ``K < 1``,
    ``K`` or a run number beyond the sweep's runs raises ``PpcError`` (one line)."""
    m = _RECORD.fullmatch(text.replace(" ", ""))
    if m is None:
        raise PpcError(f"--record: expected worst, worst:K (K >= 1) or run numbers like 0,5, got {text!r}")
    if text.startswith("worst"):
        k = int(m.group(1)) if m.group(1) is not None else 1
        if not 1 <= k <= n_runs:
            raise PpcError(f"--record {text}: K must be 1 to {n_runs} (the sweep's runs), got {k}")
        return k, []
    runs = list(dict.fromkeys(int(v) for v in text.replace(" ", "").split(",")))
    beyond = [i for i in runs if i >= n_runs]
    if beyond:
        raise PpcError(f"--record {text}: the sweep has {n_runs} runs (0 to {n_runs - 1}), no run {beyond[0]}")
    return 0, runs


def record_choice(text: str, rows: list[dict]) -> list[int]:
    """``worst``, ``worst:K`` or ``I,J,...`` (``parse_record``): run indices whose full MCAP to record."""
    worst, runs = parse_record(text, max((int(r["run"]) + 1 for r in rows), default=0))
    if worst:
        return [int(r["run"]) for r in sorted(rows, key=lambda r: -r["max_ratio"])[:worst]]
    return runs


def check_options(sweep: Sweep, *, batch: Optional[int] = None, threads: int = 0, record: Optional[str] = None) -> None:
    """``run_sweep``'s options, before anything runs: ``batch >= 1``, ``threads >= 0`` (0: one
    per CPU), ``record`` (``parse_record``); ``PpcError`` naming the option otherwise."""
    if batch is not None and (not isinstance(batch, int) or isinstance(batch, bool) or not 1 <= batch <= MAX_BATCH):
        raise PpcError(f"--batch: expected a whole number from 1 to {MAX_BATCH:,} (runs in flight at once), got {batch!r:.30}")
    if not isinstance(threads, int) or isinstance(threads, bool) or threads < 0:
        raise PpcError(f"--threads: expected a whole number >= 1, or 0 for one per CPU, got {threads!r}")
    if record is not None:
        parse_record(record, sweep.n_runs)


def resumable(rows_path: str | Path) -> SweepPaths:
    """The files of the rows ``--resume`` names: an existing rows CSV a sweep wrote (its
    ``<stem>.sweep.json`` beside it); a folder, a missing file or rows without their
    provenance raise ``ResumeError`` (one line)."""
    p = Path(rows_path)
    if p.is_dir() or str(rows_path).endswith("/"):
        found = sorted(f.name for f in p.glob("*.csv") if SweepPaths.of(f).provenance.is_file()) if p.is_dir() else []
        raise ResumeError(f"--resume {rows_path}: " + ("a folder" if p.is_dir() else "names a folder (no such folder either)")
                          + "; --resume takes the rows CSV an earlier run of the sweep wrote"
                          + (f" ({', '.join(found)} there)" if found else ""))
    paths = SweepPaths.of(p)
    if not p.is_file():
        what = f"it is {kind_of(p.stat().st_mode)}, not a file" if p.exists() else "no such file"
        raise ResumeError(f"--resume {rows_path}: {what}; --resume takes the rows CSV an earlier run of the sweep "
                          "wrote (without --resume the sweep starts afresh)")
    if not paths.provenance.is_file():
        raise ResumeError(f"--resume {rows_path}: no {paths.provenance.name} beside it, so nothing says which sweep made "
                          "these rows: not a sweep's rows file, or run the sweep afresh (without --resume)")
    return paths


def run_sweep(sweep: Sweep, *, rows_path: Path, out: Path, executor: Optional[Executor] = None, threads: int = 0,
              batch: Optional[int] = None, record: Optional[str] = None, progress: Optional[Callable[[int], None]] = None,
              resume: bool = False) -> SweepResult:
    """Run every run of ``sweep`` (with ``resume``: every run the rows file lacks) in batches
    of ``batch`` runs (default the sweep's), on ``executor`` (default ``LocalExecutor`` on
    ``threads`` threads); append each finished batch's rows to ``rows_path`` (CSV, flushed:
    a killed sweep keeps them); when every run has its row, rewrite the CSV in run order if
    it is not, and write the Parquet file beside it (``apps.sweep_files``). Then record the
    runs ``record`` names (each re-run alone into ``out``, hence the very run of the sweep).

    ``progress(runs)`` is called with whole-run increments of the runs done. SIGINT or
    SIGTERM ends the sweep after the block it arrives in (locally; on Ray the batches in
    flight are cancelled): the finished rows stay in the CSV, and ``resume=True`` computes
    the rest. A resume refuses (``ResumeError``) rows made from other sweep, scenario or
    model files, or by other versions."""
    check_options(sweep, batch=batch, threads=threads, record=record)
    paths = resumable(rows_path) if resume else SweepPaths.of(rows_path)
    prov = provenance(sweep)
    found = _resume(sweep, paths, prov) if resume else None
    done, journal, in_order = found if found is not None else ({}, RowsJournal.start(paths, prov), True)
    resumed = len(done)
    last = max(done, default=-1)
    executor = executor if executor is not None else LocalExecutor(threads=threads)
    tally = _Tally(progress, resumed)
    flag = Interruption()
    startup = 0.0
    t0 = time.perf_counter()
    wall0 = t0
    try:
        with executor:
            startup = time.perf_counter() - t0
            wall0 = time.perf_counter()
            size = executor.batch_size(batch or sweep.batch, sweep.n_runs - resumed)
            sizes: dict[int, int] = {}

            def payloads() -> Iterator[tuple[int, list[tuple[int, dict]]]]:
                for key, runs in enumerate(_batches(sweep, done, size)):
                    sizes[key] = len(runs)
                    yield key, runs

            with interruptions() as flag:  # a signal ends the sweep after the block it arrives in, rows kept
                batches = executor.run(run_batch, (sweep, versions()), payloads(), on_progress=tally.report,
                                       interruption=flag)
                try:
                    for key, rows in batches:
                        try:
                            journal.append(rows)
                        except WriteError as exc:  # the rows written before stay, whole: a resume continues
                            raise exc.noted(f"ppc-mujoco sweep {sweep.path} --resume {paths.csv} computes the rest") from None
                        if rows:
                            in_order = in_order and rows[0]["run"] > last
                            last = max(last, rows[-1]["run"])
                        done.update((r["run"], r) for r in rows)
                        tally.finish(key, sizes.pop(key))
                finally:
                    batches.close()
    except PpcError as exc:
        if found is None and journal.columns is None and not isinstance(exc, WriteError):
            journal.discard()  # refused before its first row (a model that does not compile, ...): no files left
        raise
    finally:
        journal.close()
    wall = time.perf_counter() - wall0
    interrupted, signum = bool(flag), flag.signum
    rows = [done[i] for i in sorted(done)]
    res = SweepResult(rows, aggregate(rows), wall, paths.csv, interrupted, signum, resumed=resumed, startup=startup)
    if not interrupted:
        if len(rows) != sweep.n_runs:  # every batch returned and no signal: every run has its row
            raise PpcError(f"{paths.csv}: {sweep.n_runs - len(rows)} runs have no row although no signal came (a bug)")
        try:
            write_final(paths, rows, prov, rewrite_csv=not in_order)
        except WriteError as exc:  # every row is in the CSV, whole: a resume writes the rest
            raise exc.noted(f"every row is kept in {paths.csv}; ppc-mujoco sweep {sweep.path} --resume {paths.csv} "
                            "writes the rest") from None
        res.parquet_path = paths.parquet
    if record and rows and not interrupted:
        for i in record_choice(record, rows):
            s = scenario_of(sweep, i)
            path = out / f"{s.name}.mcap"
            simulate(s, sinks=[McapSink(path)], keep_log=False)
            res.recorded.append(path)
    return res
