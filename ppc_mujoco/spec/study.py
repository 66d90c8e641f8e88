"""Study files (``scenarios/studies/NAME.yaml``): the population of draws, the blocks of
analysis and their conditions, parsed once into frozen validated objects with the same
one-line errors as scenario files (``apps.studies`` runs them)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Any, Literal, Optional, Union

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from ..errors import ScenarioError
from .file_kind import described, is_laws_file, refuse_other_kind
from .scenario import path_text
from .validation import problems_from

__all__ = ["PopulationFile", "Condition", "LongCheck", "ThresholdBlock", "RateBlock", "ParetoBlock", "PointsBlock",
           "MatchBlock", "BetweenBlock", "TunedLaw", "TuneBlock", "Block", "StudyFile", "is_laws_file", "parse_study"]


class _Strict(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


def _ordered(value: tuple[int, int]) -> tuple[int, int]:
    if value[0] > value[1]:
        raise ValueError(f"expected [lo, hi] with lo <= hi, got {list(value)}")
    return value


#: ``[lo, hi]``: integer levels with ``lo <= hi``.
LevelRange = Annotated[tuple[int, int], AfterValidator(_ordered)]


# -- study files -------------------------------------------------------------------------

def _checked_box(value: Optional[list[list[float]]]) -> Optional[list[list[float]]]:
    """A box of φ̂(0): ``[lower, upper]``, as long as each other, ``0 < lower <= upper``."""
    if value is None:
        return value
    if len(value) != 2 or len(value[0]) != len(value[1]):
        raise ValueError(f"expected [lower, upper], two lists of the same length, got {value}")
    if not all(0 < lo <= hi < math.inf for lo, hi in zip(*value)):
        raise ValueError(f"expected 0 < lower <= upper < inf on every link, got {value}")
    return value


class PopulationFile(_Strict):
    """The draws: ``φ̂(0)`` uniform in a box, ``q0`` the base's plus a uniform offset, the
    sensing seed = the draw's index; draw ``i`` uses its own generator ``(seed, i)``."""

    n: int = Field(..., ge=1, description="draws")
    seed: int = Field(0, ge=0, description="the generator of draw i is (seed, i)")
    phi_hat0: Optional[list[list[float]]] = Field(None, description="[lower, upper] of φ̂(0) [m]; default: the base's")
    q0_spread: Optional[list[float]] = Field(None, description="± offset of q0 per joint [rad]; default: none")
    start_within: float = Field(0.9, gt=0, le=1, description="starts with |e_i(0)| >= start_within b_i are redrawn")

    @field_validator("phi_hat0")
    @classmethod
    def _box(cls, value):
        return _checked_box(value)

    @field_validator("q0_spread")
    @classmethod
    def _spread(cls, value):
        if value is not None and not all(0 <= v < math.inf for v in value):
            raise ValueError(f"expected 0 <= spread < inf on every joint, got {value}")
        return value


class _OwnBase(_Strict):
    """A block that runs on a scenario and population of its own (another arm): ``base`` and
    ``population`` replace the study's for this block."""

    base: Optional[str] = Field(None, description="scenario file of this block, relative to the study file; default: the study's")
    population: Optional[PopulationFile] = Field(None, description="the draws of this block; default: the study's")

    @field_validator("base")
    @classmethod
    def _path(cls, value):
        return None if value is None else path_text(value)


class Condition(_Strict):
    label: str
    law: str = Field("ppc", description="a law of laws.yaml")
    set: dict[str, Any] = Field(default_factory=dict, description="scenario keys")
    start: Literal["draws", "paper", "paper_seeds"] = Field(
        "draws", description="the population's draws; the base scenario's start alone (draw -1); or the base's start "
        "with each draw's sensing seed")
    first: Optional[int] = Field(None, ge=1, description="only the first draws of the population (a paired subset)")
    population: Optional[PopulationFile] = Field(
        None, description="the draws of this condition (another box of φ̂(0), another start rule); default: the study's")


class LongCheck(_Strict):
    """The first ``draws`` draws run again at their last held level for ``duration``: does a
    longer run break after all (a threshold that the run's length censored)?"""

    draws: int = Field(..., ge=1)
    duration: float = Field(..., gt=0)


class ThresholdBlock(_OwnBase):
    kind: Literal["threshold"]
    name: str
    knob: str
    levels: LevelRange = Field(..., description="[lo, hi]: integer levels, every one scanned from lo up")
    whole_grid: Optional[int] = Field(
        None, ge=0, description="the draws of index below it run on every level (the curve P(break | level), "
        "holding again above the first failure); the others stop at their first failure; default: every draw")
    conditions: list[Condition]
    duration: Optional[float] = Field(None, gt=0, description="[s]; default: the study's")
    bound: bool = Field(False, description="compute the sampled-data estimates of docs/sampled_data.md per draw "
                       "(a heuristic and a necessary frozen-time condition, not a bound)")
    long_check: Optional[LongCheck] = None
    paired: list[tuple[str, str]] = Field(
        default_factory=list, description="[condition a, condition b]: the difference of their thresholds on the draws both ran")

    @model_validator(mode="after")
    def _paired_conditions(self):
        labels = [c.label for c in self.conditions]
        for pair in self.paired:
            unknown = [label for label in pair if label not in labels]
            if unknown:
                raise ValueError(f"paired: unknown condition {unknown[0]!r}; conditions: {', '.join(map(repr, labels))}")
        return self


class RateBlock(_OwnBase):
    kind: Literal["rate"]
    name: str
    laws: list[str]
    at: list[tuple[str, int]] = Field(default_factory=list, description="[knob, level] pairs; none: the nominal scenario")
    set: dict[str, Any] = Field(default_factory=dict)
    duration: Optional[float] = Field(None, gt=0, description="[s]; default: the study's")
    long_check: Optional[LongCheck] = Field(None, description="the first draws that held, again for longer")
    first: Optional[int] = Field(None, ge=1, description="only the first draws of the population")


class ParetoBlock(_Strict):
    kind: Literal["pareto"]
    name: str
    gains: list[float] = Field(..., description="constant gains κ = c k, the values of c")
    laws: list[str]
    set: dict[str, Any] = Field(default_factory=dict)
    duration: Optional[float] = Field(None, gt=0, description="[s]; default: the study's")


class PointsBlock(_Strict):
    kind: Literal["points"]
    name: str
    runs: list[Condition]
    duration: Optional[float] = Field(None, gt=0, description="[s]; default: the study's")


class MatchBlock(_Strict):
    kind: Literal["match"]
    name: str
    matches: list[str]
    duration: Optional[float] = Field(None, gt=0, description="[s]; default: the study's")


class BetweenBlock(_OwnBase):
    """The bound judged between the control instants too (``apps.between_samples``): the
    runs of the first ``first`` draws at each level of ``knob``, their motion between two
    instants rebuilt at ``samples`` points a hold (the kinematic engine: ``q̇ = u`` is constant
    over a hold, so ``q`` is linear in t) or replayed at every physics step (MuJoCo), and its
    error checked against the bound."""

    kind: Literal["between"]
    name: str
    knob: Literal["control_period"] = "control_period"
    levels: list[Annotated[int, Field(ge=1)]] = Field(..., min_length=1,
                                                       description="the levels run, e.g. control periods in whole timesteps")
    samples: int = Field(16, ge=2, description="points a hold is cut into under the kinematic engine (the instant included); "
                         "MuJoCo: its physics steps")
    first: int = Field(..., ge=1, description="the first draws of the population")
    set: dict[str, Any] = Field(default_factory=dict)
    duration: Optional[float] = Field(None, gt=0, description="[s]; default: the study's")


class TunedLaw(_Strict):
    """A law of the laws file whose gain is tuned, one value per task axis."""

    law: str = Field(..., description="a law of laws.yaml (its keys are kept, the gain key replaced)")
    key: str = Field("controller.k", description="the scenario key of its gain per axis (controller.k; the constant gain's "
                     "controller.kappa)")
    label: str = Field(..., description="the name of the tuned law in laws.yaml (its gains copied from this block's table)")


class TuneBlock(_Strict):
    """Every rival's gain tuned by one rule, on the base scenario's own start: per axis the
    smallest gain ``2^(j/per_octave)`` of the levels whose run holds with at least the reference law's
    margin on that axis (every level scanned, the other axis at its current gain; from the
    highest level on both axes, axes updated together, until the pair repeats)."""

    kind: Literal["tune"]
    name: str
    laws: list[TunedLaw] = Field(..., min_length=1)
    reference: str = Field("ppc", description="the law whose margins per axis are matched")
    levels: LevelRange = Field(..., description="[lo, hi]: the gains 2^(j/per_octave), j = lo .. hi, per axis")
    per_octave: int = Field(8, ge=1, description="levels per doubling of the gain")
    rounds: int = Field(4, ge=1, description="at most this many scans of both axes")
    duration: Optional[float] = Field(None, gt=0, description="[s]; default: the study's")

    @field_validator("laws")
    @classmethod
    def _distinct_labels(cls, value):
        labels = [t.label for t in value]
        twice = sorted({label for label in labels if labels.count(label) > 1})
        if twice:
            raise ValueError(f"expected a label once each, got {', '.join(map(repr, twice))} more than once")
        return value


Block = Annotated[Union[ThresholdBlock, RateBlock, ParetoBlock, PointsBlock, MatchBlock, BetweenBlock, TuneBlock],
                  Field(discriminator="kind")]


class StudyFile(_Strict):
    """A study file (``scenarios/studies/NAME.yaml``)."""

    study: str = Field(..., description="which figure to draw: control_period, servo, camera, baseline, monte_carlo, "
                       "sensitivity, arms")
    description: str = ""
    base: str = Field(..., description="scenario file, relative to this file")
    laws: str = Field("laws.yaml", description="the laws file, relative to this file")
    duration: float = Field(..., gt=0, description="of every run unless a block says otherwise [s]")
    set: dict[str, Any] = Field(default_factory=dict, description="scenario keys applied to every run")
    population: PopulationFile
    blocks: list[Block]

    @field_validator("base", "laws")
    @classmethod
    def _path(cls, value):
        return path_text(value)


def parse_study(document: Any, *, path: str | Path, studies: Sequence[str] = ()) -> StudyFile:
    """The study file ``document`` (parsed YAML) read from ``path``: one ``ScenarioError``
    line per problem, each naming its key; a laws file (``laws.yaml``) is named as such, in
    one line (``studies``: the names to suggest instead)."""
    if is_laws_file(document):
        raise ScenarioError(f"this is {described('laws')}, not a study; studies: {', '.join(studies)}", path=str(path))
    refuse_other_kind(document, "study", path=path)
    try:
        return StudyFile.model_validate(document)
    except ValidationError as exc:  # one line per problem, each naming its key
        (key, message), *more = problems_from(exc, StudyFile)
        raise ScenarioError(message, path=str(path), key=key, more=more) from None
