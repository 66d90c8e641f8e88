"""The paper's figures from MCAP recordings, as PNG and PDF (matplotlib, no display).

One column per recording, so two recordings (the PPC run and the constant-gain one)
sit side by side:

* ``fig1-2_tracking_error``: each error component ``e_i`` with its bounds as recorded
  (``delta`` per step above, ``−delta_lower_factor · delta`` below: constant ``±Δ_i`` for the
  paper, a shrinking asymmetric funnel for ``funnel.yaml``) — the paper's Fig. 1 for the
  constant gain, Fig. 2 for PPC. The line drawn against the bounds is the true error
  ``e_true`` (the bounds are judged on it); when the controller measured something else
  (``sensing:``), the measured ``e`` is drawn beside it in grey;
* ``fig3_xy_path``: the travelled (true) x-y path against the desired one;
* ``fig4_phi_hat``: the estimates ``φ̂`` against the true lengths;
* ``fig5_command``: the joint-velocity command ``u``.

Sized for a journal column (3.5 in per recording), in the package's one figure style
(``apps.style``, shared with the studies' figures).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Optional

import numpy as np

from ..sinks.files import atomic_write, writing
from ..sinks.mcap import Recording
from .style import BLUE, COLUMN_WIDTH, GREY, RED, SERIES, styled
from .style import figure as styled_figure
from .style import subscript as _sub

__all__ = ["plot_recordings", "FIGURES", "COLUMN_WIDTH"]

FIGURES = ("fig1-2_tracking_error", "fig3_xy_path", "fig4_phi_hat", "fig5_command")

CONTROLLER_TITLES = {"ppc": "PPC, κ from eq. 7", "constant_gain": "constant gain κ"}


def _title(rec: Recording) -> str:
    info = rec.info
    ctrl = info.get("controller", "?")
    title = CONTROLLER_TITLES.get(ctrl, ctrl)
    if ctrl == "constant_gain" and "kappa" in rec.steps and rec.n_steps:
        title += " = " + ", ".join(f"{k:g}" for k in rec.steps["kappa"][0])
    return f"{title} ({info.get('engine', '?')})"


def _param_names(rec: Recording, p: int) -> list[str]:
    names = [n for n in rec.info.get("param_names", "").split(",") if n]
    return names if len(names) == p else [f"φ{j + 1}" for j in range(p)]


def _figure(n_rows: int, n_cols: int, row_height: float, **kw):
    return styled_figure(n_rows, n_cols, width=COLUMN_WIDTH * n_cols, row_height=row_height, **kw)


def lower_factor(rec: Recording, m: int) -> np.ndarray:
    """``(m,)`` the factor of the lower bound, ``−factor · delta < e`` (metadata
    ``delta_lower_factor``; 1, symmetric, when the recording has none)."""
    text = rec.info.get("delta_lower_factor", "")
    values = [float(v) for v in text.split(",") if v.strip()]
    return np.asarray(values, dtype=float) if len(values) == m else np.ones(m)


def errors_of(rec: Recording) -> tuple[np.ndarray, Optional[np.ndarray]]:
    """The true error (what the bounds judge) and, when it differs from it, the measured one
    (``None`` otherwise); recordings without ``e_true`` give their ``e``."""
    e = rec.steps["e"]
    e_true = rec.steps.get("e_true")
    if e_true is None or e_true.shape != e.shape:
        return e, None
    return e_true, (None if np.array_equal(e_true, e) else e)


def _tracking_error(recs: Sequence[Recording]):
    m = recs[0].steps["e"].shape[1]
    fig, axes = _figure(m, len(recs), 1.35, sharex="col", sharey="row")
    for c, rec in enumerate(recs):
        t, delta = rec.steps["t"], rec.steps["delta"]
        e, measured = errors_of(rec)
        factor = lower_factor(rec, m)
        lower = delta * factor
        constant = bool(np.all(delta == delta[:1])) if len(delta) else True
        for i in range(m):
            ax = axes[i, c]
            if measured is not None:
                ax.plot(t, 1e3 * measured[:, i], color=GREY, lw=0.5, label=f"e{_sub(i + 1)} measured")
            ax.plot(t, 1e3 * e[:, i], color=BLUE, label=f"e{_sub(i + 1)}" + (" true" if measured is not None else ""))
            bound = f"{'Δ' if constant else 'ρ'}{_sub(i + 1)}"
            symmetric = bool(factor[i] == 1.0)
            ax.plot(t, 1e3 * delta[:, i], color=RED, ls="--", lw=0.8,
                    label=f"±{bound}" if symmetric else f"{bound}, −{factor[i]:g} {bound}")
            ax.plot(t, -1e3 * lower[:, i], color=RED, ls="--", lw=0.8)
            if c == 0 and i > 0 and not symmetric:  # an asymmetric band is labelled where it is drawn
                ax.legend(loc="upper right", ncols=2)
            if c == 0:
                ax.set_ylabel(f"e{_sub(i + 1)} [mm]")
            if i == 0:
                ax.set_title(_title(rec))
            ax.legend(loc="upper right", ncols=2)
        axes[-1, c].set_xlabel("time t [s]")
        axes[-1, c].set_xlim(t[0], t[-1])
    return fig


def _xy_path(recs: Sequence[Recording]):
    fig, axes = _figure(1, len(recs), 3.0, sharey="row")
    for c, rec in enumerate(recs):
        ax = axes[0, c]
        x, xd = rec.steps.get("x_true", rec.steps["x"]), rec.steps["x_d"]
        ax.plot(xd[:, 0], xd[:, 1], color=RED, ls="--", lw=0.8, label="desired $x_d$")
        ax.plot(x[:, 0], x[:, 1], color=BLUE, lw=0.7, label="travelled $x$")
        ax.plot(x[0, 0], x[0, 1], "o", color=BLUE, ms=3, label="start")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [m]")
        if c == 0:
            ax.set_ylabel("y [m]")
        ax.set_title(_title(rec))
    fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="outside lower center", ncols=3)
    return fig


def _series(recs: Sequence[Recording], name: str, ylabel: str, labels, *, true_values=None, legend_loc: str):
    """One time-series panel per recording: the components of step field ``name``;
    ``labels(rec, k)`` names them, ``true_values(rec)`` gives reference lines; the legend in
    each panel at ``legend_loc``, or ``"outside"``: one below the panels (for curves that fill
    them, where any corner would hide some)."""
    fig, axes = _figure(1, len(recs), 1.9, sharey="row")
    for c, rec in enumerate(recs):
        ax = axes[0, c]
        t, y = rec.steps["t"], rec.steps[name]
        names = labels(rec, y.shape[1])
        for j in range(y.shape[1]):
            ax.plot(t, y[:, j], color=SERIES[j % len(SERIES)], label=names[j])
        for j, v in enumerate(true_values(rec) if true_values else []):
            ax.axhline(v, color=GREY, ls=":", lw=0.9, label="true lengths" if j == 0 else None)
        ax.set_xlabel("time t [s]")
        if c == 0:
            ax.set_ylabel(ylabel)
        ax.set_xlim(t[0], t[-1])
        ax.set_title(_title(rec))
        if legend_loc != "outside":
            ax.legend(loc=legend_loc, ncols=2)
    if legend_loc == "outside":
        handles, names = axes[0, 0].get_legend_handles_labels()
        fig.legend(handles, names, loc="outside lower center", ncols=len(names))
    return fig


def _phi_hat(recs: Sequence[Recording]):
    return _series(recs, "phi_hat", "φ̂ [m]", lambda rec, p: [f"{n} estimate" for n in _param_names(rec, p)],
                   true_values=lambda rec: [float(v) for v in rec.info.get("phi_true", "").split(",") if v],
                   legend_loc="lower right")


def _command(recs: Sequence[Recording]):
    return _series(recs, "u", "u [rad/s]", lambda rec, n: [f"u{_sub(j + 1)}" for j in range(n)], legend_loc="outside")


def plot_recordings(recs: Sequence[Recording], out: Path, *, formats: Sequence[str] = ("png", "pdf")) -> list[Path]:
    """Write the figures of ``recs`` (one column each) into ``out``; returns the files."""
    out = Path(out)
    with writing(out):
        out.mkdir(parents=True, exist_ok=True)
    written = []
    with styled():
        for name, make in zip(FIGURES, (_tracking_error, _xy_path, _phi_hat, _command)):
            fig = make(recs)
            for fmt in formats:
                path = out / f"{name}.{fmt}"
                with atomic_write(path, "wb") as f:  # whole or not at all
                    fig.savefig(f, format=fmt, metadata={"CreationDate": None} if fmt == "pdf" else None)
                written.append(path)
    return written
