"""The studies' figures, drawn from their rows (and, for a time trace, one run of the paper's
start made again with its log), in the package's one figure style (``apps.style``).

Every axis names its quantity and unit; every legend lists every series; thresholds are
empirical distribution functions (ECDF: the fraction of draws whose threshold is at or
below a value), rates are bars with their 95 % Wilson interval.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..simulation.engine import simulate
from ..spec.study import RateBlock, ThresholdBlock
from .study_data import KNOBS, quantiles, rate_of
from .style import BLUE, GREY, ORANGE, PAGE_WIDTH, RED, SERIES, figure, law_colour, law_marker, plain_log, save, styled

__all__ = ["draw_study", "FIGURES"]


# -- pieces -------------------------------------------------------------------------------

def ecdf(ax, values: Sequence[float], *, label: str, colour: str, ls: Any = "-", factor: float = 1.0,
         falling: bool = False, show_n: bool = True) -> None:
    """The fraction of draws that break at each level: the empirical distribution of the
    thresholds ``values`` (a knob that breaks as it rises: ``P(x* ≤ x)``), or its complement
    for a knob that breaks as it falls (servo gain, torque limit: ``P(x* ≥ x)``). inf: beyond
    the range (the curve stays below 1)."""
    v = np.asarray([x for x in values if not math.isnan(x)], dtype=float)
    n = len(v)
    finite = np.sort(v[np.isfinite(v)]) * factor
    if n == 0 or finite.size == 0:
        return
    if falling:  # P(x* >= x): 1 at the lowest thresholds, falling as x rises past them
        y = (finite.size - np.arange(finite.size)) / n
        ax.step(np.concatenate([finite, [finite[-1]]]), np.concatenate([y, [0.0]]), where="post", color=colour, ls=ls,
                label=f"{label} (n = {n})" if show_n else label)
        return
    y = np.arange(1, finite.size + 1) / n
    ax.step(np.concatenate([[finite[0]], finite]), np.concatenate([[0.0], y]), where="post", color=colour, ls=ls,
            label=f"{label} (n = {n})" if show_n else label)


def rate_bars(ax, entries: Sequence[tuple[str, dict]], *, title: str) -> None:
    """Horizontal bars of P(break) [%] with the Wilson interval, one per ``(label, rate_of(...))``."""
    ys = np.arange(len(entries))[::-1]
    for y, (label, s) in zip(ys, entries):
        p, (lo, hi) = 100 * s["p"], s["ci"]
        ax.barh(y, p, height=0.7, color=law_colour(label), alpha=0.85)
        ax.errorbar(p, y, xerr=[[max(p - 100 * lo, 0.0)], [max(100 * hi - p, 0.0)]], fmt="none", ecolor="k", elinewidth=0.6, capsize=2)
        ax.text(min(100 * hi + 1.5, 101), y, f"{s['broken']}/{s['n']}", va="center", fontsize=6)
    ax.set_yticks(ys, [label for label, _ in entries], fontsize=6)
    ax.set_xlim(0, 115)
    ax.set_xlabel("P(break) [%] (bar), 95 % Wilson interval (line)")
    ax.set_title(title)
    ax.grid(axis="y", visible=False)


def _rate_entries(rows: Sequence[dict], laws: Sequence[str], **where: Any) -> list[tuple[str, dict]]:
    out = []
    for law in laws:
        rs = [r for r in rows if r["law"] == law and all(r.get(k) == v for k, v in where.items())]
        if rs:
            out.append((law, rate_of(rs)))
    return out


def _threshold_values(rows: Sequence[dict], condition: str) -> list[float]:
    """First broken value per draw (inf: holds at the highest level; a draw broken at the
    lowest level counts at the lowest)."""
    return [r["broken_value"] if r["where"] != "above" else math.inf for r in rows if r["condition"] == condition]


def _paper_line(ax, rows: Sequence[dict], condition: str, *, label: str, colour: str, factor: float = 1.0,
                unit: str = "") -> None:
    """A vertical line at the threshold of the paper's own start (condition with draw -1),
    its value (times ``factor``, in ``unit``) in the legend."""
    values = [v for v in _threshold_values(rows, condition) if math.isfinite(v)]
    if values:
        # a marker on the top edge, not a line across the data: a threshold shared with a
        # distribution's step would hide it
        ax.plot([values[0] * factor], [1.0], marker="v", ms=6, color=colour, ls="none", clip_on=False, zorder=5,
                transform=ax.get_xaxis_transform(),
                label=f"{label} = {values[0] * factor:.4g}{' ' + unit if unit else ''}")


def _finish(fig, path: Path) -> Path:
    save(fig, path)
    return path


# -- the studies --------------------------------------------------------------------------

def _control_period(sf, runner, tables, path: Path) -> Path:
    th = tables["period"]
    fig, axes = figure(2, 2, width=PAGE_WIDTH, row_height=2.5)
    block = next(b for b in sf.blocks if b.name == "period")
    styles = {"ppc, kinematic engine": (RED, "-"), "ppc, MuJoCo (first 10 draws)": (BLUE, "--")}
    ax = axes[0, 0]
    for label, (colour, ls) in styles.items():
        ecdf(ax, _threshold_values(th, label), label=label, colour=colour, ls=ls, factor=1e3)
    paired = {r["draw"] for r in th if r["condition"] == "ppc, MuJoCo (first 10 draws)"}
    ecdf(ax, _threshold_values([r for r in th if r["draw"] in paired], "ppc, kinematic engine"),
         label="kinematic, the same 10 draws", colour=RED, ls=":", factor=1e3)
    _paper_line(ax, th, "paper start, MuJoCo", label="paper start, MuJoCo: T*", colour=BLUE, factor=1e3, unit="ms")
    _paper_line(ax, th, "paper start, kinematic", label="paper start, kinematic: T*", colour=RED, factor=1e3,
                unit="ms")
    ax.set(xlabel="control period T [ms]", ylabel="fraction of draws broken at T (T* ≤ T)",
           title="(a) first failure T* over starts, paper gains")
    ax.legend(loc="center left", bbox_to_anchor=(0.0, 0.7), fontsize=6)
    ax = axes[0, 1]
    others = [c.label for c in block.conditions if c.label not in styles and c.start == "draws" and "MuJoCo" not in c.label]
    colours = [SERIES[0], ORANGE, SERIES[2], SERIES[3], GREY, RED]
    ecdf(ax, _threshold_values(th, "ppc, kinematic engine"), label="Γ = 30, k = 1 (the paper's)", colour="k", factor=1e3)
    for i, label in enumerate(others):
        ecdf(ax, _threshold_values(th, label), label=label, colour=colours[i % len(colours)], ls=["-", "--", ":", "-."][i % 4],
             factor=1e3)
    ax.set(xscale="log", xlabel="control period T [ms] (kinematic engine)", ylabel="fraction of draws broken at T",
           title="(b) first failure T* over starts, other gains")
    plain_log(ax)
    ax.legend(loc="upper left", fontsize=6)
    rates = tables.get("period_rates", [])
    rate_block = next((b for b in sf.blocks if b.name == "period_rates"), None)
    ax = axes[1, 0]
    if rate_block is not None and rate_block.at:
        knob, level = rate_block.at[0]
        value = KNOBS[knob].show(KNOBS[knob].value(level, runner.values))
        rate_bars(ax, _rate_entries(rates, rate_block.laws, knob=knob, level=level), title=f"(c) every law at T = {value}")
    ax = axes[1, 1]
    for label, (colour, _) in styles.items():
        rs = [r for r in th if r["condition"] == label and r["where"] == "inside"]
        bound = np.array([min(r["t_barrier"], r["t_adaptation"]) for r in rs]) * 1e3
        measured = np.array([r["broken_value"] for r in rs]) * 1e3
        jitter = 1 + 0.03 * (np.random.default_rng(0).random(len(rs)) - 0.5)  # separates equal integer T*
        ax.scatter(bound, measured * jitter, s=7, marker="o" if "MuJoCo" in label else "^", facecolors="none",
                   edgecolors=colour, linewidths=0.5, label=f"{label} (n = {len(rs)})")
    ax.set(xscale="log", yscale="log")
    lo = min(ax.get_xlim()[0], ax.get_ylim()[0])
    hi = max(ax.get_xlim()[1], ax.get_ylim()[1])
    ax.plot([lo, hi], [lo, hi], color="k", lw=0.8, label="T* = estimate")
    ax.set(xlim=(lo, hi), ylim=(lo, hi), xlabel="estimate min(T_barrier, T_adaptation) [ms] (not a bound)",
           ylabel="first failure T* [ms] (±1.5 % jitter)", title="(d) sampled-data estimates against the first failure")
    plain_log(ax, "x")
    plain_log(ax, "y")
    ax.legend(loc="lower right", fontsize=6)
    return _finish(fig, path)


def _servo(sf, runner, tables, path: Path) -> Path:
    fig, axes = figure(2, 2, width=PAGE_WIDTH, row_height=2.5)
    ax = axes[0, 0]
    ecdf(ax, _threshold_values(tables["kv"], "ppc"), label="ppc, over starts", colour=BLUE, falling=True)
    _paper_line(ax, tables["kv"], "paper start", label="paper start: kv*/nominal", colour=RED)
    ax.set(xscale="log", xlabel="servo gain kv / nominal (2000, 600 N m s/rad)",
           ylabel="fraction of draws broken at kv (kv* ≥ kv)", title="(a) servo-gain threshold kv*")
    plain_log(ax)
    ax.legend(loc="upper right")
    ax = axes[0, 1]
    tq = tables["torque"]
    ecdf(ax, _threshold_values(tq, "ppc"), label="ppc: broken at ±τ_max, P(τ* ≥ τ_max)", colour=BLUE, falling=True)
    _paper_line(ax, tq, "paper start", label="paper start: τ*", colour=RED, unit="N m")
    rs = [r for r in tq if r["condition"] == "ppc"]
    ecdf(ax, [max(r["base_tau_acting_peak_1"], r["base_tau_acting_peak_2"]) for r in rs],
         label="peak |τ_acting|, no limit: P(≤)", colour=ORANGE, ls="--")
    ecdf(ax, [max(r["base_tau_acting_rms_1"], r["base_tau_acting_rms_2"]) for r in rs],
         label="RMS τ_acting, no limit: P(≤)", colour=SERIES[2], ls=":")
    ax.set(xscale="log", xlabel="torque [N m] (the larger joint's)", ylabel="fraction of draws",
           title="(b) torque-limit threshold τ* and the force that acts")
    plain_log(ax)
    ax.legend(loc="center", bbox_to_anchor=(0.6, 0.55), fontsize=5.5)
    groups = [(tables[name], next(b for b in sf.blocks if b.name == name)) for name in ("kv_rates", "torque_rates")]
    _grouped_bars(axes[1, 0], groups, runner, title="(c) the laws at one kv and at one τ_max")
    ax = axes[1, 1]
    pts = [r for r in tables["kv_points"] if r["run"].startswith("kv ")]
    scale = np.array([float(r["run"].split()[1]) for r in pts])
    order = np.argsort(scale)
    for i, (col, name) in enumerate((("rms_e_1", "RMS e1 (whole run)"), ("rms_e_2", "RMS e2 (whole run)"))):
        ax.plot(scale[order], [1e3 * pts[j][col] for j in order], "-o", color=SERIES[i], ms=3, label=name + " [mm]")
    for i, col in enumerate(("phi_err_1", "phi_err_2")):
        ax.plot(scale[order], [1e3 * abs(pts[j][col]) for j in order], ":s", color=SERIES[i], ms=3, mfc="none",
                label=f"|φ̂{i + 1} − φ{i + 1}| at 20 s [mm]")
    ax.set(xscale="log", yscale="log", xlabel="servo gain kv / nominal (2000, 600 N m s/rad)", ylabel="[mm]",
           title="(d) the paper's start (20 s): error and estimate drift")
    plain_log(ax, "x")
    plain_log(ax, "y")
    ax.legend(loc="upper right", fontsize=6)
    return _finish(fig, path)


def _grouped_bars(ax, groups: Sequence[tuple[Sequence[dict], Any]], runner, *, title: str) -> None:
    """P(break) of every law at each level of each ``(rows, rate block)``: one row of bars per
    law, one bar per level (solid: the first level, hatched: the second)."""
    levels = [(rows, block, knob, level) for rows, block in groups for knob, level in block.at]
    laws = list(dict.fromkeys(law for _, block in groups for law in block.laws))
    height = 0.8 / len(levels)
    for g, (rows, block, knob, level) in enumerate(levels):
        value = KNOBS[knob].show(KNOBS[knob].value(level, runner.values))
        first = True
        for law, s in _rate_entries(rows, block.laws, knob=knob, level=level):
            j = laws.index(law)
            y = (len(laws) - 1 - j) + (len(levels) - 1 - g) * height - 0.4 + height / 2
            p, (lo, hi) = 100 * s["p"], s["ci"]
            ax.barh(y, p, height=height * 0.9, color=law_colour(law), alpha=0.9 if g == 0 else 0.45,
                    hatch=None if g == 0 else "////", edgecolor="white" if g == 0 else law_colour(law), linewidth=0.3,
                    label=f"{KNOBS[knob].name} = {value}" if first else None)
            first = False
            ax.errorbar(p, y, xerr=[[max(p - 100 * lo, 0.0)], [max(100 * hi - p, 0.0)]], fmt="none", ecolor="k",
                        elinewidth=0.5, capsize=1.5)
            ax.text(min(100 * hi + 1.5, 101), y, f"{s['broken']}/{s['n']}", va="center", fontsize=5)
    ax.set_yticks(np.arange(len(laws))[::-1], laws, fontsize=6)
    ax.set_xlim(0, 118)
    ax.set_xlabel("P(break) [%] (bar), 95 % Wilson interval (line)")
    ax.set_title(title)
    ax.grid(axis="y", visible=False)
    ax.legend(loc="upper center", bbox_to_anchor=(0.35, -0.2), ncols=len(levels), fontsize=6)


def _camera(sf, runner, tables, path: Path) -> Path:
    fig, axes = figure(2, 2, width=PAGE_WIDTH, row_height=2.5)
    ax = axes[0, 0]
    block = next(b for b in sf.blocks if b.name == "noise")
    colours = [RED, BLUE, "k", ORANGE, SERIES[2]]
    for i, cond in enumerate(block.conditions):
        short = cond.label.replace("no latency, MuJoCo (first 10 draws)", "MuJoCo, 10 draws")  # the legend fits left of the curves
        ecdf(ax, _threshold_values(tables["noise"], cond.label), label=short, colour=colours[i % 5],
             ls=["-", "--", ":", "-.", (0, (3, 1, 1, 1))][i % 5], factor=1e3)
    ax.set(xscale="log", xlabel="camera noise σ [mm] (both axes)", ylabel="fraction of draws broken at σ (σ* ≤ σ)",
           title="(a) noise threshold σ*, with and without latency")
    plain_log(ax)
    ax.legend(loc="upper left", fontsize=5.5, handlelength=1.6)
    ax = axes[0, 1]
    ecdf(ax, _threshold_values(tables["latency"], "ppc"), label="ppc, kinematic engine", colour=RED, factor=1e3)
    ecdf(ax, _threshold_values(tables["latency"], "ppc, MuJoCo (first 10 draws)"), label="ppc, MuJoCo (first 10 draws)",
         colour=BLUE, ls="--", factor=1e3)
    kin, muj = (_threshold_values(tables["latency"], c) for c in ("paper start", "paper start, MuJoCo"))
    if kin == muj:  # one line for both engines (two would hide each other)
        _paper_line(ax, tables["latency"], "paper start", label="paper start, both engines: latency*", colour="k",
                    factor=1e3, unit="ms")
    else:
        _paper_line(ax, tables["latency"], "paper start", label="paper start, kinematic: latency*", colour=RED,
                    factor=1e3, unit="ms")
        _paper_line(ax, tables["latency"], "paper start, MuJoCo", label="paper start, MuJoCo: latency*", colour=BLUE,
                    factor=1e3, unit="ms")
    ax.set(xlabel="camera latency [ms]", ylabel="fraction of draws broken at the latency",
           title="(b) latency threshold (no noise)")
    ax.legend(loc="upper left", fontsize=6)
    rate_block = next(b for b in sf.blocks if b.name == "camera_rates")
    _grouped_bars(axes[1, 0], [(tables["camera_rates"], rate_block)], runner, title="(c) every law at one σ and one latency")
    _pole_trace(axes[1, 1], sf, runner, rate_block)
    return _finish(fig, path)


def _pole_trace(ax, sf, runner, rate_block) -> None:
    """The paper's start under the rates' noise: the first seed whose run breaks, near its crossing."""
    knob, level = next((k, lv) for k, lv in rate_block.at if k == "noise")
    seed = None
    for _ in range(6):  # the rates' noise level, else 4 levels (+41 %) higher, until a seed of 100 breaks
        keys = KNOBS[knob].keys(level, runner.values)
        tries = runner.run([{**keys, "sensing.seed": s} for s in range(100)], label="trace: seeds")
        broken = [s for s, r in enumerate(tries) if r.status != "completed" or not np.all(r.metrics.held)]
        if broken:
            seed = broken[0]
            break
        level += 4
    if seed is None:
        ax.text(0.5, 0.5, "no seed of 100 broke", transform=ax.transAxes, ha="center")
        return
    r = _with_log(runner, {**keys, "sensing.seed": seed})
    log = r.kept_log()
    t, e, e_true, kappa = log.column("t"), log.column("e"), log.column("e_true"), log.column("kappa")
    delta = r.scenario.bounds.rho0
    axis = int(np.argmax(r.metrics.max_ratio))
    hit = np.flatnonzero(np.abs(e_true[:, axis]) >= delta[axis])
    centre = t[hit[0]] if hit.size else t[len(t) // 2]
    w = (t > centre - 0.12) & (t < centre + 0.02)
    d = 1e3 * delta[axis]
    ax.plot(t[w], 1e3 * e[w, axis], color=GREY, lw=0.6, label=f"measured e{axis + 1} (the law's input)")
    ax.plot(t[w], 1e3 * e_true[w, axis], color=BLUE, lw=1.0, label=f"true e{axis + 1}")
    ax.axhline(d, color=RED, lw=0.8, ls="--", label=f"±Δ{axis + 1}")
    ax.axhline(-d, color=RED, lw=0.8, ls="--")
    ax.set_ylim(-1.8 * d, 3.6 * d)  # the top third for the legend
    twin = ax.twinx()
    twin.plot(t[w], kappa[w, axis], color=ORANGE, lw=0.7, label=f"κ{axis + 1} (right)")
    twin.set_yscale("log")
    k_lo, k_hi = float(np.min(kappa[w, axis])), float(np.max(kappa[w, axis]))
    twin.set_ylim(0.5 * k_lo, k_hi * (k_hi / (0.5 * k_lo)) ** 0.5)  # κ in the lower two thirds
    twin.set_ylabel(f"κ{axis + 1} [1/s]")
    twin.grid(False)
    handles = ax.get_legend_handles_labels()
    extra = twin.get_legend_handles_labels()
    ax.legend(handles[0] + extra[0], handles[1] + extra[1], loc="upper left", ncol=2, fontsize=6, frameon=True, framealpha=0.9)
    value = KNOBS[knob].show(KNOBS[knob].value(level, runner.values))
    ax.set(xlabel="time t [s]", ylabel=f"e{axis + 1} [mm]", title=f"(d) paper start, σ = {value}, seed {seed}: the crossing")


def _with_log(runner, overrides: dict, *, duration: float | None = None):
    """One run of the study's scenario with its step log (for a time trace)."""
    return simulate(runner.scenario(overrides, duration=duration))


def _baseline(sf, runner, tables, path: Path) -> Path:
    fig, axes = figure(2, 2, width=PAGE_WIDTH, row_height=2.5)
    block = next(b for b in sf.blocks if b.name == "pareto")
    rows = tables["pareto"]
    # The magnitudes are medians over the held runs: a broken run stops at its crossing, so its
    # chatter and effort cover a shorter run (the rate is over every run).
    for ax, (x, xlabel) in zip(axes[0], (("chatter", "chatter: RMS step change of u [rad/s] (median of held runs)"),
                                         ("feedback_effort", "feedback effort ∫‖u − Ĵ⁻¹ẋ_d‖² dt [rad²/s] (median of held runs)"))):
        pts = []
        for c in block.gains:
            rs = [r for r in rows if r["law"] == "constant_gain" and r["gain_scale"] == c]
            held = [r[x] for r in rs if r["held"]]
            if held:
                pts.append((quantiles(held)[1], 100 * rate_of(rs)["p"], c))
        xs, ys, _cs = zip(*pts)
        ax.plot(xs, ys, "-", color=law_colour("constant_gain"), lw=0.8, marker=law_marker("constant_gain"), mfc="none",
                label="constant gain κ = c k (c marked)")
        for xv, yv, c in pts:
            ax.annotate(f"{c:g}", (xv, yv), textcoords="offset points", xytext=(3, 3), fontsize=5)
        # hollow markers, largest first, so that laws at the same point nest instead of hiding each other
        sizes = np.linspace(8.0, 3.5, max(1, len(block.laws)))
        for law, size in zip(block.laws, sizes):
            rs = [r for r in rows if r["law"] == law]
            held = [r[x] for r in rs if r["held"]]
            if not held:
                continue
            ax.plot(quantiles(held)[1], 100 * rate_of(rs)["p"], law_marker(law), color=law_colour(law),
                    ms=size, mfc="none", mew=1.0, label=law, zorder=3)
        ax.set(xscale="log", xlabel=xlabel, ylabel="P(break) over starts [%]")
        plain_log(ax)
        ax.legend(loc="upper right" if x == "chatter" else "center left", fontsize=5.5)
    axes[0, 0].set_title(f"(a) break rate against noise amplification ({_noise_note(block)})")
    axes[0, 1].set_title("(b) break rate against feedback effort")
    match = tables["match"]
    traces = []
    for r in match:
        if r["run"] != "ppc" and r.get("status") == "no match":
            continue
        over = {} if r["run"] == "ppc" else {"controller.name": "constant_gain", "controller.kappa": [r["kappa_1"], r["kappa_2"]],
                                             "controller.k": None, "controller.kappa_max": None}
        label = "ppc" if r["run"] == "ppc" else f"κ = {r['kappa_1']:.3g}, {r['kappa_2']:.3g} (matched {r['match']})"
        traces.append((label, _with_log(runner, over, duration=4.0)))
    colours = [BLUE, RED, ORANGE, SERIES[2], SERIES[3], GREY]
    logs = [res.kept_log() for _, res in traces]
    ratios = [[np.abs(log.column("e_true")[:, i]) / res.scenario.bounds.rho0[i] for log, (_, res) in zip(logs, traces)]
              for i in range(2)]
    clip = 2.5
    # the bound and the largest ratio in view, up to the clip (a run that leaves the bound is cut there)
    top = min(clip, max(1.2, 1.1 * max(float(np.max(r)) for rs in ratios for r in rs)))
    for i, ax in enumerate(axes[1]):
        for j, ((label, _), log) in enumerate(zip(traces, logs)):
            ax.plot(log.column("t"), ratios[i][j], color=colours[j % 6],
                    lw=0.8, ls="-" if j == 0 else ["--", ":", "-.", (0, (3, 1, 1, 1))][(j - 1) % 4], label=label)
        ax.axhline(1.0, color="k", lw=0.8, label="the bound")
        ax.set(xlim=(0, 4), ylim=(0, top), xlabel="time t [s]",
               ylabel=f"|e{i + 1}| / Δ{i + 1}" + (f" (clipped at {clip:g})" if top == clip else ""),
               title=f"({'cd'[i]}) paper start, axis {i + 1}")
    handles, labels = axes[1, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=3, fontsize=6,
               title="PPC and the constant gains matched to it (20 s runs; first 4 s shown)", title_fontsize=6)
    return _finish(fig, path)


def _noise_note(block) -> str:
    noise = block.set.get("sensing.camera.noise")
    return f"camera noise σ = {1e3 * noise:g} mm" if noise else "no noise"


def _monte_carlo(sf, runner, tables, path: Path) -> Path:
    fig, axes = figure(2, 2, width=PAGE_WIDTH, row_height=2.6)
    block = next(b for b in sf.blocks if b.name == "nominal")
    rows = tables["nominal"]
    rate_bars(axes[0, 0], _rate_entries(rows, block.laws), title="(a) P(break) over starts, nominal scenario")
    ax = axes[0, 1]
    draws = runner.draws(sorted({r["draw"] for r in rows}))
    phi = {d: draws[d]["controller.phi_hat0"] for d in draws}
    ax.scatter([p[0] for p in phi.values()], [p[1] for p in phi.values()], s=2, color=GREY, alpha=0.35, label="every start")
    for law, marker, size in (("bechlioulis_rovithakis", "^", 9), ("constant_gain_peak_kappa", "x", 12), ("ppc", "o", 22)):
        bad = [r["draw"] for r in rows if r["law"] == law and not r["held"]]
        if law in block.laws:
            style = {"color": law_colour(law)} if marker == "x" else {"facecolors": "none", "edgecolors": law_colour(law)}
            ax.scatter([phi[d][0] for d in bad], [phi[d][1] for d in bad], s=size, marker=marker, linewidths=0.7,
                       label=f"{law}: broke ({len(bad)})", **style)
    box = sf.population.phi_hat0
    if box is not None:
        ax.set(xlim=(box[0][0] - 0.02, box[1][0] + 0.02), ylim=(box[0][1] - 0.02, box[1][1] + 0.42))
    ax.set(xlabel="φ̂1(0) [m] (true 0.6)", ylabel="φ̂2(0) [m] (true 0.4)", title="(b) the starts that broke")
    ax.legend(loc="upper center", fontsize=5.5)
    shown = [law for law in ("ppc", "constant_gain_peak_kappa", "bechlioulis_rovithakis", "bechlioulis_rovithakis_k2",
                             "funnel_controller") if law in block.laws]
    ax = axes[1, 0]
    for j, law in enumerate(shown):
        rs = [r for r in rows if r["law"] == law]
        ecdf(ax, [max(r["margin_min"], -0.5) for r in rs], label=law, colour=law_colour(law),
             ls=["-", "--", ":", "-.", "--"][j], show_n=False)
    ax.axvline(0.0, color="k", lw=0.6)
    ax.set(xlabel="margin 1 − max|e|/Δ (< 0: broke; clipped at −0.5)", ylabel="fraction of draws ≤ margin",
           title=f"(c) margin over starts (n = {len({r['draw'] for r in rows})} each)")
    ax.set_xlim(-0.8, 0.9)  # room for the legend left of the curves, above the clipped broken draws
    ax.legend(loc="upper left", fontsize=5.5)
    ax = axes[1, 1]
    for j, law in enumerate(shown):
        times = [r["first_crossing"] for r in rows if r["law"] == law and not r["held"]]
        if times:
            ax.hist(times, bins=np.linspace(0, sf.duration, 31), histtype="step", color=law_colour(law),
                    ls=["-", "--", ":", "-.", "--"][j], label=f"{law} ({len(times)})")
    ax.set(xlabel="first crossing of the bound t [s]", ylabel="broken draws per 0.1 s",
           title=f"(d) when the broken draws left the bound ({sf.duration:g} s runs)")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper right", fontsize=5.5)
    else:
        ax.text(0.5, 0.5, "no draw broke", transform=ax.transAxes, ha="center", va="center")
    return _finish(fig, path)


def _arms(sf, runner, tables, path: Path) -> Path:
    """The other arms: P(break) nominal, the first failure of T, and the bound between samples."""
    fig, axes = figure(2, 2, width=PAGE_WIDTH, row_height=2.5)
    arms = [(prefix, label, colour) for prefix, label, colour in
            (("paper", "two-link (the paper's)", "k"), ("three_dof", "spatial 3-DOF", BLUE), ("redundant", "redundant 3-link", RED))]
    entries = []
    for b in sf.blocks:
        if b.kind == "rate":
            arm = b.name.removesuffix("_nominal")
            entries += [(f"{arm}: {law}", s) for law, s in _rate_entries(tables[b.name], b.laws)]
    rate_bars(axes[0, 0], entries, title="(a) P(break) over starts, nominal (MuJoCo, 1 ms)")
    ax = axes[0, 1]
    for prefix, label, colour in arms:
        rows = tables.get(f"{prefix}_period", [])
        if rows:
            ecdf(ax, _threshold_values(rows, "ppc, kinematic engine"), label=label, colour=colour, factor=1e3)
            ecdf(ax, _threshold_values(rows, "ppc, no κ cap"), label=f"{label}, no κ cap", colour=colour, ls=":", factor=1e3)
            _paper_line(ax, rows, "arm's own start, kinematic", label=f"{label}, own start: T*", colour=colour, factor=1e3,
                        unit="ms")
    ax.set(xlabel="control period T [ms] (kinematic engine)", ylabel="fraction of draws broken at T (T* ≤ T)",
           title="(b) first failure T* over starts")
    ax.set_ylim(-0.02, 2.0)  # the legend above the curves
    ax.set_yticks([0.0, 0.2, 0.4, 0.6, 0.8, 1.0])
    ax.legend(loc="upper left", fontsize=5.5)
    ax = axes[1, 0]
    markers = ["o", "^", "s"]
    lo, hi = 0.6, 1.3  # the runs near the bound; a broken run's ratio at its crossing can be far above it
    off = 0
    for (prefix, label, colour), marker in zip(arms, markers):
        for suffix, engine, filled in (("_between", "kinematic", False), ("_between_mujoco", "MuJoCo", True)):
            rows = tables.get(prefix + suffix, [])
            if rows:
                ax.scatter([r["ratio_samples"] for r in rows], [r["ratio_between"] for r in rows], s=6 if not filled else 4,
                           marker=marker, facecolors=colour if filled else "none", edgecolors=colour, linewidths=0.5,
                           label=f"{label}, {engine} ({len(rows)} runs)")
                off += sum(max(r["ratio_samples"], r["ratio_between"]) > hi for r in rows)
    ax.plot([lo, hi], [lo, hi], color=GREY, lw=0.6, label="between = at the instants")
    ax.axhline(1.0, color="k", lw=0.6, ls="--", label="the bound")
    ax.axvline(1.0, color="k", lw=0.6, ls="--")
    ax.set(xlim=(lo, hi), ylim=(lo, hi), xlabel="largest |e_i|/bound_i at the control instants",
           ylabel="largest |e_i|/bound_i between them",
           title="(c) the between blocks' runs near the bound")
    ax.text(0.98, 0.02, f"{off} broken runs beyond {hi:g} not shown", transform=ax.transAxes, ha="right", va="bottom",
            fontsize=6)
    ax.legend(loc="upper left", fontsize=5.5)
    ax = axes[1, 1]
    for (prefix, label, colour), marker in zip(arms, markers):
        rows = tables.get(f"{prefix}_between", [])
        levels = sorted({r["level"] for r in rows})
        for what, ls in (("instants", "-"), ("motion", "--")):
            share = []
            for level in levels:
                rs = [r for r in rows if r["level"] == level]
                broke = [r for r in rs if not r["held"] or (what == "motion" and not math.isnan(r["dense_first_crossing"]))]
                share.append(100 * len(broke) / len(rs))
            if levels:
                ax.plot([1e3 * rows[[r["level"] for r in rows].index(v)]["value"] for v in levels], share, ls=ls, marker=marker,
                        ms=3, mfc="none", color=colour, label=f"{label}: judged on the {what}")
    ax.set(xlabel="control period T [ms] (kinematic engine)", ylabel="P(break) over the first draws [%]",
           title="(d) broken: at the instants (solid), on the motion (dashed)")
    ax.legend(loc="upper left", fontsize=5.5)
    return _finish(fig, path)


def _sensitivity(sf, runner, tables, path: Path) -> Path:
    fig, axes = figure(2, 2, width=PAGE_WIDTH, row_height=2.6)
    nominal = [b for b in sf.blocks if isinstance(b, RateBlock) and b.laws == ["ppc"]]
    entries = [(f"ppc, {b.name}", rate_of(tables[b.name])) for b in nominal if tables.get(b.name)]
    rate_bars(axes[0, 0], entries, title="(a) ppc, one knob moved\n(MuJoCo; *_kinematic: the kinematic engine)")
    ax = axes[0, 1]
    colours = ["k", *SERIES, RED]  # the reference in black
    for scan in (b for b in sf.blocks if isinstance(b, ThresholdBlock)):
        knob = KNOBS[scan.knob]
        for j, cond in enumerate(scan.conditions):
            ecdf(ax, _threshold_values(tables[scan.name], cond.label), label=cond.label, colour=colours[j % len(colours)],
                 ls=["-", "--", ":"][j // len(colours) % 3], factor=knob.factor)
        ax.set(xlabel=f"first failure: {knob.name} [{knob.unit}]", ylabel="fraction of draws broken at or below",
               title="(b) first failure of T (kinematic), one knob moved", ylim=(0, 1.6), yticks=np.linspace(0, 1, 6))
    ax.legend(loc="upper left", fontsize=5, ncol=2)
    combined = [b for b in sf.blocks if isinstance(b, RateBlock) and b.laws != ["ppc"]]
    for block in combined:
        rows = tables[block.name]
        rate_bars(axes[1, 0], _rate_entries(rows, block.laws), title=f"(c) every law, {block.name} condition (MuJoCo)")
        ax = axes[1, 1]
        shown = [law for law in ("ppc", "constant_gain_peak_kappa", "bechlioulis_rovithakis_k2", "funnel_controller",
                                 "ppc_error_filter") if law in block.laws]
        for j, law in enumerate(shown):
            ecdf(ax, [max(r["margin_min"], -0.5) for r in rows if r["law"] == law], label=law, colour=law_colour(law),
                 ls=["-", "--", ":", "-.", "--"][j])
        ax.axvline(0.0, color="k", lw=0.6)
        ax.set(xlabel="margin 1 − max|e|/Δ to the crossing (≥ −0.5)",
               ylabel="fraction of draws ≤ margin", title=f"(d) margins, {block.name} condition")
        ax.legend(loc="lower right", fontsize=5.5)
    return _finish(fig, path)


FIGURES = {"control_period": _control_period, "servo": _servo, "camera": _camera, "baseline": _baseline,
           "monte_carlo": _monte_carlo, "sensitivity": _sensitivity, "arms": _arms}


#: The blocks, by name, that each figure draws from (a study file that names the figure has them).
FIGURE_BLOCKS: dict[str, tuple[str, ...]] = {
    "control_period": ("period",), "servo": ("kv", "torque", "kv_rates", "torque_rates", "kv_points"),
    "camera": ("noise", "latency", "camera_rates"), "baseline": ("pareto", "match"), "monte_carlo": ("nominal",),
    "sensitivity": (), "arms": (),
}


def missing_blocks(sf) -> list[str]:
    """The blocks the figure of ``sf.study`` draws from that the study file does not have."""
    names = {b.name for b in sf.blocks}
    return [name for name in FIGURE_BLOCKS.get(sf.study, ()) if name not in names]


def draw_study(sf, runner, tables: dict[str, list[dict]], path: Path) -> Path:
    """Draw the figure of study ``sf.study`` into ``path`` (PNG)."""
    with styled():
        return FIGURES[sf.study](sf, runner, tables, Path(path))
