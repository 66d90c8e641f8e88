"""What a run gives back: its events, its figures (``Metrics``, from the running figures the
loop keeps, ``simulation.record.FIGURE_FIELDS``), and, when asked for, its step log.

Every figure is judged on the true error ``e_true`` against the bound active at that step
(the upper bound where ``e ≥ 0``, the lower below; a funnel's value at t, not at 0).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Optional

import numpy as np

from . import record as R
from .loop import NEAR_BOUND, LoopReady

if TYPE_CHECKING:  # pragma: no cover
    from .prepare import RunSetup

__all__ = ["Event", "Metrics", "StepLog", "RunResult", "NEAR_BOUND", "metrics_of"]


@dataclass(frozen=True)
class Event:
    """Something that happened during a run: ``kind`` is a short tag (``bound_crossed``,
    ``bound_reentered``, ``run_stopped``, ``singular_jacobian``, ``singular_released``,
    ``phi_projected``, ``phi_released``, ``non_finite``, ``interrupted``), ``message`` a
    sentence for people, ``t`` the simulation time [s]."""

    t: float
    kind: str
    message: str

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", float(self.t))


@dataclass(frozen=True)
class Metrics:
    """A run's figures; per task axis ``(m,)``, per joint ``(n,)``, per parameter ``(p,)``.

    Attributes:
      steps: control steps run (all of them are in the figures, whatever ``output.every``
        records); period: T [s].
      max_abs_e, rms_e, final_e: ``max |e_true|``, its RMS, its last value [m].
      rms_e_tail: RMS of ``e_true`` over the last quarter of the planned run (the steps from
        ``floor(3 N / 4)``: the steady error) [m]; NaN if the run ended before it.
      max_ratio: ``max e_true / (active bound)`` [-] (1: on the bound); margin: ``1 − max_ratio``
        (negative: the bound broke).
      first_crossing: time of the first step on or outside the bound [s], NaN if never.
      u_peak, u_rms: ``max |u_j|``, RMS of ``u_j`` [rad/s]; effort: ``∫ ‖u‖² dt = T Σ_k ‖u_k‖²``
        [rad²/s] (exact for the held command).
      kappa_peak: ``max κ_i`` [1/s].
      time_near_bound: time with ``|e_i| ≥ 0.9`` of its bound [s]; time_near_any: with some
        axis so; time_measured_at_pole: with the *measured* error on or outside its bound on
        some axis, where the barrier gain sits at its cap (only with sensing does it differ).
      phi_final: the estimate used at the last step [m].
      v_max_rise: the largest increase of the logged V from one step to the next (NaN with
        fewer than two steps); under the ideal engine it stays at integration error.
      feedback_effort: ``∫ ‖u − u_ff‖² dt`` [rad²/s], the effort of the error feedback alone
        (``u_ff = Ĵ⁻¹ẋ_d``; NaN for a law that gives no feedforward).
      kappa_e_peak: ``max |κ_i e_i|`` on the measured error [m/s].
      chatter: RMS change of the command from one step to the next, ``sqrt(mean ‖u_k − u_(k−1)‖²)``
        [rad/s] (noise amplification).
      tau_servo_peak, tau_servo_rms: of the servo's start-of-step force ``tau_servo`` [N m];
      tau_acting_peak, tau_acting_rms: of the force that acts over the step ``tau_acting`` [N m]
        (0 under the kinematic engine).
    """

    steps: int
    period: float
    max_abs_e: np.ndarray
    rms_e: np.ndarray
    final_e: np.ndarray
    rms_e_tail: np.ndarray
    max_ratio: np.ndarray
    margin: np.ndarray
    first_crossing: np.ndarray
    u_peak: np.ndarray
    u_rms: np.ndarray
    effort: float
    kappa_peak: np.ndarray
    time_near_bound: np.ndarray
    time_near_any: float
    time_measured_at_pole: float
    phi_final: np.ndarray
    v_max_rise: float
    feedback_effort: float
    kappa_e_peak: np.ndarray
    chatter: float
    tau_servo_peak: np.ndarray
    tau_servo_rms: np.ndarray
    tau_acting_peak: np.ndarray
    tau_acting_rms: np.ndarray

    @property
    def margin_min(self) -> float:
        """``1 − max_i max_t e_i / b_i`` [-]."""
        return float(self.margin.min()) if self.margin.size else 1.0

    @property
    def held(self) -> np.ndarray:
        """``(m,)`` True where the bound was never reached."""
        return np.isnan(self.first_crossing)

    ROW_FIELDS = ("u_peak", "u_rms", "effort", "kappa_peak", "margin", "time_near_bound", "time_near_any",
                  "time_measured_at_pole", "feedback_effort", "kappa_e_peak", "chatter", "tau_servo_peak", "tau_servo_rms",
                  "tau_acting_peak", "tau_acting_rms")

    def row(self) -> dict[str, float]:
        """Flat ``{name: value}``: scalars, and ``name_1, name_2, ...`` per axis or joint
        (``u_peak`` and ``kappa_peak`` also as their largest component)."""
        out: dict[str, float] = {}
        for name in self.ROW_FIELDS:
            v = np.asarray(getattr(self, name), dtype=float)
            if v.ndim == 0:
                out[name] = float(v)
            else:
                if name in ("u_peak", "kappa_peak", "kappa_e_peak", "tau_servo_peak", "tau_acting_peak"):
                    out[name] = float(v.max()) if v.size else 0.0
                for i, x in enumerate(v.ravel()):
                    out[f"{name}_{i + 1}"] = float(x)
        out["margin_min"] = self.margin_min
        return out


def metrics_of(figures: np.ndarray, lay: R.Layout, period: float) -> Metrics:
    """``Metrics`` from one run's running figures ``(W,)``."""
    def get(name: str) -> np.ndarray:
        return np.asarray(figures[lay.slice(name)], dtype=float).copy()

    rows = int(get("rows")[0])
    first = get("first_crossing")
    max_ratio = get("max_ratio")
    div = max(rows, 1)
    tail = int(get("tail_rows")[0])
    rms_tail = np.sqrt(get("sumsq_e_tail") / tail) if tail else np.full_like(first, np.nan)
    return Metrics(
        steps=rows, period=period,
        max_abs_e=get("max_abs_e"), rms_e=np.sqrt(get("sumsq_e") / div), final_e=get("final_e"), rms_e_tail=rms_tail,
        max_ratio=max_ratio, margin=1.0 - max_ratio,
        first_crossing=np.where(first >= 0, first * period, np.nan),
        u_peak=get("u_peak"), u_rms=np.sqrt(get("sumsq_u") / div), effort=float(period * get("sumsq_u_norm")[0]),
        kappa_peak=get("kappa_peak"),
        time_near_bound=period * get("near"), time_near_any=float(period * get("near_any")[0]),
        time_measured_at_pole=float(period * get("at_pole")[0]),
        phi_final=get("phi_final"),
        v_max_rise=float(get("v_max_rise")[0]) if rows >= 2 else float("nan"),
        feedback_effort=float(period * get("sumsq_u_feedback")[0]),
        kappa_e_peak=get("kappa_e_peak"),
        chatter=float(np.sqrt(get("sumsq_du")[0] / max(rows - 1, 1))),
        tau_servo_peak=get("tau_servo_peak"), tau_servo_rms=np.sqrt(get("sumsq_tau_servo") / div),
        tau_acting_peak=get("tau_acting_peak"), tau_acting_rms=np.sqrt(get("sumsq_tau_acting") / div),
    )


class StepLog:
    """A run's recorded steps in memory: one attribute per field of ``simulation.record.STEP_FIELDS``
    (``t (N,)``, ``q (N, n)``, ...), ``count`` rows; ``column(name)``, ``columns()``."""

    def __init__(self, blocks: Sequence[dict[str, np.ndarray]], widths: dict[str, int]):
        self.count = sum(len(b["t"]) for b in blocks)
        self._columns = {
            f.name: np.concatenate([b[f.name] for b in blocks]) if blocks
            else np.zeros((0,) if f.size == "1" else (0, widths[f.name]))
            for f in R.STEP_FIELDS
        }

    def __getattr__(self, name: str) -> np.ndarray:
        columns = self.__dict__.get("_columns", {})
        if name in columns:
            return columns[name]
        raise AttributeError(f"StepLog has no field {name!r} (fields: {', '.join(R.STEP_NAMES)})")

    def column(self, name: str) -> np.ndarray:
        return self._columns[name]

    def columns(self) -> dict[str, np.ndarray]:
        return dict(self._columns)


@dataclass
class RunResult:
    """The outcome of a run.

    Attributes:
      setup: what was fixed before the first step (scenario, arm, kinematics).
      status: ``completed`` (every step run), ``stopped`` (by the scenario's rule or a fault)
        or ``interrupted`` (a signal, ``signum``).
      message: why it ended, in words; reason: the kind of the event that stopped it ("" if none).
      events: the run's events, the first ``simulation.engine.EVENTS_KEPT`` of them (and the
        ``interrupted`` one); empty for runs of a sweep. ``event_counts`` counts every event
        by kind, ``event_total`` in all (the sinks received each one).
      metrics: its figures, over every control step; log: its recorded steps (when asked for;
        every ``scenario.record_every``-th step); wall_time [s] of the steps (not of
        ``loop_ready``: the loop compiled, or loaded from the cache, before the first step).
    """

    setup: RunSetup
    status: str
    message: str
    reason: str
    events: list[Event]
    event_counts: dict[str, int]
    metrics: Metrics
    wall_time: float
    log: Optional[StepLog] = None
    signum: Optional[int] = None
    loop_ready: LoopReady = LoopReady(0.0, False)

    @property
    def success(self) -> bool:
        return self.status == "completed"

    @property
    def scenario(self) -> Any:
        return self.setup.scenario

    @property
    def steps(self) -> int:
        return self.metrics.steps

    @property
    def event_total(self) -> int:
        """Every event of the run, kept in ``events`` or not."""
        return sum(self.event_counts.values())

    def kept_log(self) -> StepLog:
        """The step log (the run must have been made with ``keep_log=True``)."""
        if self.log is None:
            raise ValueError(f"run {self.scenario.name} kept no step log (run it with keep_log=True)")
        return self.log
