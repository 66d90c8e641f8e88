"""Compare two recordings channel by channel and field by field, with tolerances.

``compare_recordings(reference, candidate)`` is a pure function of two ``Recording``
objects (see ``mcap.read_recording``) and returns a ``Comparison``: ``ok``, the first
divergence in time (topic, field, component, message index, time, both values, the
tolerance) and, per field, the largest deviation relative to its tolerance.

A value ``new`` matches ``recorded`` when ``|new - recorded| <= atol + rtol |recorded|``
(NaN matches only NaN). Defaults: ``atol = 1e-9``, ``rtol = 1e-6``. A run is
deterministic on one machine (byte-identical files); the slack allows for floating-point
differences between machines and library builds (another BLAS, another compiler's
fused multiply-add), which over 20,000 steps of a stable closed loop stay many orders
below it. Different message counts, a missing topic, a changed schema or field width,
and different events (kind, time, message) are drift too.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from ..errors import PpcError
from ..simulation.record import STEP_NAMES
from .mcap_codec import EVENT_TOPIC, RESULT_METADATA_NAME, STEP_TOPIC
from .mcap_reader import Recording

__all__ = [
    "DEFAULT_ATOL", "DEFAULT_RTOL", "Tolerance", "Tolerances", "Divergence", "FieldDeviation", "Comparison",
    "compare_recordings", "assert_recordings_match", "RecordingMismatch", "parse_tolerance",
]

DEFAULT_ATOL = 1e-9
DEFAULT_RTOL = 1e-6


@dataclass(frozen=True)
class Tolerance:
    """``|new - recorded| <= atol + rtol |recorded|``."""

    atol: float = DEFAULT_ATOL
    rtol: float = DEFAULT_RTOL

    def __post_init__(self):
        for name in ("atol", "rtol"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
            object.__setattr__(self, name, float(v))

    def bound(self, recorded: np.ndarray) -> np.ndarray:
        return self.atol + self.rtol * np.abs(recorded)

    def __str__(self) -> str:
        return f"atol {self.atol:g} + rtol {self.rtol:g}"


@dataclass(frozen=True)
class Tolerances:
    """A default tolerance and per-field overrides (``{"e": Tolerance(1e-8, 1e-6)}``);
    a field is named as in the message (``e``, ``phi_hat``, ``t``)."""

    default: Tolerance = Tolerance()
    fields: Mapping[str, Tolerance] = field(default_factory=dict)

    def of(self, name: str) -> Tolerance:
        return self.fields.get(name, self.default)


class ToleranceError(PpcError, ValueError):
    """A tolerance given on the command line is malformed."""


def parse_tolerance(spec: str, default: Tolerance, fields: Sequence[str] = STEP_NAMES) -> tuple[str, Tolerance]:
    """``'e=1e-8'`` (atol) or ``'e=1e-8,1e-5'`` (atol, rtol) -> ``('e', Tolerance)``;
    an rtol not given keeps the default's. The field must be one of ``fields`` (the step
    message's, ``t`` also for event times): a misspelt one would silently tolerate nothing."""
    name, sep, values = spec.partition("=")
    parts = values.split(",")
    try:
        if not sep or not name.strip() or not 1 <= len(parts) <= 2:
            raise ValueError
        atol = float(parts[0])
        rtol = float(parts[1]) if len(parts) == 2 else default.rtol
        tol = Tolerance(atol, rtol)
    except ValueError:
        raise ToleranceError(f"--tol {spec!r}: expected FIELD=ATOL or FIELD=ATOL,RTOL with numbers >= 0, e.g. e=1e-8") from None
    field_name = name.strip()
    if field_name not in fields:
        close = difflib.get_close_matches(field_name, list(fields), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ToleranceError(f"--tol {spec!r}: no field {field_name!r} in the step message{hint} (fields: {', '.join(fields)})")
    return field_name, tol


@dataclass(frozen=True)
class Divergence:
    """Where two recordings differ.

    ``kind`` is ``value`` (a number out of tolerance), ``count`` (different numbers of
    messages), ``missing_topic``, ``schema``, ``shape`` (a field's width), ``event`` or
    ``status``. For values: ``index`` is the message index, ``component`` the vector
    component (``None`` for scalars), ``t`` the simulation time [s].
    """

    kind: str
    topic: str
    field: str = ""
    index: Optional[int] = None
    component: Optional[int] = None
    t: Optional[float] = None
    recorded: object = None
    new: object = None
    tolerance: Optional[Tolerance] = None

    @property
    def where(self) -> str:
        name = self.field + (f"[{self.component}]" if self.component is not None else "")
        return f"{self.topic} {name}".strip()

    def __str__(self) -> str:
        at = ""
        if self.index is not None:
            at = f" at message {self.index}" + (f" (t = {self.t:.3f} s)" if self.t is not None else "")
        if self.kind == "value" and self.tolerance is not None:
            recorded, new = float(np.asarray(self.recorded)), float(np.asarray(self.new))
            diff = abs(new - recorded)
            allowed = float(self.tolerance.bound(np.asarray(recorded)))
            return (f"{self.where}{at}: recorded {self.recorded!r}, new {self.new!r} "
                    f"(|diff| {diff:.3g} > {allowed:.3g} = {self.tolerance} |recorded|)")
        return f"{self.where}{at}: {self.kind}: recorded {self.recorded}, new {self.new}"


@dataclass(frozen=True)
class FieldDeviation:
    """The largest deviation of one field, relative to its tolerance (``ratio`` > 1 is drift)."""

    topic: str
    field: str
    max_abs: float
    ratio: float
    index: Optional[int]
    component: Optional[int]
    t: Optional[float]
    tolerance: Tolerance
    compared: int


@dataclass(frozen=True)
class Comparison:
    """The result of ``compare_recordings``. ``divergences``: structural ones (a missing
    topic, a changed schema or width) first, then in time order; ``first`` is the first."""

    reference: str
    candidate: str
    divergences: tuple[Divergence, ...]
    deviations: tuple[FieldDeviation, ...]
    steps: int

    @property
    def ok(self) -> bool:
        return not self.divergences

    @property
    def first(self) -> Optional[Divergence]:
        return self.divergences[0] if self.divergences else None

    @property
    def identical(self) -> bool:
        """Every compared value bit-identical (and nothing else differs)."""
        return self.ok and all(d.max_abs == 0 for d in self.deviations)

    def table(self, rows: int = 12) -> str:
        """The fields with the largest deviation relative to their tolerance."""
        nonzero = [d for d in self.deviations if d.max_abs != 0]
        devs = sorted(nonzero, key=lambda d: -d.ratio)[:rows]
        lines = [f"  {'field':<20}{'max |diff|':>12}{'/ tol':>10}{'at t [s]':>11}{'tolerance':>26}"]
        for d in devs:
            name = f"{d.topic} {d.field}" + (f"[{d.component}]" if d.component is not None and d.max_abs > 0 else "")
            t = f"{d.t:.3f}" if d.t is not None and d.max_abs > 0 else "-"
            lines.append(f"  {name:<20}{d.max_abs:>12.3g}{d.ratio:>10.3g}{t:>11}{d.tolerance!s:>26}")
        same = [d.field for d in self.deviations if d.max_abs == 0]
        if same:
            lines.append(f"  bit-identical: {', '.join(same)}")
        return "\n".join(lines)

    def report(self, *, max_divergences: int = 5) -> str:
        if self.ok:
            return f"PASS: {self.candidate} matches {self.reference} ({self.steps} steps compared)"
        lines = [f"DRIFT: {self.candidate} differs from {self.reference}", f"  first divergence: {self.first}"]
        others = self.divergences[1:max_divergences]
        lines += [f"  also: {d}" for d in others]
        if len(self.divergences) > max_divergences:
            lines.append(f"  ... {len(self.divergences) - max_divergences} more")
        if any(d.max_abs != 0 for d in self.deviations):
            lines += ["  largest deviations:", self.table()]
        elif self.deviations:
            lines.append(f"  every value of the steps both hold is bit-identical ({', '.join(d.field for d in self.deviations)})")
        return "\n".join(lines)


class RecordingMismatch(AssertionError):
    """Raised by ``assert_recordings_match``; carries the ``Comparison``."""

    def __init__(self, comparison: Comparison):
        self.comparison = comparison
        super().__init__(comparison.report())


def _row_time(rec: Recording, i: int) -> Optional[float]:
    t = rec.steps.get("t")
    return float(t[i]) if t is not None and i < len(t) else None


def _values_equal_with_nan(a: np.ndarray, b: np.ndarray, bound: np.ndarray) -> np.ndarray:
    """``(..., )`` bool: within tolerance, NaN only matching NaN, inf only the same inf."""
    with np.errstate(invalid="ignore"):
        close = np.abs(b - a) <= bound
    same = (a == b) | (np.isnan(a) & np.isnan(b))
    return close | same


def _compare_steps(ref: Recording, new: Recording, tol: Tolerances, out: list, devs: list) -> int:
    n_ref, n_new = ref.n_steps, new.n_steps
    n = min(n_ref, n_new)
    for name in ref.steps:
        if name not in new.steps:
            out.append(Divergence("schema", STEP_TOPIC, name, recorded="present", new="missing"))
            continue
        a, b = ref.steps[name], new.steps[name]
        if a.shape[1:] != b.shape[1:] and n:
            out.append(Divergence("shape", STEP_TOPIC, name, recorded=f"width {a.shape[1:]}", new=f"width {b.shape[1:]}"))
            continue
        if n == 0:  # nothing to compare value by value (the step counts differ: a count divergence)
            continue
        a2 = a[:n].reshape(n, -1)
        b2 = b[:n].reshape(n, -1)
        ft = tol.of(name)
        bound = ft.bound(a2)
        ok = _values_equal_with_nan(a2, b2, bound)
        with np.errstate(invalid="ignore"):
            diff = np.where(ok & ~np.isfinite(b2 - a2), 0.0, np.abs(b2 - a2))
            diff = np.nan_to_num(diff, nan=np.inf)
            ratio = diff / np.where(bound > 0, bound, np.finfo(float).tiny)
        scalar = a.ndim == 1
        if diff.size:
            worst = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
            r, c = int(worst[0]), int(worst[1])
            devs.append(FieldDeviation(STEP_TOPIC, name, float(diff[r, c]), float(ratio[r, c]), r,
                                       None if scalar else c, _row_time(ref, r), ft, int(diff.size)))
        if not ok.all():
            bad = np.argwhere(~ok)[0]
            r, c = int(bad[0]), int(bad[1])
            out.append(Divergence("value", STEP_TOPIC, name, r, None if scalar else c, _row_time(ref, r),
                                  float(a2[r, c]), float(b2[r, c]), ft))
    for name in new.steps:
        if name not in ref.steps:
            out.append(Divergence("schema", STEP_TOPIC, name, recorded="missing", new="present"))
    if n_ref != n_new:
        longer = ref if n_ref > n_new else new
        t = _row_time(longer, n)
        out.append(Divergence("count", STEP_TOPIC, "", n, t=t, recorded=f"{n_ref} messages", new=f"{n_new} messages"))
    return n


def _compare_events(ref: Recording, new: Recording, tol: Tolerances, out: list) -> None:
    ft = tol.of("t")
    a, b = ref.events, new.events
    for i, (ea, eb) in enumerate(zip(a, b)):
        if ea.kind != eb.kind:
            out.append(Divergence("event", EVENT_TOPIC, "kind", i, t=ea.t, recorded=repr(ea.kind), new=repr(eb.kind)))
        elif not _values_equal_with_nan(np.array(ea.t), np.array(eb.t), ft.bound(np.array(ea.t))):
            out.append(Divergence("value", EVENT_TOPIC, "t", i, t=ea.t, recorded=ea.t, new=eb.t, tolerance=ft))
        elif ea.message != eb.message:
            out.append(Divergence("event", EVENT_TOPIC, "message", i, t=ea.t, recorded=repr(ea.message), new=repr(eb.message)))
    if len(a) != len(b):
        extra = (a if len(a) > len(b) else b)[min(len(a), len(b))]
        out.append(Divergence("count", EVENT_TOPIC, "", min(len(a), len(b)), t=extra.t,
                              recorded=f"{len(a)} messages", new=f"{len(b)} messages (first unmatched: [{extra.kind}] at {extra.t:.3f} s)"))


def compare_recordings(reference: Recording, candidate: Recording, tolerances: Tolerances = Tolerances(), *,
                       reference_name: Optional[str] = None, candidate_name: Optional[str] = None) -> Comparison:
    """Compare ``candidate`` against ``reference``: topics, schemas, message counts, every
    step field (within ``tolerances``), events and the run's final status."""
    out: list[Divergence] = []
    devs: list[FieldDeviation] = []
    for topic in (STEP_TOPIC, EVENT_TOPIC):
        in_ref, in_new = topic in reference.schemas, topic in candidate.schemas
        if in_ref != in_new:
            out.append(Divergence("missing_topic", topic, recorded="present" if in_ref else "missing",
                                  new="present" if in_new else "missing"))
        elif in_ref and reference.schemas[topic] != candidate.schemas[topic]:
            (na, ta), (nb, tb) = reference.schemas[topic], candidate.schemas[topic]
            if na != nb:
                out.append(Divergence("schema", topic, recorded=repr(na), new=repr(nb)))
            else:
                la, lb = ta.splitlines(), tb.splitlines()
                k = next((i for i, (x, y) in enumerate(zip(la, lb)) if x != y), min(len(la), len(lb)))
                shown = [repr(ls[k]) if k < len(ls) else "(end)" for ls in (la, lb)]
                out.append(Divergence("schema", topic, recorded=f"{na} line {k + 1}: {shown[0]}", new=shown[1]))
    for topic in sorted((set(reference.schemas) ^ set(candidate.schemas)) - {STEP_TOPIC, EVENT_TOPIC}):
        out.append(Divergence("missing_topic", topic, recorded="present" if topic in reference.schemas else "missing",
                              new="present" if topic in candidate.schemas else "missing"))
    steps = _compare_steps(reference, candidate, tolerances, out, devs)
    _compare_events(reference, candidate, tolerances, out)
    sa, sb = reference.result.get("status"), candidate.result.get("status")
    if sa != sb:
        out.append(Divergence("status", f"metadata {RESULT_METADATA_NAME}", "status", recorded=sa, new=sb))
    structural = ("missing_topic", "schema", "shape")
    out.sort(key=lambda d: (0 if d.kind in structural else 1 if d.t is not None else 2, d.t or 0.0))
    return Comparison(
        reference=reference_name or str(reference.path), candidate=candidate_name or str(candidate.path),
        divergences=tuple(out), deviations=tuple(devs), steps=steps,
    )


def assert_recordings_match(reference: Recording, candidate: Recording, tolerances: Tolerances = Tolerances()) -> Comparison:
    """``compare_recordings``, raising ``RecordingMismatch`` (an ``AssertionError``) on drift."""
    cmp = compare_recordings(reference, candidate, tolerances)
    if not cmp.ok:
        raise RecordingMismatch(cmp)
    return cmp
