"""The committed references, changed only on request: ``ppc-mujoco golden update``.

A checkout holds two kinds of reference: the golden recordings ``recordings/*.mcap`` (which
``ppc-mujoco check`` and ``tests/test_regression.py`` re-run) and the study tables
``recordings/studies/NAME_BLOCK.csv`` with their figures ``docs/figures/NAME.png``. Ordinary runs,
sweeps and studies never write them (their default output is ``runs/``, git-ignored);
``update_recordings`` re-runs each golden's scenario file of the working tree
(``scenarios/<the recorded scenario file>``, with the engine recorded in it) and rewrites it,
``update_studies`` re-runs the studies into their committed places. Both report, per file,
whether the new reference differs from the old one and where.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..errors import RecordingError
from ..simulation.engine import simulate
from ..sinks.compare import compare_recordings
from ..sinks.mcap import McapSink, read_recording
from ..spec.scenario import load_scenario
from ..spec.shipped import study_names
from .studies import COMMITTED_FIGURE_DIR, COMMITTED_TABLE_DIR, load_study, run_study

__all__ = ["RECORDINGS", "Golden", "goldens", "StudyReference", "study_references", "update_recordings", "update_studies"]

#: The golden recordings' folder, relative to the checkout's root.
RECORDINGS = Path("recordings")


@dataclass(frozen=True)
class Golden:
    """A golden recording and the scenario file (of the working tree) it is made from."""

    path: Path
    scenario: Path
    engine: str


def goldens(root: Path, only: Sequence[str] = ()) -> list[Golden]:
    """The golden recordings under ``root/recordings`` (or those named in ``only``, by file
    name or stem), each with its scenario file ``root/scenarios/<recorded scenario file>``."""
    folder = Path(root) / RECORDINGS
    paths = sorted(folder.glob("*.mcap"))
    if only:
        wanted = {Path(n).stem for n in only}
        unknown = wanted - {p.stem for p in paths}
        if unknown:
            raise RecordingError(f"{folder}: no golden recording {', '.join(sorted(unknown))} "
                                 f"(there: {', '.join(p.stem for p in paths) or 'none'})")
        paths = [p for p in paths if p.stem in wanted]
    out = []
    for path in paths:
        rec = read_recording(path)
        attached = rec.info.get("scenario_attachment")
        if not attached:
            raise RecordingError(f"{path}: no scenario_attachment in its metadata: not a ppc-mujoco recording")
        scenario = Path(root) / "scenarios" / attached
        if not scenario.is_file():
            raise RecordingError(f"{path}: its scenario file {scenario} is not in this checkout")
        out.append(Golden(path, scenario, rec.info.get("engine", "mujoco")))
    return out


@dataclass(frozen=True)
class StudyReference:
    """A study's committed tables and figure, and the study file they are made from."""

    name: str
    tables: list[Path]
    figure: Path
    study: Path


def study_references(root: Path, only: Sequence[str] = ()) -> list[StudyReference]:
    """The committed study tables and figures of the checkout ``root`` (or of the studies in ``only``)."""
    root = Path(root)
    known = study_names()
    unknown = sorted(set(only) - set(known))
    if unknown:
        raise RecordingError(f"no study {', '.join(unknown)} (studies: {', '.join(known)})")
    out = []
    for name in only or known:
        sf, path = load_study(root / "scenarios" / "studies" / f"{name}.yaml")
        tables = [root / COMMITTED_TABLE_DIR / f"{name}_{block.name}.csv" for block in sf.blocks]
        out.append(StudyReference(name, tables, root / COMMITTED_FIGURE_DIR / f"{name}.png", path))
    return out


def update_recordings(root: Path, only: Sequence[str] = (), *, say: Callable[[str], None] = print) -> list[Path]:
    """Re-run every golden (or those in ``only``) from its scenario file and rewrite it;
    say for each whether it changed (and where it first differs)."""
    written = []
    for g in goldens(root, only):
        old_bytes = g.path.read_bytes()
        old = read_recording(g.path)
        new_path = g.path.with_name(g.path.stem + ".update.mcap")
        scenario = load_scenario(g.scenario)
        if scenario.engine != g.engine:
            scenario = scenario.with_engine(g.engine)
        try:
            simulate(scenario, sinks=[McapSink(new_path)], keep_log=False)
            new = read_recording(new_path)
            cmp = compare_recordings(old, new)
            os.replace(new_path, g.path)
        finally:
            new_path.unlink(missing_ok=True)
        if g.path.read_bytes() == old_bytes:
            verdict = "unchanged (byte-identical)"
        elif cmp.ok:
            verdict = "rewritten; every step matches the old reference" + (" bit for bit" if cmp.identical else " within tolerance")
        else:
            verdict = f"rewritten; differs from the old reference: {cmp.first}"
        say(f"{g.path}: {verdict} ({new.describe()}; from {g.scenario}, {g.engine} engine)")
        written.append(g.path)
    return written


def update_studies(root: Path, names: Sequence[str] = (), *, threads: int = 2,
                   say: Callable[[str], None] = print) -> list[Path]:
    """Re-run the studies (all, or ``names``) of the checkout ``root`` into their committed
    tables (``recordings/studies/NAME_BLOCK.csv``) and figures (``docs/figures/NAME.png``);
    say for each table whether it changed."""
    root = Path(root)
    written = []
    for ref in study_references(root, names):
        before = {t: t.read_bytes() if t.is_file() else None for t in ref.tables}
        res = run_study(ref.study, root / COMMITTED_TABLE_DIR, figure_dir=root / COMMITTED_FIGURE_DIR, threads=threads,
                        say=lambda line: None)
        for t in ref.tables:
            old = before[t]
            verdict = "unchanged" if t.read_bytes() == old else ("new" if old is None else "changed")
            say(f"{t}: {verdict}")
        say(f"{ref.name}: figure {ref.figure}")
        written += res.files
    return written
