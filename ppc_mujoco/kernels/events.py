"""Events raised inside compiled code: a per-run buffer of fixed-size records, and the one
table that gives each code its kind and its sentence.

A record is ``(code, k, index, a, b)`` (float64): the event's code, the control step, the
axis, joint or parameter it concerns, and two values for its message. Compiled code calls
``emit``; the engine turns records into ``Event`` objects with ``describe`` once a block
is done. A step raises at most ``MAX_PER_STEP_FIXED + 2 m + 2 p`` events, and the loop
pauses a run whose buffer could not take that many.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np

from ..maths.jit import njit

__all__ = [
    "EventBuffer", "new_event_buffer", "emit", "EVENT_KINDS", "describe", "max_per_step",
    "BOUND_CROSSED", "BOUND_REENTERED", "RUN_STOPPED", "SINGULAR_STOP", "SINGULAR_HOLD", "SINGULAR_RELEASED",
    "PHI_PROJECTED", "PHI_RELEASED", "NON_FINITE_COMMAND", "UNSTABLE", "INTERRUPTED",
]

BOUND_CROSSED = 1
BOUND_REENTERED = 2
RUN_STOPPED = 3
SINGULAR_STOP = 4
SINGULAR_HOLD = 5
SINGULAR_RELEASED = 6
PHI_PROJECTED = 7
PHI_RELEASED = 8
NON_FINITE_COMMAND = 9
UNSTABLE = 10
INTERRUPTED = 11

#: Events a step can raise besides the per-axis and per-parameter ones (singular, stop, fault).
MAX_PER_STEP_FIXED = 4


class EventBuffer(NamedTuple):
    """``records (B, capacity, 5)`` and ``held (B,)`` records held per run."""

    records: np.ndarray
    held: np.ndarray


def new_event_buffer(runs: int, capacity: int) -> EventBuffer:
    return EventBuffer(np.zeros((runs, capacity, 5)), np.zeros(runs, dtype=np.int64))


def max_per_step(m: int, p: int) -> int:
    """Most events one control step can raise for ``m`` task axes and ``p`` parameters."""
    return MAX_PER_STEP_FIXED + 2 * m + 2 * p


@njit
def emit(ev: Any, b: int, code: int, k: int, index: int, a: float, c: float) -> None:
    """Append the record ``(code, k, index, a, c)`` to run ``b``'s buffer (dropped if full)."""
    i = ev.held[b]
    if i < ev.records.shape[1]:
        rec = ev.records[b, i]
        rec[0] = code
        rec[1] = k
        rec[2] = index
        rec[3] = a
        rec[4] = c
        ev.held[b] = i + 1


def _side(wanted: float, bound: float) -> str:
    return "lower" if wanted < bound else "upper"


#: code -> (kind, sentence from (t, index, a, b, parameter names)).
EVENT_KINDS: dict[int, tuple[str, Callable[[float, int, float, float, Sequence[str]], str]]] = {
    BOUND_CROSSED: ("bound_crossed", lambda t, i, a, b, names:
                    f"|e_{i + 1}| = {a:.5g} m >= Delta_{i + 1} = {b:g} m at t = {t:.4f} s"),
    BOUND_REENTERED: ("bound_reentered", lambda t, i, a, b, names:
                      f"|e_{i + 1}| = {a:.5g} m back inside Delta_{i + 1} = {b:g} m at t = {t:.4f} s"),
    RUN_STOPPED: ("run_stopped", lambda t, i, a, b, names: f"bound crossed at t = {t:.4f} s (on_violation: stop)"),
    SINGULAR_STOP: ("singular_jacobian", lambda t, i, a, b, names:
                    f"estimated Jacobian singular: |det Ĵ| = {a:.3g} <= min_det {b:g} at t = {t:.4f} s"),
    SINGULAR_HOLD: ("singular_jacobian", lambda t, i, a, b, names:
                    f"estimated Jacobian singular: |det Ĵ| = {a:.3g} <= min_det {b:g} at t = {t:.4f} s; "
                    "holding the last command"),
    SINGULAR_RELEASED: ("singular_released", lambda t, i, a, b, names:
                        f"|det Ĵ| = {a:.3g} > min_det again at t = {t:.4f} s; the law resumes"),
    PHI_PROJECTED: ("phi_projected", lambda t, i, a, b, names:
                    f"estimate {names[i]} held at its {_side(b, a)} bound {a:g} (update wanted {b:.5g}) at t = {t:.4f} s"),
    PHI_RELEASED: ("phi_released", lambda t, i, a, b, names:
                   f"estimate {names[i]} = {a:.5g} back inside phi_bounds at t = {t:.4f} s"),
    NON_FINITE_COMMAND: ("non_finite", lambda t, i, a, b, names: f"non-finite command u{i + 1} = {a} at t = {t:.4f} s"),
    UNSTABLE: ("non_finite", lambda t, i, a, b, names: f"MuJoCo reported unstable physics after t = {t:.4f} s"),
    INTERRUPTED: ("interrupted", lambda t, i, a, b, names: f"interrupted after {int(a)} steps"),
}


def describe(code: int, t: float, index: int, a: float, b: float, names: Sequence[str] = ()) -> tuple[str, str]:
    """``(kind, message)`` of an event record."""
    kind, sentence = EVENT_KINDS[code]
    return kind, sentence(t, index, a, b, names)
