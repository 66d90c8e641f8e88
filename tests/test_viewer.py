"""The paper run in the real Rerun web viewer, in headless Chromium.

``ppc-mujoco view recordings/paper.mcap --save`` rebuilds the .rrd; ``rerun
--serve-web`` serves it; Chromium (Debian's, driven by playwright) opens it. The test
checks what a user would see: no errors in the console, the blueprint's views on screen
(their titles read back from the screenshot by Tesseract), a canvas that is not blank.
The screenshot is kept as an artefact: ``artifacts/rerun_paper_viewer.png``.

This machine is offline: the viewer's requests to external hosts fail to resolve, and
those (only those) console errors are ignored, see ``rerun_web.real_errors``.
"""

from __future__ import annotations

import difflib
import re
import shutil

import pytest

from ppc_mujoco.sinks.rerun import blueprint

from . import rerun_web
from .conftest import ROOT
from .test_cli import run_cli

ARTIFACTS = ROOT / "artifacts"


def view_names(container) -> list[str]:
    out = []
    for item in getattr(container, "contents", []) or []:
        if hasattr(item, "contents") and not hasattr(item, "origin"):
            out += view_names(item)
        elif getattr(item, "name", None):
            out.append(item.name)
    return out


def _norm(s: str) -> str:
    return re.sub(r"[^a-z0-9]+", " ", s.lower().replace("κ", "k")).strip()


def best_line(title: str, lines: list[str]) -> tuple[int, float]:
    """The OCR line that shows ``title`` best, and how well (1 = exactly). A short title
    must appear whole (a stray icon glyph may precede it); a long one may be cut to its
    panel's width by the viewer, so its first characters are compared, allowing a few
    misread ones (Tesseract reads φ̂ as 6 or ¢, ±Δ as +A)."""
    want = _norm(title)
    best = (-1, 0.0)
    for i, line in enumerate(lines):
        got = _norm(line)
        if re.search(rf"(^|[^0-9]){re.escape(want)}($|[^0-9])", got):
            score = 1.0
        elif len(want) >= 24 and len(got) >= 24:
            score = difflib.SequenceMatcher(None, want[: len(got)], got[: len(want)]).ratio()
        else:
            score = 0.0
        if score > best[1]:
            best = (i, score)
    return best


def titles_on_screen(titles: list[str], text: str, cutoff: float = 0.85) -> list[str]:
    """The titles *not* found, each needing its own line of the OCR text."""
    lines = [line for line in text.splitlines() if line.strip()]
    found = {t: best_line(t, lines) for t in titles}
    used = [i for i, score in found.values() if score >= cutoff]
    return [t for t, (i, score) in found.items() if score < cutoff or used.count(i) > 1]


@pytest.mark.skipif(rerun_web.viewer_available() is not None, reason=f"real viewer unavailable: {rerun_web.viewer_available()}")
def test_paper_recording_renders_its_views_in_the_web_viewer(tmp_path):
    rrd = tmp_path / "paper.rrd"
    proc = run_cli("view", str(ROOT / "recordings" / "paper.mcap"), "--save", str(rrd))
    assert proc.returncode == 0, proc.stderr
    png = ARTIFACTS / "rerun_paper_viewer.png"
    shot = rerun_web.screenshot(rrd, png, width=1920, height=1080, scale=1.5)
    assert png.stat().st_size > 50_000
    assert rerun_web.real_errors(shot) == [], shot.failed_requests
    assert shot.canvas_nonblank
    if shutil.which("tesseract") is None:
        pytest.skip("tesseract not installed: cannot read the view titles off the screenshot (.ci/run installs it)")
    text = rerun_web.ocr_text(png)
    (ARTIFACTS / "rerun_paper_viewer.txt").write_text(text)
    titles = view_names(blueprint(2).root_container)
    assert len(titles) == 10  # arm, x-y path, e1, e2, phi_hat, u, tau, kappa, V, events
    missing = titles_on_screen(titles, text)
    assert not missing, f"view titles not on screen: {missing}; OCR text in artifacts/rerun_paper_viewer.txt"
