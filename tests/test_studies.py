"""The committed study tables reproduce. A run is a pure function of its scenario, and a
draw's rows depend on that draw alone (its own bisection, its own runs), so re-running a
few draws of every study (into a temporary folder, never over the committed files) must
give their committed rows byte for byte; the single runs of the paper's start (``points``,
``match``, the ``paper`` conditions) are re-run in full. The whole tables reproduce too,
behind an explicit switch (about half an hour on two cores):

    PPC_MUJOCO_FULL_STUDIES=1 python -m pytest tests/test_studies.py -k full

The figures are drawn again from the committed tables."""

from __future__ import annotations

import csv
import os

import pytest

from ppc_mujoco.apps.studies import Runner, load_study, read_tables, run_study
from ppc_mujoco.apps.study_data import KEY_COLUMNS
from ppc_mujoco.apps.study_figures import draw_study

from .conftest import ROOT

TABLES = ROOT / "recordings" / "studies"
STUDIES = ROOT / "scenarios" / "studies"
NAMES = ["control_period", "servo", "camera", "baseline", "monte_carlo"]
#: The draws re-run by default: the first and one from the middle of the population.
SUBSET = (0, 517)


def _lines(path) -> tuple[str, list[str]]:
    text = path.read_text()
    header, *rows = text.splitlines()
    return header, rows


def _keyed(header: str, rows: list[str], kind: str) -> dict[tuple, str]:
    """Each row's text by its key columns (the text itself is compared)."""
    cols = next(csv.reader([header]))
    where = [cols.index(k) for k in KEY_COLUMNS[kind]]
    return {tuple(cells[i] for i in where): row for row, cells in zip(rows, csv.reader(rows))}


@pytest.mark.parametrize("name", NAMES)
def test_a_subset_of_draws_rewrites_its_committed_rows_byte_for_byte(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a warning of MuJoCo's writes MUJOCO_LOG.TXT into the working directory
    sf, _ = load_study(STUDIES / f"{name}.yaml")
    res = run_study(STUDIES / f"{name}.yaml", tmp_path / "out", draws=SUBSET, figure=False, say=lambda line: None)
    assert {f.parent for f in res.files} == {tmp_path / "out"}
    for block in sf.blocks:
        new_header, new_rows = _lines(tmp_path / "out" / f"{name}_{block.name}.csv")
        old_header, old_rows = _lines(TABLES / f"{name}_{block.name}.csv")
        assert new_header == old_header, f"{name}_{block.name}.csv: columns changed"
        old = _keyed(old_header, old_rows, block.kind)
        assert new_rows, f"{name}_{block.name}: no rows re-run"
        for key, row in _keyed(new_header, new_rows, block.kind).items():
            assert key in old, f"{name}_{block.name}.csv has no row {key}"
            assert row == old[key], f"recordings/studies/{name}_{block.name}.csv row {key} no longer reproduces"


def test_the_figures_draw_from_the_committed_tables(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for name in NAMES:
        sf, path = load_study(STUDIES / f"{name}.yaml")
        tables = read_tables(sf, name, TABLES)
        png = draw_study(sf, Runner(sf, path, threads=2, say=lambda line: None), tables, tmp_path / f"{name}.png")
        assert png.stat().st_size > 50_000


@pytest.mark.skipif(os.environ.get("PPC_MUJOCO_FULL_STUDIES") != "1", reason="the full tables: set PPC_MUJOCO_FULL_STUDIES=1")
@pytest.mark.parametrize("name", NAMES)
def test_full_study_rewrites_its_committed_tables_byte_for_byte(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    sf, _ = load_study(STUDIES / f"{name}.yaml")
    run_study(STUDIES / f"{name}.yaml", tmp_path / "out", figure=False, say=lambda line: None)
    for block in sf.blocks:
        assert (tmp_path / "out" / f"{name}_{block.name}.csv").read_bytes() == (TABLES / f"{name}_{block.name}.csv").read_bytes()
