"""The example notebook ``examples/paper.ipynb`` runs from top to bottom (nbclient, a real
Jupyter kernel), in a temporary folder: the paper scenario through the Python API, a
matplotlib figure, and the inline Rerun viewer (or, without ``rerun-notebook``, its hint)."""

from __future__ import annotations

import shutil

import pytest

from .conftest import ROOT

NOTEBOOK = ROOT / "examples" / "paper.ipynb"


def test_the_example_notebook_runs(tmp_path):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    work = tmp_path / "nb"
    work.mkdir()
    shutil.copyfile(NOTEBOOK, work / NOTEBOOK.name)
    nb = nbformat.read(work / NOTEBOOK.name, as_version=4)
    nbclient.NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(work)}}).execute()
    outputs = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    text = "".join(o.get("text", "") for o in outputs if o.get("output_type") == "stream")
    assert "status: completed" in text and "max |e_i| / Delta_i: [0.819 0.877]" in text
    assert any("image/png" in o.get("data", {}) for o in outputs), "no matplotlib figure"
    assert (work / "runs" / "paper.mcap").stat().st_size > 100_000 and (work / "runs" / "paper.rrd").is_file()
    try:
        import rerun_notebook  # noqa: F401
    except ImportError:
        assert "inline viewer unavailable" in text
    else:
        assert any("application/vnd.jupyter.widget-view+json" in o.get("data", {}) for o in outputs)
