"""Studies: what physics, sensing and sampling do to the paper's guarantee.

``ppc-mujoco study NAME`` reads the study file
``scenarios/studies/NAME.yaml`` (a base scenario, common overrides, the values to try; by
name, from ``./scenarios/studies/`` or the shipped files),
runs the variants one after another with ``ppc_mujoco.variants`` and the ordinary engine,
prints a table and the threshold found, and writes a CSV of one row per run and a
matplotlib figure (``runs/studies/NAME.{csv,png}``; the committed ones, ``recordings/studies/``
and ``docs/figures/``, only through ``golden update --studies``). ``docs/studies.md``
reports the results.

Studies: ``control_period``, ``servo``, ``camera``, ``baseline``, ``monte_carlo``. The
loop over runs is ``run_rows``: one place to hand over to a batched sweep engine.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field

from ..errors import ScenarioError
from ..maths.stats import wilson_interval
from ..simulation.engine import simulate
from ..simulation.prepare import prepare
from ..simulation.results import RunResult
from ..sinks.files import atomic_write
from ..spec import shipped
from ..spec.scenario import Scenario
from ..spec.variants import variant
from .baseline import constant_gain_overrides, match_baseline

__all__ = ["STUDIES", "StudyFile", "StudyResult", "run_study", "run_row", "load_study"]

#: Where a study writes by default, relative to the working directory: ``runs/studies/`` is
#: git-ignored, so a study never rewrites the committed tables (``recordings/studies/``) or
#: figures (``docs/figures/``) unless asked to (``--table``/``--figure``, or
#: ``ppc-mujoco golden update --studies``).
OUT_DIR = Path("runs") / "studies"
#: The committed references a ``golden update --studies`` rewrites.
COMMITTED_TABLE_DIR = Path("recordings") / "studies"
COMMITTED_FIGURE_DIR = Path("docs") / "figures"


class StudyFile(BaseModel):
    """A study file: which scenario, what to change, which values to try."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    study: str = Field(..., description="which analysis: " + ", ".join(["control_period", "servo", "camera", "baseline", "monte_carlo"]))
    description: str = ""
    base: str = Field(..., description="scenario file, relative to this file")
    overrides: dict[str, Any] = Field(default_factory=dict, description="variant keys applied to every run")
    values: dict[str, list[Any]] = Field(default_factory=dict, description="per knob, the values to try")
    engines: list[str] = ["mujoco"]
    samples: int = Field(0, ge=0, description="Monte Carlo samples")
    seed: int = 0
    refine: int = Field(0, ge=0, description="bisection steps to locate a threshold between grid values")


@dataclass
class StudyResult:
    name: str
    rows: list[dict]
    findings: dict[str, Any]
    figure: Optional[Path] = None
    table: Optional[Path] = None
    lines: list[str] = field(default_factory=list)


# -- runs -------------------------------------------------------------------------

def run_row(result: RunResult, **labels) -> dict:
    """One flat row of a run: ``labels``, status, metrics, per-axis max |e|/Δ and tail RMS
    (last quarter of the run), estimate errors; all from the run's figures (no step log)."""
    s = result.scenario
    m = result.metrics
    row = {**labels, "status": result.status, "steps": m.steps, **m.row()}
    for i in range(len(s.bounds.rho0)):
        row[f"ratio_{i + 1}"] = 1.0 - float(m.margin[i])
        row[f"rms_tail_{i + 1}"] = float(m.rms_e_tail[i])
    crossed = m.first_crossing[~np.isnan(m.first_crossing)]
    row["first_crossing"] = float(crossed.min()) if crossed.size else float("nan")
    row["held"] = bool(m.steps and np.all(m.margin > 0) and result.status == "completed")
    for j, name in enumerate(result.setup.param_names):
        row[f"phi_err_{name}"] = float(m.phi_final[j] - result.setup.phi_true[j]) if m.steps else float("nan")
    return row


def run_rows(scenarios: list[tuple[dict, Scenario]], say: Callable[[str], None]) -> list[dict]:
    """Simulate each ``(labels, scenario)``; return their rows (in order)."""
    rows = []
    for labels, sc in scenarios:
        r = simulate(sc, keep_log=False)
        rows.append(run_row(r, **labels))
        say("  " + ", ".join(f"{k}={v}" for k, v in labels.items()) + f": max|e|/Delta "
            f"{max(rows[-1]['ratio_1'], rows[-1]['ratio_2']):.3f} ({r.status})")
    return rows


def _ratio(row: dict) -> float:
    return max(v for k, v in row.items() if k.startswith("ratio_"))


def _threshold(base: Path, make: Callable[[float], dict], held_at: float, broken_at: float, steps: int, *,
               geometric: bool, integer: Optional[float], say) -> tuple[float, float, list[dict]]:
    """Bisect between a value where the bound held and one where it broke; returns
    ``(last held, first broken, rows)``. ``integer``: snap to multiples of it."""
    rows = []
    lo, hi = held_at, broken_at
    for _ in range(steps):
        mid = float(f"{math.sqrt(lo * hi) if geometric else 0.5 * (lo + hi):.6g}")
        if integer:
            mid = float(f"{round(mid / integer) * integer:.9g}")
            if min(abs(mid - lo), abs(mid - hi)) < 0.5 * integer:
                break
        overrides, labels = make(mid)
        row = run_rows([(labels, variant(base, overrides))], say)[0]
        rows.append(row)
        if row["held"]:
            lo = mid
        else:
            hi = mid
    return lo, hi, rows


# -- figures ---------------------------------------------------------------------------

def _plt():
    import matplotlib  # noqa: PLC0415 (matplotlib costs 0.3 s of start-up: imported to draw)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    plt.rcParams.update({"figure.dpi": 110, "font.size": 9, "axes.grid": True, "grid.alpha": 0.3})
    return plt


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    with atomic_write(path, "wb") as f:  # whole or not at all
        fig.savefig(f, format=path.suffix.lstrip(".") or "png")
    return path


def _rows_where(rows, **kw):
    return [r for r in rows if all(r.get(k) == v for k, v in kw.items())]


# -- the studies -------------------------------------------------------------------------

def study_control_period(sf: StudyFile, base: Path, say) -> tuple[list[dict], dict, Callable]:
    periods = sorted(float(v) for v in sf.values["control_period"])
    rows = []
    findings: dict[str, Any] = {}
    for engine in sf.engines:
        grid = [({"engine": engine, "control_period": T}, variant(base, {**sf.overrides, "engine": engine, "control_period": T}))
                for T in periods]
        got = run_rows(grid, say)
        rows += got
        held = [r["control_period"] for r in got if r["held"]]
        broken = [r["control_period"] for r in got if not r["held"]]
        if broken and held and min(broken) > max(p for p in held if p < min(broken)):
            lo = max(p for p in held if p < min(broken))
            dt = variant(base, sf.overrides).timestep

            def make(T, engine=engine):
                return {**sf.overrides, "engine": engine, "control_period": T}, {"engine": engine, "control_period": T}

            lo, hi, extra = _threshold(base, make, lo, min(broken), sf.refine, geometric=False, integer=dt, say=say)
            rows += extra
            findings[engine] = {"last_held": lo, "first_broken": hi}
        else:
            findings[engine] = {"last_held": max(held) if held else None, "first_broken": min(broken) if broken else None}

    def figure(path):
        plt = _plt()
        fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
        for engine, style in zip(sf.engines, ("-o", "--s")):
            rs = sorted(_rows_where(rows, engine=engine), key=lambda r: r["control_period"])
            T = np.array([r["control_period"] for r in rs]) * 1e3
            for i in (1, 2):
                axes[0].plot(T, [r[f"ratio_{i}"] for r in rs], style, ms=3, label=f"{engine}: max|e{i}|/Δ{i}")
            axes[1].plot(T, [r["effort"] for r in rs], style, ms=3, label=f"{engine}")
            f = findings[engine]
            if f["first_broken"]:
                axes[0].axvline(f["first_broken"] * 1e3, color="grey", lw=0.8, ls=style[:-1])
        axes[0].axhline(1.0, color="red", lw=1)
        axes[0].set(xscale="log", yscale="log", xlabel="control period T [ms]", ylabel="max |e_i| / Δ_i",
                    title="bound held below 1 (red)")
        axes[1].set(xscale="log", yscale="log", xlabel="control period T [ms]", ylabel="∫‖u‖² dt [rad²/s]", title="effort")
        axes[0].legend(fontsize=7)
        axes[1].legend(fontsize=7)
        return _save(fig, path)

    return rows, findings, figure


def study_servo(sf: StudyFile, base: Path, say) -> tuple[list[dict], dict, Callable]:
    kv0 = np.array(sf.values.get("kv_nominal", [2000.0, 600.0]), dtype=float)
    scales = sorted((float(s) for s in sf.values["kv_scale"]), reverse=True)
    limits = [float(v) for v in sf.values.get("torque_limit", [])]
    runs = [({"knob": "kv", "kv_scale": s}, variant(base, {**sf.overrides, "physics.kv": (kv0 * s).tolist()})) for s in scales]
    runs += [({"knob": "torque", "torque_limit": lim}, variant(base, {**sf.overrides, "physics.forcerange": [-lim, lim]}))
             for lim in limits]
    runs.append(({"knob": "ideal"}, variant(base, {**sf.overrides, "engine": "kinematic"})))
    rows = run_rows(runs, say)
    findings: dict[str, Any] = {}
    kv_rows = _rows_where(rows, knob="kv")
    held = [r["kv_scale"] for r in kv_rows if r["held"]]
    broken = [r["kv_scale"] for r in kv_rows if not r["held"]]
    if held and broken:
        def make(s):
            return {**sf.overrides, "physics.kv": (kv0 * s).tolist()}, {"knob": "kv", "kv_scale": s}

        lo, hi, extra = _threshold(base, make, min(held), max(broken), sf.refine, geometric=True, integer=None, say=say)
        rows += extra
        findings["kv_scale_last_held"], findings["kv_scale_first_broken"] = lo, hi
        findings["kv_last_held"] = (kv0 * lo).tolist()
    t_rows = _rows_where(rows, knob="torque")
    t_broken = [r["torque_limit"] for r in t_rows if not r["held"]]
    t_held = [r["torque_limit"] for r in t_rows if r["held"]]
    findings["torque_limit_lowest_held"] = min(t_held) if t_held else None
    findings["torque_limit_highest_broken"] = max(t_broken) if t_broken else None

    def figure(path):
        plt = _plt()
        fig, axes = plt.subplots(1, 4, figsize=(15, 3.6))
        ideal = _rows_where(rows, knob="ideal")[0]
        rs = sorted(_rows_where(rows, knob="kv"), key=lambda r: r["kv_scale"])
        s = np.array([r["kv_scale"] for r in rs])
        for i in (1, 2):
            axes[0].plot(s, [r[f"ratio_{i}"] for r in rs], "-o", ms=3, label=f"max|e{i}|/Δ{i}")
            axes[1].plot(s, [r[f"rms_tail_{i}"] * 1e3 for r in rs], "-o", ms=3, label=f"e{i}, kv scaled")
            axes[1].axhline(ideal[f"rms_tail_{i}"] * 1e3, ls=":", color=f"C{i - 1}", lw=1, label=f"e{i}, ideal")
        for name in ("L1", "L2"):
            axes[2].plot(s, [abs(r[f"phi_err_{name}"]) * 1e3 for r in rs], "-o", ms=3, label=f"|φ̂ − φ| {name}")
        axes[0].axhline(1.0, color="red", lw=1)
        axes[0].set(xscale="log", yscale="log", xlabel="kv / kv_nominal (2000, 600 N m s/rad)", ylabel="max |e_i| / Δ_i", title="bound")
        axes[1].set(xscale="log", yscale="log", xlabel="kv / kv_nominal", ylabel="RMS e, last quarter [mm]", title="steady error")
        axes[2].set(xscale="log", yscale="log", xlabel="kv / kv_nominal", ylabel="final estimate error [mm]", title="estimate drift")
        tr = sorted(t_rows, key=lambda r: r["torque_limit"])
        for i in (1, 2):
            axes[3].plot([r["torque_limit"] for r in tr], [r[f"ratio_{i}"] for r in tr], "-o", ms=3, label=f"max|e{i}|/Δ{i}")
        axes[3].axhline(1.0, color="red", lw=1)
        axes[3].set(xscale="log", yscale="log", xlabel="servo torque limit ±τ_max [N m] (nominal kv)",
                    ylabel="max |e_i| / Δ_i", title="torque limit")
        for a in axes:
            a.legend(fontsize=7)
        return _save(fig, path)

    return rows, findings, figure


def study_camera(sf: StudyFile, base: Path, say) -> tuple[list[dict], dict, Callable]:
    noises = [float(v) for v in sf.values.get("noise", [])]
    latencies = [float(v) for v in sf.values.get("latency", [])]
    runs = [({"knob": "noise", "noise": s}, variant(base, {**sf.overrides, "sensing.camera.noise": s})) for s in noises]
    runs += [({"knob": "latency", "latency": d}, variant(base, {**sf.overrides, "sensing.camera.latency": d})) for d in latencies]
    rows = run_rows(runs, say)
    findings: dict[str, Any] = {}
    nr = _rows_where(rows, knob="noise")
    broken = [r["noise"] for r in nr if not r["held"]]
    held = [r["noise"] for r in nr if r["held"] and (not broken or r["noise"] < min(broken))]
    findings["noise_first_broken"] = min(broken) if broken else None
    if held and broken:
        def make_noise(sig):
            return {**sf.overrides, "sensing.camera.noise": sig}, {"knob": "noise", "noise": sig}

        lo, hi, extra = _threshold(base, make_noise, max(held), min(broken), sf.refine, geometric=False,
                                   integer=1e-6, say=say)  # to the micrometre
        rows += extra
        findings["noise_last_held"], findings["noise_first_broken"] = lo, hi
    at_pole = [r["noise"] for r in _rows_where(rows, knob="noise") if r["time_measured_at_pole"] > 0]
    findings["noise_first_at_pole"] = min(at_pole) if at_pole else None
    lr = _rows_where(rows, knob="latency")
    broken = [r["latency"] for r in lr if not r["held"]]
    findings["latency_first_broken"] = min(broken) if broken else None
    held = [r["latency"] for r in lr if r["held"] and (not broken or r["latency"] < min(broken))]
    if held and broken:
        T = variant(base, sf.overrides).control_period

        def make(d):
            return {**sf.overrides, "sensing.camera.latency": d}, {"knob": "latency", "latency": d}

        lo, hi, extra = _threshold(base, make, max(held), min(broken), sf.refine, geometric=False, integer=T, say=say)
        rows += extra
        findings["latency_last_held"], findings["latency_first_broken"] = lo, hi
    pole = [r["latency"] for r in _rows_where(rows, knob="latency") if r["time_measured_at_pole"] > 0]
    findings["latency_first_at_pole"] = min(pole) if pole else None
    # One run at the first noise level whose measurement reaches the pole, kept in full for the figure.
    trace = None
    show = findings["noise_first_at_pole"]
    if show is not None:
        trace = simulate(variant(base, {**sf.overrides, "sensing.camera.noise": show}), keep_log=True)  # drawn
        log, delta = trace.kept_log(), trace.scenario.bounds.rho0
        hit = np.flatnonzero(np.any(np.abs(log.column("e")) >= delta, axis=1))
        if hit.size:  # what the controller did when the measurement first reached the pole
            k = int(hit[0])
            later = min(k + int(round(0.05 / trace.scenario.control_period)), log.count - 1)
            findings["at_pole"] = {
                "noise": show, "t": float(log.t[k]),
                "true_ratio": (np.abs(log.e_true[k]) / delta).round(3).tolist(),
                "kappa_before": log.kappa[max(k - 1, 0)].round(2).tolist(), "kappa": log.kappa[k].round(2).tolist(),
                "phi_hat_50ms_later": log.phi_hat[later].round(3).tolist(),
                "true_ratio_50ms_later": (np.abs(log.e_true[later]) / delta).round(3).tolist(),
            }

    def figure(path):
        plt = _plt()
        fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
        rs = sorted(_rows_where(rows, knob="noise"), key=lambda r: r["noise"])
        x = np.array([r["noise"] for r in rs]) * 1e3
        axes[0].plot(x, [_ratio(r) for r in rs], "-o", ms=3, label="true max|e|/Δ")
        axes[0].plot(x, [r["time_measured_at_pole"] for r in rs], "-s", ms=3, label="time measured |e| ≥ Δ [s]")
        axes[0].plot(x, [r["kappa_peak"] / 1e3 for r in rs], "-^", ms=3, label="peak κ / 1000")
        axes[0].axhline(1.0, color="red", lw=1)
        axes[0].set(xlabel="camera noise σ [mm]", yscale="log", title="noise (seed 0, σ on both axes)")
        rs = sorted(_rows_where(rows, knob="latency"), key=lambda r: r["latency"])
        x = np.array([r["latency"] for r in rs]) * 1e3
        axes[1].plot(x, [_ratio(r) for r in rs], "-o", ms=3, label="true max|e|/Δ")
        axes[1].plot(x, [r["time_measured_at_pole"] for r in rs], "-s", ms=3, label="time measured |e| ≥ Δ [s]")
        axes[1].plot(x, [r["u_peak"] for r in rs], "-^", ms=3, label="peak |u| [rad/s]")
        axes[1].axhline(1.0, color="red", lw=1)
        axes[1].set(xlabel="camera latency [ms]", yscale="log", title="latency")
        for a in axes[:2]:
            a.legend(fontsize=7)
        if trace is not None and show is not None:
            log = trace.kept_log()
            t = log.column("t")
            k = np.flatnonzero(np.abs(log.column("e")[:, 1]) >= trace.scenario.bounds.rho0[1])
            centre = t[k[0]] if len(k) else 1.0
            w = (t > centre - 0.15) & (t < centre + 0.01)
            d2 = trace.scenario.bounds.rho0[1] * 1e3
            axes[2].set_ylim(-1.6 * d2, 1.6 * d2)
            axes[2].plot(t[w], log.column("e")[w, 1] * 1e3, lw=0.8, label="measured e2 (controller)")
            axes[2].plot(t[w], log.column("e_true")[w, 1] * 1e3, lw=1.2, label="true e2")
            axes[2].axhline(d2, color="red", lw=1)
            axes[2].axhline(-d2, color="red", lw=1)
            ax2 = axes[2].twinx()
            ax2.plot(t[w], log.column("kappa")[w, 1], color="k", lw=0.6, alpha=0.6, label="κ2")
            ax2.set_ylabel("κ2 [1/s]")
            ax2.set_yscale("log")
            axes[2].set(xlabel="t [s]", ylabel="e2 [mm]", title=f"σ = {show * 1e3:g} mm: e2 and κ2 (right axis)")
            axes[2].legend(fontsize=7, loc="lower left")
        return _save(fig, path)

    return rows, findings, figure


def study_baseline(sf: StudyFile, base: Path, say) -> tuple[list[dict], dict, Callable]:
    kept: dict[str, RunResult] = {}
    rows = []
    ref = simulate(variant(base, sf.overrides), keep_log=True)  # the figure draws the runs' errors
    kept["ppc"] = ref
    rows.append(run_row(ref, run="ppc", kappa="barrier"))
    paper_kappa = [float(v) for v in sf.values.get("paper_kappa", [0.825, 0.825])]
    cg = simulate(variant(base, {**sf.overrides, **constant_gain_overrides(paper_kappa)}), keep_log=True)
    kept["paper constant gain"] = cg
    rows.append(run_row(cg, run="paper constant gain", kappa=str(paper_kappa)))
    findings: dict[str, Any] = {}
    for match in ("peak_kappa", "effort"):
        b = match_baseline(base, match, overrides=sf.overrides, log=say, keep_log=True)
        kept[f"matched {match}"] = b.matched
        rows.append(run_row(b.matched, run=f"matched {match}", kappa=str([round(float(v), 4) for v in b.kappa])))
        findings[f"kappa_matched_{match}"] = [float(v) for v in b.kappa]
    for r in rows:
        say(f"  {r['run']}: kappa {r['kappa']}, margin {r['margin_min']:+.3f}, effort {r['effort']:.4g}, "
            f"peak |u| {r['u_peak']:.4g}, held {r['held']}")

    def figure(path):
        plt = _plt()
        fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
        for i, (label, r) in enumerate(kept.items()):
            t = r.kept_log().column("t")
            e = r.kept_log().column("e_true")
            axes[0].plot(t, np.abs(e[:, 1]) / r.scenario.bounds.rho0[1], lw=0.9, label=label, color=f"C{i}")
            axes[1].plot(t, np.abs(e[:, 0]) / r.scenario.bounds.rho0[0], lw=0.9, label=label, color=f"C{i}")
        for a, i in ((axes[0], 2), (axes[1], 1)):
            a.axhline(1.0, color="red", lw=1)
            a.set(xlim=(0, 4), xlabel="t [s]", ylabel=f"|e{i}| / Δ{i}", title=f"axis {i}, first 4 s")
            a.legend(fontsize=7)
        labels = [r["run"] for r in rows]
        xs = np.arange(len(rows))
        axes[2].bar(xs - 0.2, [r["margin_min"] for r in rows], 0.4, label="margin 1 − max|e|/Δ")
        axes[2].bar(xs + 0.2, [r["effort"] / 10 for r in rows], 0.4, label="effort / 10 [rad²/s]")
        axes[2].axhline(0, color="k", lw=0.8)
        axes[2].set_xticks(xs, labels, rotation=20, fontsize=7)
        axes[2].legend(fontsize=7)
        axes[2].set_title("margin and effort")
        return _save(fig, path)

    return rows, findings, figure


def study_monte_carlo(sf: StudyFile, base: Path, say) -> tuple[list[dict], dict, Callable]:
    rng = np.random.default_rng(sf.seed)
    lo, hi = (np.asarray(v, dtype=float) for v in sf.values["phi_hat0_box"])
    spread = np.asarray(sf.values["q0_spread"], dtype=float)
    controllers = sf.values.get("controllers", [{}])
    nominal = variant(base, sf.overrides)
    q0 = nominal.q0
    samples: list[tuple[np.ndarray, np.ndarray]] = []
    rejected = 0
    while len(samples) < sf.samples:
        phi0 = rng.uniform(lo, hi)
        q = q0 + rng.uniform(-spread, spread)
        try:  # the theorem assumes the start inside the envelope; refused starts are redrawn
            prepare(variant(base, {**sf.overrides, "controller.phi_hat0": phi0.tolist(), "q0": q.tolist()}))
        except ScenarioError:
            rejected += 1
            continue
        samples.append((phi0, q))
    rows = []
    findings: dict[str, Any] = {"samples": len(samples), "rejected_starts": rejected}
    for ctrl in controllers:
        label = ctrl.get("label", "ppc")
        extra = {k: v for k, v in ctrl.items() if k != "label"}
        runs = [({"controller": label, "sample": i, "phi_hat0_1": float(p[0]), "phi_hat0_2": float(p[1]),
                  "q0_1": float(q[0]), "q0_2": float(q[1])},
                 variant(base, {**sf.overrides, **extra, "controller.phi_hat0": p.tolist(), "q0": q.tolist()}))
                for i, (p, q) in enumerate(samples)]
        got = run_rows(runs, say)
        rows += got
        broken = sum(not r["held"] for r in got)
        faults = sum(r["status"] != "completed" for r in got)
        ci = wilson_interval(broken, len(got))
        findings[label] = {"violations": broken, "runs": len(got), "rate": broken / len(got) if got else float("nan"),
                           "wilson95": ci, "stopped_by_fault": faults,
                           "worst_margin": min(r["margin_min"] for r in got) if got else float("nan")}

    def figure(path):
        plt = _plt()
        fig, axes = plt.subplots(1, 2, figsize=(9, 3.8))
        for i, ctrl in enumerate(controllers):
            label = ctrl.get("label", "ppc")
            rs = _rows_where(rows, controller=label)
            ok = [r for r in rs if r["held"]]
            bad = [r for r in rs if not r["held"]]
            marker = "o" if i == 0 else "x"
            axes[0].scatter([r["phi_hat0_1"] for r in ok], [r["phi_hat0_2"] for r in ok], s=14, marker=marker,
                            facecolors="none" if marker == "o" else None, edgecolors="C2" if marker == "o" else None,
                            c=None if marker == "o" else "C2", label=f"{label}: held")
            axes[0].scatter([r["phi_hat0_1"] for r in bad], [r["phi_hat0_2"] for r in bad], s=14, marker=marker,
                            facecolors="none" if marker == "o" else None, edgecolors="C3" if marker == "o" else None,
                            c=None if marker == "o" else "C3", label=f"{label}: left the bound")
            f = findings[label]
            axes[1].errorbar([i], [f["rate"]], yerr=[[f["rate"] - f["wilson95"][0]], [f["wilson95"][1] - f["rate"]]],
                             fmt="o", capsize=6, label=f"{label}: {f['violations']}/{f['runs']}")
        axes[0].set(xlabel="φ̂1(0) [m]", ylabel="φ̂2(0) [m]", title="initial estimates (true 0.6, 0.4)")
        axes[0].legend(fontsize=7)
        axes[1].set(xlim=(-0.5, len(controllers) - 0.5), ylim=(-0.02, 1.02), ylabel="violation rate",
                    title="rate with 95 % Wilson interval")
        axes[1].set_xticks(range(len(controllers)), [c.get("label", "ppc") for c in controllers])
        axes[1].legend(fontsize=7)
        return _save(fig, path)

    return rows, findings, figure


STUDIES: dict[str, Callable] = {
    "control_period": study_control_period,
    "servo": study_servo,
    "camera": study_camera,
    "baseline": study_baseline,
    "monte_carlo": study_monte_carlo,
}


def load_study(name_or_path: str | Path) -> tuple[StudyFile, Path]:
    """A study file by path, or by name (``./scenarios/studies/NAME.yaml``, else the shipped one)."""
    path = shipped.find(name_or_path, "study")
    if not path.is_file():
        raise ScenarioError(f"no study file (shipped studies: {', '.join(shipped.names('study'))})", path=str(path))
    try:
        sf = StudyFile.model_validate(yaml.safe_load(path.read_text()))
    except Exception as exc:  # pydantic ValidationError or YAML error: one line
        raise ScenarioError(" ".join(str(exc).split())[:300], path=str(path)) from None
    if sf.study not in STUDIES:
        raise ScenarioError(f"unknown study {sf.study!r}; known: {', '.join(STUDIES)}", path=str(path), key="study")
    return sf, path


def run_study(name_or_path: str | Path, *, figure: Optional[Path] = None, table: Optional[Path] = None,
              say: Callable[[str], None] = print) -> StudyResult:
    sf, path = load_study(name_or_path)
    base = (path.parent / sf.base).resolve()
    rows, findings, draw = STUDIES[sf.study](sf, base, say)
    name = path.stem
    figure = Path(figure) if figure else OUT_DIR / f"{name}.png"
    table = Path(table) if table else OUT_DIR / f"{name}.csv"
    draw(figure)
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with atomic_write(table, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    return StudyResult(name, rows, findings, figure, table)
