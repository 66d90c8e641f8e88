"""The summary printed after a run: how the (true) error compared with the bounds, where
the estimates ended, the effort and margin (``ppc_mujoco.metrics``), how fast it ran."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .engines import RunResult
from .metrics import NEAR_BOUND, Metrics, run_metrics

__all__ = ["Summary", "summarize", "format_summary", "format_metrics"]


@dataclass(frozen=True)
class Summary:
    """Per-axis figures ``(m,)`` and per-parameter ``(p,)``; times in seconds."""

    max_abs_e: np.ndarray
    delta: np.ndarray
    held: np.ndarray
    first_crossing: list[float | None]
    rms_e: np.ndarray
    final_e: np.ndarray
    phi_final: np.ndarray
    phi_true: np.ndarray
    steps: int
    steps_per_second: float
    max_ratio: np.ndarray = None  # (m,) max over steps of e_i / (its active bound)
    metrics: Metrics | None = None


def summarize(result: RunResult) -> Summary:
    log = result.log
    e = log.column("e_true")
    delta = result.scenario.delta
    if len(e) == 0:
        e = np.zeros((0, len(delta)))
    abs_e = np.abs(e)
    ctx = result.context
    upper = ctx.upper[: len(e)] if ctx.upper is not None else np.broadcast_to(delta, e.shape)
    lower = ctx.lower[: len(e)] if ctx.lower is not None else upper
    ratio = np.where(e >= 0, e / upper, -e / lower)
    first = []
    for i in range(len(delta)):
        hits = np.flatnonzero(ratio[:, i] >= 1.0)
        first.append(float(log.t[hits[0]]) if hits.size else None)
    phi = log.column("phi_hat")
    return Summary(
        max_abs_e=abs_e.max(axis=0) if len(e) else np.zeros(len(delta)),
        delta=delta,
        held=np.array([f is None for f in first]),
        first_crossing=first,
        rms_e=np.sqrt(np.mean(e**2, axis=0)) if len(e) else np.zeros(len(delta)),
        final_e=e[-1] if len(e) else np.zeros(len(delta)),
        phi_final=phi[-1] if len(phi) else np.zeros(0),
        phi_true=result.context.phi_true,
        steps=log.count,
        steps_per_second=log.count / result.wall_time if result.wall_time > 0 else float("nan"),
        max_ratio=ratio.max(axis=0) if len(e) else np.zeros(len(delta)),
        metrics=run_metrics(log.columns(), delta, result.scenario.control_period),
    )


def format_summary(result: RunResult, outputs: list[str] = ()) -> str:
    s = summarize(result)
    sc = result.scenario
    lines = [
        f"{sc.name}: {sc.controller_name} controller, {sc.engine} engine: {result.status} "
        f"({s.steps} steps, {sc.control_period * s.steps:.3f} s simulated, {result.wall_time:.2f} s wall, "
        f"{s.steps_per_second:,.0f} steps/s)",
        "",
        f"  {'axis':<5}{'max|e| [m]':>12}{'Delta [m]':>11}{'max/Delta':>11}{'bound':>8}{'first crossing':>16}{'RMS e [m]':>12}{'final e [m]':>13}",
    ]
    for i in range(len(s.delta)):
        fc = "-" if s.first_crossing[i] is None else f"{s.first_crossing[i]:.3f} s"
        lines.append(
            f"  e{i + 1:<4}{s.max_abs_e[i]:>12.5f}{s.delta[i]:>11.4g}{s.max_ratio[i]:>11.3f}"
            f"{'held' if s.held[i] else 'LEFT':>8}{fc:>16}{s.rms_e[i]:>12.2e}{s.final_e[i]:>13.2e}"
        )
    bounds = sc.performance
    if bounds.time_varying or not bounds.symmetric:
        lines += ["", f"  bounds: {bounds.describe()}; Delta column = rho(0), max/Delta = max of e_i / its bound at that step"]
    names = result.context.param_names
    if len(s.phi_final) and len(names):
        lines += ["", f"  {'param':<7}{'phi_hat(0)':>11}{'final':>10}{'true':>10}{'error':>10}"]
        phi0 = result.log.phi_hat[0] if result.log.count else s.phi_final
        for j, name in enumerate(names):
            lines.append(
                f"  {name:<7} {phi0[j]:>10.4f} {s.phi_final[j]:>9.4f} {s.phi_true[j]:>9.4f} {s.phi_final[j] - s.phi_true[j]:>+9.4f}"
            )
    if result.context.unidentifiable:
        lines += ["", "  not estimated:"] + [f"    {note}" for note in result.context.unidentifiable]
    lines += ["", *format_metrics(s.metrics, sensing=result.scenario.sensing is not None)]
    if result.events:
        counts: dict[str, int] = {}
        for ev in result.events:
            counts[ev.kind] = counts.get(ev.kind, 0) + 1
        lines += ["", f"  events ({len(result.events)}: {', '.join(f'{n} {k}' for k, n in counts.items())}):"]
        shown = result.events[:8]
        lines += [f"    t = {ev.t:8.3f} s  {ev.kind:<16} {ev.message}" for ev in shown]
        if len(result.events) > len(shown):
            lines.append(f"    ... {len(result.events) - len(shown)} more (see /ppc/events in the MCAP)")
    if outputs:
        lines += ["", "  wrote " + ", ".join(outputs)]
    return "\n".join(lines)


def _vec(v: np.ndarray, fmt: str) -> str:
    return "(" + ", ".join(format(float(x), fmt) for x in np.ravel(v)) + ")"


def format_metrics(m: Metrics, *, sensing: bool = False) -> list[str]:
    """Two lines (three with sensing): effort, then margin."""
    lines = [
        f"  effort: peak |u| {_vec(m.u_peak, '.4g')} rad/s, RMS u {_vec(m.u_rms, '.4g')} rad/s, "
        f"int |u|^2 dt {float(m.effort):.4g} rad^2/s, peak kappa {_vec(m.kappa_peak, '.4g')} 1/s",
        f"  margin: min 1 - max|e|/Delta {float(m.margin_min):+.3f} {_vec(m.margin, '+.3f')}, "
        f"time with |e| >= {NEAR_BOUND:.0%} Delta {_vec(m.time_near_bound, '.3f')} s",
    ]
    if sensing:
        lines.append(f"  sensing: the measured |e| was at the barrier's pole (>= Delta) for {float(m.time_measured_at_pole):.3f} s")
    return lines
