"""The step record and the run's running figures, each defined once.

``STEP_FIELDS`` is the record of one control step: the compiled loop writes it (at the
offsets of ``layout``), the MCAP schema and its CDR layout, the Rerun columns and the
in-memory ``StepLog`` are generated from it. ``FIGURE_FIELDS`` are the figures a run keeps
while it goes (maxima, sums, counts, first crossings), from which the summary, the metrics,
the MCAP result metadata and the sweep rows are computed: a run's memory is set by its
block, not its duration.

Sizes: ``"1"`` a scalar, ``"n"`` per joint, ``"m"`` per task axis, ``"p"`` per parameter.
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "Field", "STEP_FIELDS", "STEP_NAMES", "FIGURE_FIELDS", "StepOffsets", "FigureOffsets", "Layout", "layout",
    "figure_layout", "columns_of", "new_figures",
]


@dataclass(frozen=True)
class Field:
    """One field: ``name``, ``size`` (``1 n m p``), ``unit`` and a sentence."""

    name: str
    size: str
    unit: str
    doc: str


#: The record of a control step, in the order of the MCAP message (the data contract).
STEP_FIELDS: tuple[Field, ...] = (
    Field("t", "1", "s", "simulation time"),
    Field("q", "n", "rad", "joint angles as the controller measured them"),
    Field("qdot", "n", "rad/s", "joint velocities at t (the command u under the kinematic engine)"),
    Field("x", "m", "m", "end-effector position as the controller measured it"),
    Field("x_d", "m", "m", "desired position"),
    Field("xdot_d", "m", "m/s", "desired velocity"),
    Field("e", "m", "m", "tracking error the controller saw, x_d - x"),
    Field("delta", "m", "m", "performance bound above e at t (below: -delta_lower_factor * delta)"),
    Field("kappa", "m", "1/s", "diagonal of the gain matrix"),
    Field("u", "n", "rad/s", "joint-velocity command"),
    Field("phi_hat", "p", "m", "kinematic parameter estimates used for u"),
    Field("lyapunov", "1", "", "V of the controller, with the true parameters and e_true"),
    Field("tau_servo", "n", "N m", "servo force at the joint at the start of the step, gear x actuator force "
          "(kv (u - qdot) for a unit gear) after any forcerange clamp (0: kinematic engine, or u not applied)"),
    Field("tau_acting", "n", "N m", "joint force that acts over the step, M dqdot/h + bias - passive, mean over the "
          "control period (0: kinematic engine, or u not applied)"),
    Field("q_true", "n", "rad", "true joint angles"),
    Field("x_true", "m", "m", "true end-effector site position"),
    Field("e_true", "m", "m", "true tracking error x_d - x_true; the bounds are judged on it"),
)
STEP_NAMES = tuple(f.name for f in STEP_FIELDS)

#: What a run keeps while it goes (reset at t = 0; a first crossing is a step index, -1 for none).
FIGURE_FIELDS: tuple[Field, ...] = (
    Field("rows", "1", "", "control steps run (each one counts in the figures, however few are recorded)"),
    Field("max_abs_e", "m", "m", "largest |e_true|"),
    Field("max_ratio", "m", "", "largest e_true over its active bound (1: on the bound)"),
    Field("sumsq_e", "m", "m^2", "sum of e_true^2"),
    Field("first_crossing", "m", "", "first step with e_true on or outside its bound (-1: none)"),
    Field("final_e", "m", "m", "e_true at the last step"),
    Field("u_peak", "n", "rad/s", "largest |u|"),
    Field("sumsq_u", "n", "rad^2/s^2", "sum of u^2"),
    Field("sumsq_u_norm", "1", "rad^2/s^2", "sum of |u|^2"),
    Field("kappa_peak", "m", "1/s", "largest kappa"),
    Field("near", "m", "", "steps with e_true at 90 % of its bound or more"),
    Field("near_any", "1", "", "steps with some axis so"),
    Field("at_pole", "1", "", "steps with the measured e on or outside its bound on some axis"),
    Field("phi_final", "p", "m", "the estimate used at the last step"),
    Field("v_max_rise", "1", "", "largest increase of V from one step to the next"),
    Field("v_last", "1", "", "V at the last step"),
    Field("tail_rows", "1", "", "control steps in the last quarter of the planned run (from step floor(3 N / 4))"),
    Field("sumsq_e_tail", "m", "m^2", "sum of e_true^2 over them"),
    Field("sumsq_u_feedback", "1", "rad^2/s^2", "sum of |u - u_feedforward|^2 (NaN if the law gives no feedforward)"),
    Field("kappa_e_peak", "m", "m/s", "largest |kappa_i e_i| (measured e)"),
    Field("sumsq_du", "1", "rad^2/s^2", "sum of |u_k - u_(k-1)|^2 from the second step on"),
    Field("u_last", "n", "rad/s", "the command of the last step"),
    Field("tau_servo_peak", "n", "N m", "largest |tau_servo|"),
    Field("sumsq_tau_servo", "n", "N^2 m^2", "sum of tau_servo^2"),
    Field("tau_acting_peak", "n", "N m", "largest |tau_acting|"),
    Field("sumsq_tau_acting", "n", "N^2 m^2", "sum of tau_acting^2"),
)


def _offsets_of(name: str, fields: tuple[Field, ...]) -> Any:
    return namedtuple(name, [f.name for f in fields], module=__name__)


#: Where each field of a table starts in a flat row, by the field's name: the compiled loop
#: writes ``row[o.t]``, ``fig[o.u_peak + j]`` (a named tuple of integers: constants to numba).
StepOffsets = _offsets_of("StepOffsets", STEP_FIELDS)
FigureOffsets = _offsets_of("FigureOffsets", FIGURE_FIELDS)


@dataclass(frozen=True)
class Layout:
    """Where each field sits in a flat row: ``offsets`` and ``widths`` ``(F,)``, row ``width``;
    ``named`` the offsets by field name (``StepOffsets`` or ``FigureOffsets``)."""

    fields: tuple[Field, ...]
    offsets: np.ndarray
    widths: np.ndarray
    width: int
    named: Any

    def slice(self, name: str) -> slice:
        i = [f.name for f in self.fields].index(name)
        return slice(int(self.offsets[i]), int(self.offsets[i] + self.widths[i]))


def _layout(fields: tuple[Field, ...], named: Any, n: int, m: int, p: int) -> Layout:
    sizes = {"1": 1, "n": n, "m": m, "p": p}
    widths = np.array([sizes[f.size] for f in fields], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(widths)[:-1]]).astype(np.int64)
    return Layout(fields, offsets, widths, int(widths.sum()), named(*(int(o) for o in offsets)))


def layout(n: int, m: int, p: int) -> Layout:
    """The step record's layout for ``n`` joints, ``m`` task axes, ``p`` parameters."""
    return _layout(STEP_FIELDS, StepOffsets, n, m, p)


def figure_layout(n: int, m: int, p: int) -> Layout:
    """The running figures' layout."""
    return _layout(FIGURE_FIELDS, FigureOffsets, n, m, p)


def new_figures(runs: int, lay: Layout) -> np.ndarray:
    """``(runs, width)`` figures at their starting values."""
    fig = np.zeros((runs, lay.width))
    fig[:, lay.slice("first_crossing")] = -1.0
    fig[:, lay.slice("v_max_rise")] = -np.inf
    return fig


def columns_of(rows: np.ndarray, lay: Layout) -> dict[str, np.ndarray]:
    """Views of ``rows (R, width)`` per field: ``(R,)`` for scalars, ``(R, w)`` for vectors."""
    return {f.name: rows[:, off] if f.size == "1" else rows[:, off:off + w]
            for f, off, w in zip(lay.fields, lay.offsets, lay.widths)}
