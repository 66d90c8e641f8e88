"""Fair baselines: the constant-gain law matched to a reference run.

A constant gain is a fair comparison for the barrier only at equal effort. From a
reference run (normally the PPC scenario) this finds the constant κ of the same law and
adaptation (``constant_gain``) that matches one figure of the reference:

* ``peak_kappa``: ``κ_i = max_t κ_i(t)`` of the reference, per axis (no search);
* ``effort``: ``κ = c k`` (the reference's ``k``, or ones) with ``c`` such that
  ``∫‖u‖² dt`` equals the reference's; a geometric scan brackets ``c`` and bisection on
  ``log c`` refines it (effort is not monotone in ``c`` over all scales: for large ``c``
  the sampled loop goes unstable; the first bracket from below is taken);
* ``feedback_effort``: the same with ``∫‖u − Ĵ⁻¹ẋ_d‖² dt``, the effort of the error feedback
  alone (about 97 % of ``∫‖u‖² dt`` is the feedforward ``Ĵ⁻¹ẋ_d``, which every gain pays);
* ``peak_kappa_e``: the same with ``max_i max_t |κ_i e_i|``, the largest feedback velocity.

``ppc-mujoco baseline SCENARIO --match peak_kappa|effort`` runs both, writes the matched
scenario file and prints the comparison.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np
import yaml

from ..errors import ScenarioError
from ..simulation.engine import simulate
from ..simulation.results import Metrics, RunResult
from ..sinks.files import atomic_write
from ..spec.scenario import PACKAGE_PREFIX, Scenario, parse_scenario
from ..spec.variants import variant, variant_text

__all__ = ["MATCHES", "MATCH_FIGURES", "Baseline", "constant_gain_overrides", "match_baseline", "format_comparison"]

MATCHES = ("peak_kappa", "effort", "feedback_effort", "peak_kappa_e")

#: The figure each scalar match equalises.
MATCH_FIGURES: dict[str, Callable[[Metrics], float]] = {
    "effort": lambda m: float(m.effort),
    "feedback_effort": lambda m: float(m.feedback_effort),
    "peak_kappa_e": lambda m: float(np.max(m.kappa_e_peak)),
}


@dataclass(frozen=True)
class Baseline:
    """A reference run and the constant-gain run matched to it.

    Attributes:
      match: ``peak_kappa`` or ``effort``.
      kappa: ``(m,)`` the constant gain found [1/s].
      reference, matched: the two runs; their metrics in ``reference_metrics`` / ``matched_metrics``.
      evaluations: runs made to find κ (besides the reference).
      text: YAML of the matched scenario (``model`` relative to the base file).
    """

    match: str
    kappa: np.ndarray
    reference: RunResult
    matched: RunResult
    reference_metrics: Metrics
    matched_metrics: Metrics
    evaluations: int
    text: str


def constant_gain_overrides(kappa) -> dict:
    """Variant keys that turn a PPC scenario into its constant-gain twin with ``kappa``."""
    return {"controller.name": "constant_gain", "controller.kappa": [float(v) for v in kappa],
            "controller.k": None, "controller.kappa_max": None}


def _bisect_log(f: Callable[[float], float], lo: float, hi: float, f_lo: float, *, rtol: float, max_iter: int) -> tuple[float, int]:
    """Root of ``f`` in ``[lo, hi]`` (sign change), bisecting ``log c``; returns ``(c, evaluations)``."""
    n = 0
    for _ in range(max_iter):
        mid = math.sqrt(lo * hi)
        f_mid = f(mid)
        n += 1
        if abs(f_mid) <= rtol:
            return mid, n
        if (f_mid > 0) == (f_lo > 0):
            lo, f_lo = mid, f_mid
        else:
            hi = mid
    return math.sqrt(lo * hi), n


def match_baseline(base: str | Path, match: str, *, engine: Optional[str] = None, overrides: Optional[dict] = None, rtol: float = 1e-3,
                   scan: tuple[float, float, float] = (1 / 8, 64.0, 2.0), max_iter: int = 30,
                   log: Callable[[str], None] = lambda s: None, keep_log: bool = False) -> Baseline:
    """Run ``base`` (the reference) and find and run its matched constant-gain variant.

    Every run (the reference, the search's, the matched one) stops at its first crossing
    (``on_violation: stop``), so the figures matched are those up to a break, never after it.

    Args:
      base: scenario file of the reference run.
      match: one of ``MATCHES``.
      engine: override the scenario's engine for both runs.
      overrides: variant keys applied to both runs (``ppc_mujoco.variants``).
      rtol: relative tolerance on the matched effort.
      scan: ``(lowest, highest, factor)`` of the scale ``c`` scanned for a bracket.
      log: called with a line of progress.
      keep_log: keep the step log of the reference and of the matched run (the runs of the
        search never keep theirs).
    """
    if match not in MATCHES:
        raise ScenarioError(f"unknown match {match!r}; choose one of {', '.join(MATCHES)}", key="--match")
    # Every run stops at its first crossing: the figures of a broken run are not those of the
    # law (the motion after the break is chaotic), so a search on them matched a broken run.
    extra = {**(overrides or {}), **({"engine": engine} if engine else {}), "on_violation": "stop"}
    ref_scenario = variant(base, extra)
    reference = simulate(ref_scenario, keep_log=keep_log)
    ref_m = reference.metrics
    k = np.asarray(getattr(ref_scenario.controller_params, "k", np.ones(len(ref_scenario.bounds.rho0))), dtype=float)
    name = f"{ref_scenario.name}_matched_{match}"
    evaluations = 0

    def run(kappa) -> RunResult:
        nonlocal evaluations
        evaluations += 1
        return simulate(variant(base, {**extra, **constant_gain_overrides(kappa)}, name=name), keep_log=False)

    if match == "peak_kappa":
        kappa = ref_m.kappa_peak
        matched = run(kappa)
    else:
        figure = MATCH_FIGURES[match]
        target = figure(ref_m)
        cache: dict[float, RunResult] = {}

        def f(c: float) -> float:
            cache[c] = run(c * k)
            value = figure(cache[c].metrics)
            log(f"  c = {c:.5g}: {match} {value:.6g} (target {target:.6g})")
            return value / target - 1.0

        lo, hi, factor = scan
        c_prev: Optional[float] = None
        f_prev: Optional[float] = None
        bracket: Optional[tuple[float, float, float]] = None
        c = lo
        while c <= hi * (1 + 1e-12):
            fc = f(c)
            if c_prev is not None and f_prev is not None and (fc > 0) != (f_prev > 0):
                bracket = (c_prev, c, f_prev)
                break
            if abs(fc) <= rtol:
                bracket = (c, c, fc)
                break
            c_prev, f_prev, c = c, fc, c * factor
        if bracket is None:
            raise ScenarioError(
                f"no constant gain c k with c in [{lo:g}, {hi:g}] matches the reference {match} {target:.6g} "
                f"(every run stopped at its first crossing, so a broken run's {match} ends there)", key="--match")
        if bracket[0] == bracket[1]:
            c_star = bracket[0]
        else:
            c_star, _ = _bisect_log(f, bracket[0], bracket[1], bracket[2], rtol=rtol, max_iter=max_iter)
        kappa = c_star * k
        matched = cache[c_star] if c_star in cache else run(kappa)
    overrides = {**extra, **constant_gain_overrides(kappa)}
    if keep_log:  # the same run again, its steps kept (deterministic: the same figures)
        matched = simulate(variant(base, overrides, name=name), keep_log=True)
    return Baseline(match, np.asarray(kappa, dtype=float), reference, matched, ref_m, matched.metrics, evaluations,
                    variant_text(base, overrides, name=name))


def write_matched(b: Baseline, base: str | Path, path: str | Path) -> Scenario:
    """Write the matched scenario to ``path`` (``model`` made relative to it, unless it names a
    file of an installed package); return it parsed."""
    path = Path(path)
    doc = yaml.safe_load(b.text)
    if not doc["model"].startswith(PACKAGE_PREFIX):  # package:NAME/path is found wherever the file is
        model = (Path(base).parent / doc["model"]).resolve() if not Path(doc["model"]).is_absolute() else Path(doc["model"])
        doc["model"] = os.path.relpath(model, path.parent.resolve())
    doc["description"] = (f"constant_gain matched to {Path(base).name} by {b.match} "
                          f"(written by ppc-mujoco baseline)")
    text = (f"# The constant-gain baseline matched to {Path(base).name} by {b.match}: kappa = "
            f"{[round(float(v), 6) for v in b.kappa]}.\n# Regenerate: ppc-mujoco baseline {base} --match {b.match}\n"
            + yaml.safe_dump(doc, sort_keys=False))
    with atomic_write(path) as f:
        f.write(text)
    return parse_scenario(yaml.safe_load(text), path=path, text=text)


def format_comparison(b: Baseline) -> str:
    """The reference and its matched baseline side by side."""
    rows = [("reference: " + b.reference.scenario.controller_name, b.reference, b.reference_metrics),
            (f"constant_gain, matched {b.match}", b.matched, b.matched_metrics)]
    head = f"  {'run':<34}{'kappa [1/s]':>20}{'max|e|/Delta':>18}{'margin':>9}{'effort':>10}{'peak|u|':>9}{'near':>8}  bounds"
    lines = [head]
    for label, r, m in rows:
        ratio = 1.0 - m.margin
        kap = "peak " if r is b.reference else ""
        kap += "(" + ", ".join(f"{v:.3f}" for v in m.kappa_peak) + ")"
        held = "held" if np.all(m.margin > 0) else "LEFT"
        lines.append(
            f"  {label:<34}{kap:>20}{'(' + ', '.join(f'{v:.3f}' for v in ratio) + ')':>18}{float(m.margin_min):>+9.3f}"
            f"{float(m.effort):>10.4g}{float(np.max(m.u_peak)):>9.4g}{float(m.time_near_any):>7.3f}s  {held}")
    lines.append("  (margin = 1 - max|e|/Delta on the true error; effort = int |u|^2 dt [rad^2/s]; "
                 "near = time with some |e_i| >= 90% Delta_i)")
    return "\n".join(lines)
