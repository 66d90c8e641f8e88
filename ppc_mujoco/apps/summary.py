"""The summary printed after a run: how the true error compared with the bounds active at
each step, where the estimates ended, the effort and margin, how fast it ran. Everything is
read from the run's figures (``simulation.results.Metrics``), which the loop keeps as it goes."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..arm.servo_check import force_limits
from ..simulation.results import NEAR_BOUND, Metrics, RunResult

__all__ = ["format_summary", "format_metrics"]


def _against(x: float, edge: float, sign: str = "", digits: int = 3) -> str:
    """``x`` with ``digits`` decimals, or as many more as it takes (up to 9) not to print the
    ``edge`` it is not: a held bound at max/Delta 0.99996 is not shown as 1.000, nor its
    margin as +0.000."""
    x = float(x)
    text = f"{x:{sign}.{digits}f}"
    while digits < 9 and x != edge and float(text) == edge:
        digits += 1
        text = f"{x:{sign}.{digits}f}"
    return text


def format_summary(result: RunResult, outputs: Sequence[str] = ()) -> str:
    m = result.metrics
    sc = result.scenario
    rate = m.steps / result.wall_time if result.wall_time > 0 else float("nan")
    bounds = sc.bounds
    lines = [
        f"{sc.name}: {sc.controller_name} controller, {sc.engine} engine: {result.status} "
        f"({m.steps} steps, {sc.control_period * m.steps:.3f} s simulated, {result.wall_time:.2f} s wall, "
        f"{rate:,.0f} steps/s)",
        *([f"  (before the first step, the control loop was compiled in {result.loop_ready.seconds:.1f} s: "
           "once, later runs load it from the cache)"] if result.loop_ready.compiled else []),
        "",
        f"  {'axis':<5}{'max|e| [m]':>12}{'Delta [m]':>11}{'max/Delta':>11}{'bound':>8}{'first crossing':>16}"
        f"{'RMS e [m]':>12}{'final e [m]':>13}",
    ]
    for i in range(len(bounds.rho0)):
        fc = "-" if np.isnan(m.first_crossing[i]) else f"{m.first_crossing[i]:.3f} s"
        lines.append(
            f"  e{i + 1:<4}{m.max_abs_e[i]:>12.5f}{bounds.rho0[i]:>11.4g} {_against(m.max_ratio[i], 1.0):>10}"
            f"{'held' if m.held[i] else 'LEFT':>8}{fc:>16}{m.rms_e[i]:>12.2e}{m.final_e[i]:>13.2e}"
        )
    if bounds.time_varying or not bounds.symmetric:
        lines += ["", f"  bounds: {bounds.describe()}; Delta column = rho(0), max/Delta = max of e_i / its bound at that step"]
    names = result.setup.param_names
    if len(m.phi_final) and len(names):
        phi0 = getattr(sc.controller_params, "phi_hat0", None)
        wide = max([7, *(len(name) for name in names)])  # a base parameter's name can be long (L3+h4+0.5*h5)
        lines += ["", f"  {'param':<{wide}}{'phi_hat(0)':>11}{'final':>10}{'true':>10}{'error':>10}"]
        for j, name in enumerate(names):
            true = result.setup.phi_true[j]
            start = f"{phi0[j]:>10.4f}" if phi0 is not None else f"{'-':>10}"
            lines.append(f"  {name:<{wide}} {start} {m.phi_final[j]:>9.4f} {true:>9.4f} {m.phi_final[j] - true:>+9.4f}")
    at_limit = [f"'{name}' (peak {peak:.4g} N m)" for name, peak, limit in
                zip(result.setup.arm.joint_names, m.tau_acting_peak, force_limits(result.setup.arm))
                if np.isfinite(limit) and peak >= limit * (1 - 1e-9)]
    if at_limit and sc.engine == "mujoco":
        lines += ["", f"  servo force limit reached at joint{'s' if len(at_limit) > 1 else ''} {', '.join(at_limit)}: "
                  "the joint could not follow u there"]
    if result.setup.warnings:
        lines += ["", "  warnings (before the run):"] + [f"    {w}" for w in result.setup.warnings]
    if result.setup.unidentifiable:
        lines += ["", "  not estimated:"] + [f"    {note}" for note in result.setup.unidentifiable]
    if result.setup.notes:
        lines += ["", "  model (as run):"] + [f"    {note}" for note in result.setup.notes]
    lines += ["", *format_metrics(m, sensing=sc.sensing is not None)]
    if result.events:
        counts = result.event_counts
        lines += ["", f"  events ({result.event_total}: {', '.join(f'{n} {k}' for k, n in counts.items())}):"]
        shown = result.events[:8]
        lines += [f"    t = {ev.t:8.3f} s  {ev.kind:<16} {ev.message}" for ev in shown]
        if result.event_total > len(shown):
            lines.append(f"    ... {result.event_total - len(shown)} more (see /ppc/events in the MCAP)")
    every = sc.record_every
    if every > 1:
        kept = -(-m.steps // every)
        lines += ["", f"  recorded 1 control step in {every} ({kept} of {m.steps}, one every {every * sc.control_period:g} s); "
                      "the figures above cover every step"]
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
        f"  margin: min 1 - max|e|/bound {_against(m.margin_min, 0.0, '+')} ({', '.join(_against(x, 0.0, '+') for x in m.margin)}), "
        f"time with |e| >= {NEAR_BOUND:.0%} of its bound {_vec(m.time_near_bound, '.3f')} s",
    ]
    if sensing:
        lines.append(f"  sensing: the measured |e| was at the barrier's pole (>= its bound) for {float(m.time_measured_at_pole):.3f} s")
    return lines
