"""One figure style for every figure of the package: the paper's figures (``apps.plots``) and
the studies' (``apps.studies``).

Serif type at 8 pt, thin lines, a light grid, no legend frames, 300 dpi, sized for a
journal: one column is 3.5 in, a full page width 7.16 in. One colour per quantity and per
law, the same in every figure (``LAW_COLOURS``, ``SERIES``), markers that differ in shape as
well as colour, open where points overlap. ``figure`` makes a Figure without pyplot (no
display needed); ``save`` writes it with the style's settings and no timestamps.
"""

from __future__ import annotations

from collections.abc import Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from ..kernels import registered_controllers
from ..sinks.files import atomic_write

__all__ = ["STYLE", "COLUMN_WIDTH", "PAGE_WIDTH", "BLUE", "RED", "ORANGE", "GREEN", "PURPLE", "GREY", "SERIES",
           "LAW_COLOURS", "LAW_MARKERS", "EXTRA_COLOURS", "EXTRA_MARKERS", "law_colour", "law_marker", "styled", "figure",
           "save", "plain_log", "subscript"]

#: Width of one journal column and of a full page [in].
COLUMN_WIDTH = 3.5
PAGE_WIDTH = 7.16

STYLE: dict[str, Any] = {
    "font.family": "serif",
    "font.serif": ["DejaVu Serif"],
    "mathtext.fontset": "dejavuserif",
    "font.size": 8,
    "axes.titlesize": 8,
    "axes.labelsize": 8,
    "legend.fontsize": 7,
    "xtick.labelsize": 7,
    "ytick.labelsize": 7,
    "lines.linewidth": 0.9,
    "lines.markersize": 3.5,
    "axes.linewidth": 0.6,
    "axes.grid": True,
    "grid.linewidth": 0.3,
    "grid.alpha": 0.5,
    "legend.frameon": False,
    "savefig.dpi": 300,
    "savefig.bbox": "tight",
    "savefig.pad_inches": 0.02,
}

BLUE, RED, ORANGE, GREEN, PURPLE, GREY = "#1f5fbf", "#c82828", "#e08a00", "#2a9d5a", "#8a4fc2", "#777777"
#: Components of a vector (e1, e2; u1, u2; L1, L2), in order.
SERIES = [BLUE, ORANGE, GREEN, PURPLE]

#: Each law the studies compare, one colour and one marker, in every figure. A registered law
#: not named here takes one of ``EXTRA_COLOURS`` / ``EXTRA_MARKERS`` by its place among those
#: (never ppc's).
LAW_COLOURS = {
    "ppc": BLUE,
    "constant_gain": RED,
    "bechlioulis_rovithakis": GREEN,
    "funnel_controller": PURPLE,
    "robust": ORANGE,
    "mitigation": "#138d90",
    "uncapped": "#4d4d4d",
}
LAW_MARKERS = {"ppc": "o", "constant_gain": "s", "bechlioulis_rovithakis": "^", "funnel_controller": "D",
               "robust": "v", "mitigation": "P", "uncapped": "d"}
EXTRA_COLOURS = ["#b8860b", "#d6489b", "#1aa3c4", "#8c564b", GREY]
EXTRA_MARKERS = ["X", "h", "*", "p", "<"]


def _laws() -> list[str]:
    """The registered controllers that are a family of their own (``ppc`` and its variants,
    ``ppc_*``, are ppc's: robust or mitigation)."""
    return [name for name in registered_controllers() if not name.startswith("ppc")]


def _family(label: str) -> str:
    """The law family of a study label: ``ppc``, a registered law the label starts with
    (``constant_gain``, the rivals), ppc without its κ cap (``uncapped``: the paper's own law,
    not a modification), a robust modification of ppc (sigma, dead zone, normalised,
    projection) or a mitigation (filter, freezing, slowing)."""
    for name in sorted(_laws(), key=len, reverse=True):
        if label.startswith(name):
            return name
    if "no_kappa_cap" in label:
        return "uncapped"
    if any(word in label for word in ("filter", "freeze", "slow")):
        return "mitigation"
    if label != "ppc" and label.startswith("ppc"):
        return "robust"
    return "ppc"


def _of_family(family: str, table: dict[str, str], extra: list[str]) -> str:
    if family in table:
        return table[family]
    others = [name for name in _laws() if name not in table]
    return extra[others.index(family) % len(extra)]


def law_colour(label: str) -> str:
    return _of_family(_family(label), LAW_COLOURS, EXTRA_COLOURS)


def law_marker(label: str) -> str:
    return _of_family(_family(label), LAW_MARKERS, EXTRA_MARKERS)


@contextmanager
def styled():
    """matplotlib's settings for the duration of a ``with`` block."""
    import matplotlib  # noqa: PLC0415 (matplotlib costs 0.3 s of start-up: imported to draw)

    with matplotlib.rc_context(dict(STYLE)):  # type: ignore[arg-type]  # mpl types its keys as a Literal
        yield


def figure(n_rows: int, n_cols: int, *, width: float = PAGE_WIDTH, row_height: float = 2.0, **kw):
    """A constrained-layout ``Figure`` and its ``(n_rows, n_cols)`` axes (call inside ``styled``)."""
    from matplotlib.figure import Figure  # noqa: PLC0415 (matplotlib costs 0.3 s of start-up: imported to draw)

    fig = Figure(figsize=(width, row_height * n_rows), layout="constrained")
    axes = fig.subplots(n_rows, n_cols, squeeze=False, **kw)
    return fig, axes


def save(fig, path: Path, formats: Sequence[str] = ("png",)) -> list[Path]:
    """Write ``fig`` as ``path`` with each suffix of ``formats`` (no creation date in a PDF), each file
    whole or not at all (``sinks.files.atomic_write``)."""
    path = Path(path)
    written = []
    for fmt in formats:
        target = path.with_suffix(f".{fmt}")
        with atomic_write(target, "wb") as f:  # whole or not at all
            fig.savefig(f, format=fmt, metadata={"CreationDate": None} if fmt == "pdf" else {"Software": None})
        written.append(target)
    return written


def plain_log(ax, axis: str = "x") -> None:
    """A log axis labelled 1, 2, 5, 10, 20, ... (no powers of ten, no labelled minor ticks)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter  # noqa: PLC0415 (as in figure)

    target = ax.xaxis if axis == "x" else ax.yaxis
    target.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    target.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    target.set_minor_formatter(NullFormatter())


def subscript(i: int) -> str:
    return "".join("₀₁₂₃₄₅₆₇₈₉"[int(c)] for c in str(i))
