"""Sweep files: the YAML of ``ppc-mujoco sweep`` validated like a scenario file (unknown keys
are errors, every problem one ``ScenarioError`` line naming the file and the key:
``set.duration``, ``vary.controller.k``, ``n``). What a sweep does with them (its runs, their
scenarios, the rows) is ``apps.sweep``; the rows journal is ``apps.sweep_files``.

A sweep file names a base scenario and what varies::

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
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Optional

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, Strict, ValidationError, field_validator

from ..errors import ScenarioError
from ..reals import MAX_COUNT
from .file_kind import refuse_other_kind
from .validation import NAME_PATTERN, Problem, problems_from, show, string_key_problems

__all__ = ["Draw", "SweepFile", "SweepOutput", "Vary", "parse_draw", "parse_sweep_file", "MAX_BATCH"]

#: The most runs in flight at once (a batch's arrays are allocated whole).
MAX_BATCH = 100_000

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
        return np.asarray(v).tolist()  # a 0-d draw (uniform(5, 20)) is a float


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def parse_draw(text: str) -> Draw:
    """``uniform(lo, hi)`` or ``normal(mean, std)`` checked: numbers or lists of numbers
    (finite), lists of one length, ``lo <= hi`` and ``std >= 0`` component by component.
    Raises ``ValueError`` saying what is wrong."""
    m = _DRAW.match(text)
    if not m:
        raise ValueError(f"a draw is uniform(lo, hi) or normal(mean, std), got {text!r}")
    kind = m.group(1)
    names = ("lo", "hi") if kind == "uniform" else ("mean", "std")
    signature = f"{kind}({', '.join(names)})"
    try:
        args = yaml.safe_load(f"[{m.group(2)}]")
    except yaml.YAMLError:
        args = None
    if not isinstance(args, list) or len(args) != 2:
        raise ValueError(f"{signature} takes two arguments, got {m.group(2)!r}")
    for name, arg in zip(names, args):
        if not (_is_number(arg) or (isinstance(arg, list) and arg and all(_is_number(v) for v in arg))):
            raise ValueError(f"{signature}: {name} must be a number or a list of numbers, got {show(arg)}")
        if not np.all(np.isfinite(np.asarray(arg, float))):
            raise ValueError(f"{signature}: {name} must be finite, got {show(arg)}")
    a, b = args
    if isinstance(a, list) and isinstance(b, list) and len(a) != len(b):
        raise ValueError(f"{signature}: {names[0]} has {len(a)} values, {names[1]} {len(b)} "
                         "(give lists of one length, or a number for every component)")
    lo, hi = np.broadcast_arrays(np.asarray(a, float), np.asarray(b, float))
    for j in np.ndindex(lo.shape):
        at = f"[{j[0]}]" if j else ""
        if kind == "uniform" and not lo[j] <= hi[j]:
            raise ValueError(f"{signature}: lo{at} = {lo[j]:g} is above hi{at} = {hi[j]:g}")
        if kind == "normal" and not hi[j] >= 0:
            raise ValueError(f"{signature}: std{at} = {hi[j]:g} is negative")
    return Draw(kind, a, b)


class _Strict(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class SweepOutput(_Strict):
    dir: str = Field("runs", description="directory for the rows file and the recordings of --record")


Count = Annotated[int, Strict(), Field(ge=1, le=MAX_COUNT)]


class SweepFile(_Strict):
    """The schema of a sweep YAML file (the values of ``set`` and ``vary`` are checked as
    scenario keys, run by run, by ``apps.sweep``)."""

    name: Optional[str] = Field(None, pattern=NAME_PATTERN, description="defaults to the file's stem; names the outputs")
    description: str = ""
    base: str = Field(..., description="the scenario file this sweep varies, relative to this file")
    seed: Annotated[int, Strict(), Field(ge=0)] = Field(0, description="for the random draws")
    n: Count = Field(1, description="draws per grid point")
    batch: Annotated[int, Strict(), Field(ge=1, le=MAX_BATCH)] = Field(
        1000, description="runs in flight at once (memory is proportional)")
    set: Optional[dict[str, Any]] = Field(None, description="dotted scenario keys fixed for every run")
    vary: Optional[dict[str, Any]] = Field(None, description="dotted scenario keys: a grid [a, b, ...] or a draw "
                                                             "uniform(lo, hi) / normal(mean, std)")
    output: SweepOutput = SweepOutput()

    @field_validator("base", mode="before")
    @classmethod
    def _base_path(cls, value):
        if not isinstance(value, str) or "\x00" in value:
            raise ValueError(f"expected the path of a scenario file, got {show(value)}")
        return value

    @property
    def fixed(self) -> dict[str, Any]:
        """``set``, empty when not given."""
        return dict(self.set or {})


@dataclass(frozen=True)
class Vary:
    """What varies from run to run: ``grid`` key → its values, ``draws`` key → ``Draw``."""

    grid: dict[str, list]
    draws: dict[str, Draw]


def _vary_problems(raw: SweepFile) -> tuple[Vary, list[Problem]]:
    problems: list[Problem] = []
    for block, keys in (("set", raw.set or {}), ("vary", raw.vary or {})):
        for key in keys:
            if not key:
                problems.append((block, f"keys are dotted scenario keys, got {show(key)}"))
            elif "" in key.split("."):
                problems.append((f"{block}.{key}", "a dotted scenario key names a key at every dot "
                                                   f"(controller.phi_hat0), got {show(key)} with an empty part"))
    for key in (raw.set or {}).keys() & (raw.vary or {}).keys():
        problems.append((f"set.{key}", f"also in vary (vary.{key} would replace it in every run): give it in one of them"))
    if not raw.vary:
        problems.append(("vary", "nothing varies; give a grid (KEY: [a, b, ...]) or a draw (KEY: uniform(lo, hi) or "
                                 "normal(mean, std)); one scenario alone is `ppc-mujoco run`"))
    grid: dict[str, list] = {}
    draws: dict[str, Draw] = {}
    for key, value in (raw.vary or {}).items():
        where = f"vary.{key}"
        if isinstance(value, str):
            try:
                draws[key] = parse_draw(value)
            except ValueError as exc:
                problems.append((where, str(exc)))
        elif isinstance(value, list) and value:
            grid[key] = value
        else:
            problems.append((where, "a grid is a non-empty list of values, a draw uniform(...) or normal(...), "
                                    f"got {show(value)}"))
    return Vary(grid, draws), problems


def parse_sweep_file(data: Any, *, path: str | Path) -> tuple[SweepFile, Vary]:
    """Validate a parsed sweep YAML document: the file model and what it varies. Raises
    ``ScenarioError`` listing every problem (one line each, naming ``path`` and the key)."""
    shown = str(path)
    if not isinstance(data, dict):
        raise ScenarioError(f"a sweep must be a mapping of keys (base, set, vary, ...), got {show(data)}", path=shown)
    refuse_other_kind(data, "sweep", path=shown)
    errors = string_key_problems(data)
    raw = None
    if not errors:
        try:
            raw = SweepFile.model_validate(data)
        except ValidationError as exc:
            errors = problems_from(exc, SweepFile)
    vary = Vary({}, {})
    if raw is not None:
        vary, errors = _vary_problems(raw)
    if errors:
        (key, msg), *more = errors
        raise ScenarioError(msg, path=shown, key=key, more=more)
    assert raw is not None
    return raw, vary
