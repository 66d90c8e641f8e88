"""The data of the studies, shared by ``apps.studies`` (which runs them) and
``apps.study_figures`` (which draws them): the knobs and their integer levels, the tables'
columns and their CSV text, the statistics of a set of rows, and the sampled-data bound of
``docs/sampled_data.md``."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np

from ..maths.stats import wilson_interval

__all__ = ["Knob", "KNOBS", "GRID", "TORQUE_GRID", "COLUMNS", "KEY_COLUMNS", "THIRD_COLUMNS", "table_text", "parse_cell", "quantiles",
           "median_interval", "rate_of", "whole_grid_rows", "break_curve",
           "incremental_gain", "barrier_feedback", "planar_jacobians", "planar_curvature",
           "estimate_mismatch", "regressor_norm2", "sampled_data_bound"]


# -- knobs: integer levels, harsher as they rise ------------------------------------------

@dataclass(frozen=True)
class Knob:
    """A departure from the ideal over integer levels ``j``: ``values(j, nominal)`` is the
    physical value [SI], ``overrides(j, nominal)`` the scenario keys, ``show`` the value in
    the unit of ``unit``."""

    name: str
    unit: str
    factor: float
    value: Callable[[int, dict], float]
    keys: Callable[[int, dict], dict]

    def show(self, v: float) -> str:
        return "none" if math.isinf(v) else f"{v * self.factor:.4g} {self.unit}"


GRID = 2 ** (1 / 8)  # geometric knobs: 9 % a level
TORQUE_GRID = 2 ** (1 / 4)


def _kv(j: int, nominal: dict) -> float:
    return GRID ** (-j)


def _torque(j: int, nominal: dict) -> float:
    return math.inf if j == 0 else 10.0 * TORQUE_GRID ** (-(j - 1))


KNOBS: dict[str, Knob] = {
    # T = j h, h the physics timestep
    "control_period": Knob("control period T", "ms", 1e3, lambda j, n: j * n["timestep"],
                           lambda j, n: {"control_period": round(j * n["timestep"], 12)}),
    # camera latency of j control steps
    "latency": Knob("camera latency", "ms", 1e3, lambda j, n: j * n["control_period"],
                    lambda j, n: {"sensing.camera.latency": round(j * n["control_period"], 12)}),
    # camera noise 10 µm · 2^(j/8)
    "noise": Knob("camera noise σ", "mm", 1e3, lambda j, n: 1e-5 * GRID**j,
                  lambda j, n: {"sensing.camera.noise": 1e-5 * GRID**j}),
    # both servo gains scaled by 2^(-j/8)
    "kv": Knob("servo gain kv / nominal", "", 1.0, _kv,
               lambda j, n: {"physics.kv": [float(v) * _kv(j, n) for v in n["kv"]]}),
    # servo torque limit 10 N m · 2^(-(j-1)/4); none at j = 0
    "torque": Knob("torque limit ±τ_max", "N m", 1.0, _torque,
                   lambda j, n: {} if j == 0 else {"physics.forcerange": [-_torque(j, n), _torque(j, n)]}),
}


#: Columns of each kind of table, in order (a row leaves out what does not apply).
FIGURE_COLUMNS = ["held", "status", "reason", "first_crossing", "margin_min", "margin_1", "margin_2", "kappa_peak_1",
                  "kappa_peak_2", "kappa_e_peak", "u_peak_1", "u_peak_2", "effort", "feedback_effort", "chatter",
                  "tau_acting_peak_1", "tau_acting_peak_2", "tau_servo_peak_1", "tau_servo_peak_2", "tau_acting_rms_1",
                  "tau_acting_rms_2", "rms_e_1", "rms_e_2",
                  "phi_err_1", "phi_err_2"]
DRAW_COLUMNS = ["draw", "phi_hat0_1", "phi_hat0_2", "q0_1", "q0_2"]
COLUMNS: dict[str, list[str]] = {
    "threshold": ["condition", *DRAW_COLUMNS, "where", "held_level", "broken_level", "held_value", "broken_value",
                  "evaluations", "outcomes", "held_above", "base_margin_1", "base_margin_2", "base_u_peak_1", "base_u_peak_2",
                  "base_tau_acting_peak_1", "base_tau_acting_peak_2", "base_tau_acting_rms_1", "base_tau_acting_rms_2",
                  "held_margin_min", "held_kappa_peak_1",
                  "held_kappa_peak_2", "broken_first_crossing", "held_long", "long_first_crossing", "rho_max", "w2_max", "remainder",
                  "t_barrier", "t_adaptation"],
    "rate": ["law", "knob", "level", "value", "draw", "held", "first_crossing", "margin_min", "kappa_e_peak", "u_peak_1",
             "u_peak_2", "feedback_effort", "chatter", "tau_acting_peak_1", "tau_acting_peak_2", "held_long",
             "long_first_crossing"],
    "pareto": ["law", "gain_scale", "draw", "held", "first_crossing", "margin_min", "kappa_e_peak", "u_peak_1", "u_peak_2",
               "effort", "feedback_effort", "chatter"],
    "points": ["run", *FIGURE_COLUMNS],
    "match": ["run", "match", "kappa_1", "kappa_2", "evaluations", *FIGURE_COLUMNS],
    # the bound at the control instants and between them (apps.between_samples)
    "between": ["level", "value", *DRAW_COLUMNS, "held", "first_crossing", "dense_first_crossing", "ratio_samples",
                "ratio_between", "rebuilt"],
    "tune": ["law", "label", "key", "level_1", "level_2", "gain_1", "gain_2", "rounds", "evaluations", "converged",
             "target_margin_1", "target_margin_2", *FIGURE_COLUMNS],
}
KEY_COLUMNS = {"threshold": ("condition", "draw"), "rate": ("law", "knob", "level", "draw"),
               "pareto": ("law", "gain_scale", "draw"), "points": ("run",), "match": ("run",), "between": ("level", "draw"),
               "tune": ("law",)}
#: Columns of arms with a third joint, link or task axis, after the fixed ones, in a table only
#: if a row has them (the two-link tables keep their columns).
THIRD_COLUMNS = ["phi_hat0_3", "q0_3", "u_peak_3", "tau_acting_peak_3", "base_margin_3", "base_u_peak_3"]


def _cell(v: Any) -> str:
    if isinstance(v, (bool, np.bool_)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return "" if math.isnan(v) else ("inf" if math.isinf(v) else f"{float(v):.6g}")
    return str(v)


def table_text(kind: str, rows: Sequence[dict]) -> str:
    """The CSV text of a block's rows (fixed columns, numbers to 6 significant digits)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    cols = COLUMNS[kind] + [c for c in THIRD_COLUMNS if any(c in r for r in rows)]
    w.writerow(cols)
    for r in rows:
        w.writerow([_cell(r.get(c, "")) for c in cols])
    return buf.getvalue()


def parse_cell(text: str) -> Any:
    if text == "":
        return math.nan
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text



def quantiles(values: Sequence[float]) -> tuple[float, float, float]:
    """``(5 %, median, 95 %)`` of ``values`` (values themselves: ``inverted_cdf``); NaN if empty."""
    v = np.asarray([x for x in values if not math.isnan(x)], dtype=float)
    if v.size == 0:
        return (math.nan, math.nan, math.nan)
    q = np.quantile(v, [0.05, 0.5, 0.95], method="inverted_cdf")
    return float(q[0]), float(q[1]), float(q[2])


def median_interval(values: Sequence[float], z: float = 1.959963984540054) -> tuple[float, float]:
    """A distribution-free 95 % interval of the median of ``values`` (NaN dropped; ``inf``
    kept, as a value beyond the range): the order statistics of ranks ``n/2 ∓ z √n / 2``
    (the binomial(n, 1/2) count of values below the median, normal approximation)."""
    v = np.sort(np.asarray([x for x in values if not math.isnan(x)], dtype=float))
    n = v.size
    if n == 0:
        return (math.nan, math.nan)
    lo = max(0, int(math.floor(n / 2 - z * math.sqrt(n) / 2)) - 1)
    hi = min(n - 1, int(math.ceil(n / 2 + z * math.sqrt(n) / 2)) - 1)
    return float(v[lo]), float(v[hi])


def rate_of(rows: Sequence[dict]) -> dict[str, Any]:
    """P(break) of ``rows`` (runs) with its Wilson interval, first crossings of the broken,
    margins of the held."""
    n = len(rows)
    broken = [r for r in rows if not r["held"]]
    lo, hi = wilson_interval(len(broken), n)
    return {"n": n, "broken": len(broken), "p": len(broken) / n if n else math.nan, "ci": (lo, hi),
            "crossing": quantiles([r["first_crossing"] for r in broken]),
            "margin": quantiles([r["margin_min"] for r in rows if r["held"]])}


def whole_grid_rows(rows: Sequence[dict]) -> list[dict]:
    """The threshold rows of draws scanned on every level (``held_above`` known)."""
    return [r for r in rows if isinstance(r.get("held_above"), (int, float)) and not math.isnan(r["held_above"])]


def break_curve(rows: Sequence[dict], lo: int) -> list[tuple[int, int, int, tuple[float, float]]]:
    """P(break | level) from the ``outcomes`` of threshold rows scanned on every level
    (``outcomes[j − lo]`` the letter of level ``j``): ``(level, broken, n, Wilson interval)``
    per level."""
    grids = [str(r["outcomes"]) for r in whole_grid_rows(rows)]
    if not grids:
        return []
    out = []
    for j in range(min(len(g) for g in grids)):
        broken = sum(g[j] == "b" for g in grids)
        out.append((lo + j, broken, len(grids), wilson_interval(broken, len(grids))))
    return out


# -- the sampled-data bound (docs/sampled_data.md) -------------------------------------------

def incremental_gain(xi: float, k: float) -> float:
    """``g = d(κ e)/de`` of eq. 7 at ``ξ = e/Δ`` [1/s]: ``κ (1 + 2π ξ² tan(π ξ²/2))``."""
    theta = 0.5 * math.pi * xi * xi
    tan = math.tan(theta)
    return k * (1.0 + tan * tan) * (1.0 + 2.0 * math.pi * xi * xi * tan)


def planar_jacobians(q: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """``J(q; φ) (N, 2, 2)`` of the paper's arm (eq. 25) for ``q (N, 2)`` and ``φ (N, 2)`` or ``(2,)``."""
    q, phi = np.asarray(q, dtype=float), np.broadcast_to(np.asarray(phi, dtype=float), np.shape(q))
    s1, c1 = np.sin(q[:, 0]), np.cos(q[:, 0])
    s12, c12 = np.sin(q[:, 0] + q[:, 1]), np.cos(q[:, 0] + q[:, 1])
    l1, l2 = phi[:, 0], phi[:, 1]
    return np.stack([np.stack([-l1 * s1 - l2 * s12, -l2 * s12], axis=1), np.stack([l1 * c1 + l2 * c12, l2 * c12], axis=1)],
                    axis=1)


def estimate_mismatch(q: np.ndarray, phi_hat: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """``ρ = ‖J(q; φ) Ĵ(q; φ̂)⁻¹‖₂ (N,)``: how much faster than commanded the true arm moves
    (1 when φ̂ = φ); the sampled loop's feedback gain is ``J Ĵ⁻¹ κ``, not ``κ``."""
    m = planar_jacobians(q, phi) @ np.linalg.inv(planar_jacobians(q, phi_hat))
    return np.linalg.norm(m, ord=2, axis=(1, 2))


def regressor_norm2(u: np.ndarray) -> np.ndarray:
    """``‖W(q, u)‖²_F = u1² + (u1 + u2)² (N,)`` of the paper's arm (eq. 26; independent of q)."""
    u = np.asarray(u, dtype=float)
    return u[:, 0] ** 2 + (u[:, 0] + u[:, 1]) ** 2


def barrier_feedback(xi: float, k: float) -> float:
    """``κ(e) e / Δ = k (1 + tan²(π ξ²/2)) ξ`` of eq. 7 at ``ξ = e/Δ`` [1/s]."""
    tan = math.tan(0.5 * math.pi * xi * xi)
    return k * (1.0 + tan * tan) * xi


def _feedback_of(k: float, xi: float) -> float:
    return barrier_feedback(xi, k)


def _solve_increasing(f: Callable[[float], float], target: float, lo: float, hi: float, steps: int = 60) -> float:
    """``x`` in ``[lo, hi]`` with ``f(x) = target`` for an increasing ``f`` (bisection; ``hi`` if above)."""
    if f(hi) <= target:
        return hi
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        if f(mid) < target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def planar_curvature(q: np.ndarray, u: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """``D²f(q)[u, u] (N, 2)`` of the paper's arm: ``−L1 u1² (c1, s1) − L2 (u1 + u2)² (c12, s12)`` [m/s²]."""
    q, u = np.asarray(q, dtype=float), np.asarray(u, dtype=float)
    a, b = phi[0] * u[:, 0] ** 2, phi[1] * (u[:, 0] + u[:, 1]) ** 2
    q12 = q[:, 0] + q[:, 1]
    return -np.stack([a * np.cos(q[:, 0]) + b * np.cos(q12), a * np.sin(q[:, 0]) + b * np.sin(q12)], axis=1)


def sampled_data_bound(peak: Sequence[float], delta: Sequence[float], k: Sequence[float], gamma: Sequence[float],
                       rho: float, w2: float, remainder: float, *, t_max: float = 1.0) -> tuple[float, float]:
    """The sufficient condition on the control period T of ``docs/sampled_data.md``, from a
    run at the finest period: ``(T_barrier, T_adaptation)`` [s].

    ``T_barrier`` is the largest T with ``T ρ g_i(ē_i(T)) ≤ 1`` on every axis, where ``g`` is the
    incremental gain ``d(κe)/de`` of eq. 7 and ``ē_i(T)`` the error level at which the barrier's
    feedback absorbs the run's own peak demand plus the second-order remainder of one step:
    ``κ(ē) ē = κ(e_peak) e_peak + T r̄``. ``T_adaptation = 1 / (max Γ · W̄²)``.

    Args:
      peak, delta, k: ``(m,)`` the run's ``max |e_i|``, the bounds ``Δ_i`` [m], the gains.
      gamma: ``(p,)`` adaptation gains.
      rho: ``max_t ‖J Ĵ⁻¹‖₂`` [-]; w2: ``max_t ‖W(q, u)‖²`` [1/s²];
      remainder: ``r̄ = ½ max_t ‖ẍ_d − D²f[u, u]‖`` [m/s²].
    """
    def holds(T: float) -> bool:
        for e0, d, kk in zip(peak, delta, k):
            x0 = min(e0 / d, 1.0 - 1e-12)
            demand = barrier_feedback(x0, kk) + T * remainder / d
            x = _solve_increasing(partial(_feedback_of, kk), demand, x0, 1.0 - 1e-12)
            if T * rho * incremental_gain(x, kk) > 1.0:
                return False
        return True

    lo, hi = 0.0, t_max
    if holds(hi):
        t_barrier = hi
    else:
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if holds(mid) else (lo, mid)
        t_barrier = lo
    return t_barrier, 1.0 / (max(gamma) * w2)
