"""Effort and margin of a run, as pure functions of its step columns.

The same function serves the summary after a run, the MCAP's result metadata, the
baselines matched to a reference run and sweep rows: it takes the columns (``u``,
``kappa``, ``e_true`` or ``e``, and the measured ``e``), accepts leading batch axes
(``(..., N, n)``, time on axis −2) and returns a frozen ``Metrics``; ``Metrics.row()``
flattens it to ``{name: float}`` for a table row.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Mapping

import numpy as np

__all__ = ["NEAR_BOUND", "Metrics", "run_metrics"]

#: "near the bound" means ``|e_i| >= NEAR_BOUND * Δ_i``.
NEAR_BOUND = 0.9


@dataclass(frozen=True)
class Metrics:
    """Per-joint ``(..., n)`` and per-axis ``(..., m)`` figures of one run (or a batch).

    Attributes:
      u_peak: ``max_t |u_j|`` [rad/s]; u_rms: ``sqrt(mean_t u_j²)`` [rad/s].
      effort: ``∫ ‖u‖² dt = T Σ_k ‖u_k‖²`` [rad²/s] (exact for the held command).
      kappa_peak: ``max_t κ_i`` [1/s].
      margin: ``1 − max_t |e_i| / Δ_i`` [-] on the true error; negative: the bound broke.
      time_near_bound: time with ``|e_i| ≥ 0.9 Δ_i`` [s] (true error); ``time_near_any``:
        with any axis so.
      time_measured_at_pole: time with the measured ``|e_i| ≥ Δ_i`` on any axis [s], where
        the barrier gain sits at its cap (only with sensing does it differ from the true).
    """

    u_peak: np.ndarray
    u_rms: np.ndarray
    effort: np.ndarray
    kappa_peak: np.ndarray
    margin: np.ndarray
    time_near_bound: np.ndarray
    time_near_any: np.ndarray
    time_measured_at_pole: np.ndarray

    @property
    def margin_min(self) -> np.ndarray:
        """``1 − max_i max_t |e_i| / Δ_i`` [-]."""
        return self.margin.min(axis=-1)

    def row(self) -> dict[str, float]:
        """Flat ``{name: value}`` of a single run: scalars and ``name_1, name_2, ...`` per axis or joint."""
        out: dict[str, float] = {}
        for f in fields(self):
            v = np.asarray(getattr(self, f.name), dtype=float)
            if v.ndim == 0:
                out[f.name] = float(v)
            else:
                if f.name in ("u_peak", "kappa_peak"):
                    out[f.name] = float(v.max())
                for i, x in enumerate(v.ravel()):
                    out[f"{f.name}_{i + 1}"] = float(x)
        out["margin_min"] = float(self.margin_min)
        return out


def run_metrics(columns: Mapping[str, np.ndarray], delta: np.ndarray, period: float) -> Metrics:
    """Effort and margin from step columns.

    Args:
      columns: ``u (..., N, n)``, ``kappa (..., N, m)``, ``e (..., N, m)`` (measured) and
        optionally ``e_true (..., N, m)`` (default: ``e``).
      delta: ``(m,)`` bounds Δ [m].
      period: control period T [s].
    """
    u = np.asarray(columns["u"], dtype=float)
    kappa = np.asarray(columns["kappa"], dtype=float)
    e_meas = np.asarray(columns["e"], dtype=float)
    e = np.asarray(columns.get("e_true", e_meas), dtype=float)
    delta = np.asarray(delta, dtype=float)
    if u.shape[-2] == 0:
        z_n, z_m, z = np.zeros(u.shape[:-2] + u.shape[-1:]), np.zeros(e.shape[:-2] + e.shape[-1:]), np.zeros(u.shape[:-2])
        return Metrics(z_n, z_n, z, z_m, 1.0 + z_m, z_m, z, z)
    ratio = np.abs(e) / delta
    near = ratio >= NEAR_BOUND
    return Metrics(
        u_peak=np.abs(u).max(axis=-2),
        u_rms=np.sqrt(np.mean(u**2, axis=-2)),
        effort=period * np.sum(u**2, axis=(-2, -1)),
        kappa_peak=kappa.max(axis=-2),
        margin=1.0 - ratio.max(axis=-2),
        time_near_bound=period * near.sum(axis=-2),
        time_near_any=period * near.any(axis=-1).sum(axis=-1),
        time_measured_at_pole=period * (np.abs(e_meas) >= delta).any(axis=-1).sum(axis=-1),
    )
