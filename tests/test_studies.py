"""The committed study tables reproduce: re-running a study (into a temporary folder, never
over the committed files) writes its CSV byte for byte. A run takes the same path in a
study, a sweep or ``ppc-mujoco run``, so even the chaotic broken runs reproduce."""

from __future__ import annotations

import pytest

from ppc_mujoco.apps.studies import STUDIES, run_study

from .conftest import ROOT

TABLES = ROOT / "recordings" / "studies"


@pytest.mark.parametrize("name", sorted(STUDIES))
def test_a_study_rewrites_its_committed_table_byte_for_byte(name, tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)  # study files name their scenarios relative to the repository
    committed = (TABLES / f"{name}.csv").read_bytes()
    res = run_study(name, figure=tmp_path / f"{name}.png", table=tmp_path / f"{name}.csv", say=lambda line: None)
    assert res.table == tmp_path / f"{name}.csv" and res.figure == tmp_path / f"{name}.png"
    assert res.table.read_bytes() == committed, f"recordings/studies/{name}.csv no longer reproduces"
    assert (tmp_path / f"{name}.png").stat().st_size > 10_000
