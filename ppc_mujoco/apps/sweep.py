"""Sweeps: many variations of one scenario, run together, one row per run.

A sweep file (YAML) names a base scenario and what varies::

    name: paper_phi_hat0_mc
    base: paper.yaml            # a scenario file, relative to this one
    seed: 1                     # for the random draws
    n: 1000                     # draws per grid point (default 1)
    set:                        # fixed overrides of the base scenario (optional)
      duration: 20.0
    vary:
      controller.k: [0.5, 1, 2]                                  # a grid
      controller.phi_hat0: uniform([0.1, 0.1], [1.0, 1.0])        # a random draw
    batch: 1000                 # runs in flight at once (memory is proportional)

Keys are dotted paths into the scenario file (``controller.k``, ``duration``,
``control_period``, ``timestep``, ``q0``, ``bounds.Delta``, ``trajectory.omega``, ``physics.kv``,
``model``...). A grid is a list of values; a scalar value for a key whose base value is
a list is applied to every component (``controller.k: [0.5, 1]`` means ``[0.5, 0.5]``,
then ``[1, 1]``). A draw is ``uniform(lo, hi)`` or ``normal(mean, std)`` with scalars
or lists. The runs are the product of the grids, ``n`` draws at each point, in that
order; run ``i`` is an ordinary scenario (``scenario_of(sweep, i)``), and its row equals
the figures of ``ppc-mujoco run`` on it, bit for bit.
"""

from __future__ import annotations

import copy
import csv
import io
import itertools
import math
import re
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np
import yaml

from ..errors import ScenarioError, WriteError
from ..maths.stats import wilson_interval
from ..run.engine import run_scenarios, simulate
from ..run.results import RunResult
from ..run.signals import interruptions
from ..sinks.files import RowFile
from ..sinks.mcap import McapSink
from ..spec.scenario import Scenario, parse_scenario

__all__ = ["Sweep", "SweepResult", "load_sweep", "scenario_of", "scenarios", "row_of", "aggregate", "format_aggregate",
           "run_sweep", "record_choice"]

SWEEP_KEYS = ("name", "description", "base", "seed", "n", "set", "vary", "batch", "output")
_DRAW = re.compile(r"^\s*(uniform|normal)\s*\((.*)\)\s*$")


@dataclass(frozen=True)
class Draw:
    """A random value per run: ``kind`` is ``uniform`` (lo, hi) or ``normal`` (mean, std)."""

    kind: str
    a: Any
    b: Any

    def sample(self, rng: np.random.Generator):
        a, b = np.asarray(self.a, float), np.asarray(self.b, float)
        v = rng.uniform(a, b) if self.kind == "uniform" else rng.normal(a, b)
        return v.tolist()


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
    draws: dict  # key -> Draw
    n: int
    seed: int
    batch: int
    out_dir: str

    @property
    def n_runs(self) -> int:
        return math.prod(len(v) for v in self.grid.values()) * self.n

    @property
    def varied(self) -> list[str]:
        return list(self.grid) + list(self.draws)


def _err(path, key, msg):
    return ScenarioError(msg, path=str(path), key=key)


def _assign(doc: dict, key: str, value) -> None:
    parts = key.split(".")
    node = doc
    for part in parts[:-1]:
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise ValueError(f"{part} is not a mapping")
    base = node.get(parts[-1])
    if isinstance(base, list) and not isinstance(value, list):
        value = [value] * len(base)
    node[parts[-1]] = value


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file; its base scenario is validated too."""
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise _err(path, None, "no such file") from None
    except yaml.YAMLError as exc:
        raise _err(path, None, f"YAML error: {' '.join(str(exc).split())}") from None
    if not isinstance(doc, dict):
        raise _err(path, None, "a sweep must be a mapping of keys")
    for key in doc:
        if key not in SWEEP_KEYS:
            raise _err(path, key, f"unknown key (valid: {', '.join(SWEEP_KEYS)})")
    if "base" not in doc:
        raise _err(path, "base", "missing: the scenario file this sweep varies")
    base_path = (path.parent / str(doc["base"])).resolve()
    try:
        base_text = base_path.read_text()
    except OSError:
        raise _err(path, "base", f"cannot read the base scenario {base_path}") from None
    base = yaml.safe_load(base_text)
    if not isinstance(base, dict):
        raise _err(path, "base", f"{base_path} is not a scenario mapping")
    fixed = doc.get("set") or {}
    vary = doc.get("vary") or {}
    for key, block in (("set", fixed), ("vary", vary)):
        if not isinstance(block, dict):
            raise _err(path, key, "must be a mapping of dotted scenario keys")
    grid, draws = {}, {}
    for key, value in vary.items():
        where = f"vary.{key}"
        if isinstance(value, str):
            m = _DRAW.match(value)
            if not m:
                raise _err(path, where, f"a draw is uniform(lo, hi) or normal(mean, std), got {value!r}")
            try:
                args = yaml.safe_load(f"[{m.group(2)}]")
            except yaml.YAMLError:
                args = None
            if not isinstance(args, list) or len(args) != 2:
                raise _err(path, where, f"{m.group(1)} takes two arguments, got {m.group(2)!r}")
            try:
                np.broadcast_shapes(np.shape(np.asarray(args[0], float)), np.shape(np.asarray(args[1], float)))
            except (ValueError, TypeError):
                raise _err(path, where, f"{m.group(1)} needs numbers or lists of numbers of one length") from None
            draws[key] = Draw(m.group(1), args[0], args[1])
        elif isinstance(value, list) and value:
            grid[key] = value
        else:
            raise _err(path, where, "a grid is a non-empty list of values, a draw uniform(...) or normal(...)")
    n = doc.get("n", 1)
    if not isinstance(n, int) or n < 1:
        raise _err(path, "n", f"must be a positive integer, got {n!r}")
    if n > 1 and not draws:
        raise _err(path, "n", "n > 1 repeats identical runs: vary something with uniform(...) or normal(...)")
    seed = doc.get("seed", 0)
    if not isinstance(seed, int):
        raise _err(path, "seed", f"must be an integer, got {seed!r}")
    batch = doc.get("batch", 1000)
    if not isinstance(batch, int) or batch < 1:
        raise _err(path, "batch", f"must be a positive integer, got {batch!r}")
    output = doc.get("output") or {}
    if not isinstance(output, dict) or set(output) - {"dir"}:
        raise _err(path, "output", "only output.dir is allowed")
    sweep = Sweep(
        name=str(doc.get("name") or path.stem), description=str(doc.get("description", "")), path=path,
        base_path=base_path, base=base, fixed=fixed, grid=grid, draws=draws, n=n, seed=seed, batch=batch,
        out_dir=str(output.get("dir", "recordings")),
    )
    scenario_of(sweep, 0)  # the first run must be a valid scenario
    return sweep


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


def _scenario(sweep: Sweep, i: int, values: dict, *, with_text: bool = False) -> Scenario:
    doc = copy.deepcopy(sweep.base)
    where = "set"
    try:
        for key, value in sweep.fixed.items():
            _assign(doc, key, value)
        where = "vary"
        for key, value in values.items():
            _assign(doc, key, value)
    except ValueError as exc:
        raise _err(sweep.path, where, str(exc)) from None
    doc["name"] = f"{sweep.name}-{i:05d}"
    # The YAML text (for a recording's attachment) only where a recording is made.
    text = yaml.safe_dump(doc, sort_keys=False) if with_text else ""
    # Anchored at the base file, so that model paths resolve as they do there.
    anchor = sweep.base_path.parent / f"{doc['name']}.yaml"
    try:
        return parse_scenario(doc, path=anchor, text=text)
    except ScenarioError as exc:
        msg = str(exc).removeprefix(f"{anchor}: ").removeprefix(f"{exc.key}: " if exc.key else "")
        raise ScenarioError(f"run {i} (base {sweep.base_path.name}): {msg}", path=str(sweep.path), key=exc.key) from None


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


class RowWriter:
    """CSV, one row per finished run, each written to the file as it comes (an interrupt keeps
    them), under a temporary name until ``close`` moves it onto ``path`` (``sinks.files.RowFile``:
    a refused write leaves whole rows only, kept and named in the ``WriteError``)."""

    def __init__(self, path: Path):
        self.path = path
        self._file = RowFile(path, what="rows")
        self._text = io.StringIO()
        self._writer: Optional[csv.DictWriter] = None

    def write(self, rows: list[dict]) -> None:
        for row in rows:
            if self._writer is None:
                self._writer = csv.DictWriter(self._text, fieldnames=list(row))
                self._writer.writeheader()
            self._writer.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in row.items()})
        self._file.write(self._text.getvalue())
        self._text.seek(0)
        self._text.truncate()

    def close(self) -> None:
        """Move the rows written onto ``path``."""
        self._file.commit()

    def abort(self) -> None:
        """Leave ``path`` as it was (the rows written stay in the temporary file, if any were)."""
        self._file.close()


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


# -- running a sweep -------------------------------------------------------------------------

@dataclass
class SweepResult:
    """Rows of the finished runs (in run order), their aggregate, the wall time, whether a
    signal ended the sweep (``signum``), and the recordings made (``--record``)."""

    rows: list[dict]
    aggregate: dict
    wall: float
    rows_path: Path
    interrupted: bool = False
    signum: Optional[int] = None
    recorded: list[Path] = field(default_factory=list)


def record_choice(text: str, rows: list[dict]) -> list[int]:
    """``worst``, ``worst:K`` or ``I,J,...``: run indices whose full MCAP to record."""
    if text.startswith("worst"):
        k = int(text.split(":", 1)[1]) if ":" in text else 1
        return [int(r["run"]) for r in sorted(rows, key=lambda r: -r["max_ratio"])[:k]]
    return [int(v) for v in text.split(",") if v.strip()]


def run_sweep(sweep: Sweep, *, rows_path: Path, out: Path, threads: int = 0, batch: Optional[int] = None,
              record: Optional[str] = None, progress=None) -> SweepResult:
    """Run every run of ``sweep`` on the batched engine; write one CSV row per finished run
    to ``rows_path`` as batches finish (an interrupted sweep keeps them); then record the
    runs ``record`` names (each re-run alone into ``out``, hence the very run of the sweep).
    ``progress(steps)`` is called with the control steps advanced."""
    values: dict[int, dict] = {}

    def each() -> Iterator[Scenario]:
        for i, vals, scenario in scenarios(sweep):
            values[i] = vals
            yield scenario

    writer = RowWriter(rows_path)
    rows: list[dict] = []
    wall0 = time.perf_counter()
    try:
        with interruptions() as flag:  # a signal ends the sweep after the block it arrives in, rows kept
            for i, result in run_scenarios(each(), threads=threads, batch=batch or sweep.batch, progress=progress,
                                           interruption=flag):
                if result.status == "interrupted":
                    continue
                row = row_of(i, values.pop(i), result)
                writer.write([row])
                rows.append(row)
    except WriteError:  # the rows written are kept where the error says; rows_path is left as it was
        writer.abort()
        raise
    except BaseException:  # the rows of the runs that finished are kept, as on an interrupt
        writer.close()
        raise
    writer.close()
    interrupted, signum = bool(flag), flag.signum
    rows.sort(key=lambda r: r["run"])
    res = SweepResult(rows, aggregate(rows), time.perf_counter() - wall0, rows_path, interrupted, signum)
    if record and rows and not interrupted:
        for i in record_choice(record, rows):
            s = scenario_of(sweep, i)
            path = out / f"{s.name}.mcap"
            simulate(s, sinks=[McapSink(path)], keep_log=False)
            res.recorded.append(path)
    return res
