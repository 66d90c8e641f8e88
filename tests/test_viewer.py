"""``ppc-mujoco view --web`` as a user meets it: the printed URL opened in the real Rerun web
viewer in headless Chromium (Debian's, driven by playwright), the server stopped by a
signal, two viewers at once, and the native viewer without a display.

The browser test checks what a user would see at the printed URL: no errors in the
console, the blueprint's views on screen and the recording's own names (series names, an
event of the run), read back from the screenshot by Tesseract; the screenshot is kept as
``artifacts/rerun_viewer.png``. This machine is offline: the viewer's requests to external
hosts fail to resolve, and those (only those) console errors are ignored
(``rerun_web.real_errors``).
"""

from __future__ import annotations

import difflib
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request

import pytest

from ppc_mujoco.sinks.mcap import read_recording
from ppc_mujoco.sinks.rerun import blueprint

from . import rerun_web
from .conftest import ROOT
from .test_cli import run_cli

ARTIFACTS = ROOT / "artifacts"
CONSTANT = ROOT / "recordings" / "paper_constant_gain.mcap"
PAPER = ROOT / "recordings" / "paper.mcap"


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


def start_view(*args, env=None) -> tuple[subprocess.Popen, str]:
    """``ppc-mujoco view ARGS`` as a process of its own; returns it and the URL it printed."""
    exe = shutil.which("ppc-mujoco")
    cmd = [exe] if exe else [sys.executable, "-m", "ppc_mujoco"]
    proc = subprocess.Popen([*cmd, "view", *args, "--web", "--no-open"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env, start_new_session=True)
    assert proc.stdout is not None
    line = proc.stdout.readline()  # blocks until the server listens (or the command fails)
    m = re.search(r"(http://\S+)", line)
    if not m:
        proc.kill()
        raise AssertionError(f"no URL printed: {line!r} {proc.stderr.read() if proc.stderr else ''}")
    return proc, m.group(1)


def ports_of(url: str) -> tuple[int, int]:
    web = int(re.search(r"^http://[^:/]+:(\d+)/", url).group(1))
    grpc = int(re.search(r"%3A(\d+)%2Fproxy", url).group(1))
    return web, grpc


def listening(port: int) -> bool:
    try:
        socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
        return True
    except OSError:
        return False


def servers_on(port: int) -> list[int]:
    """Pids of processes whose command line names ``port`` (the Rerun servers we started)."""
    out = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            cmdline = open(f"/proc/{pid}/cmdline", "rb").read().split(b"\0")
        except OSError:
            continue
        if any(a.endswith(b"rerun") for a in cmdline[:1]) and str(port).encode() in cmdline:
            out.append(int(pid))
    return out


def stop(proc: subprocess.Popen, sig: int, timeout: float = 30.0) -> int:
    proc.send_signal(sig)
    try:
        return proc.wait(timeout=timeout)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)


def gone(ports: tuple[int, int], timeout: float = 15.0) -> bool:
    deadline = time.time() + timeout
    while time.time() < deadline:
        if not any(listening(p) for p in ports) and not any(servers_on(p) for p in ports):
            return True
        time.sleep(0.2)
    return False


@pytest.mark.skipif(rerun_web.viewer_available() is not None, reason=f"real viewer unavailable: {rerun_web.viewer_available()}")
def test_view_web_shows_the_recording_at_the_printed_url_and_sigterm_stops_the_server(tmp_path):
    rrd = tmp_path / "constant_gain.rrd"
    assert run_cli("view", str(CONSTANT), "--save", str(rrd)).returncode == 0
    proc, url = start_view(str(rrd))
    ports = ports_of(url)
    try:
        assert url.startswith("http://127.0.0.1:") and "?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A" in url
        png = ARTIFACTS / "rerun_viewer.png"
        shot = rerun_web.open_url(url, png, width=1920, height=1080, scale=1.5, settle=25.0)
        assert rerun_web.real_errors(shot) == [], shot.failed_requests
        assert shot.canvas_nonblank
    finally:
        code = stop(proc, signal.SIGTERM)
    assert code == 143, proc.stderr.read() if proc.stderr else ""
    assert gone(ports), f"a Rerun server still serves port {ports} after SIGTERM"
    if shutil.which("tesseract") is None:
        pytest.skip("tesseract not installed: cannot read the screen (.ci/run installs it)")
    text = rerun_web.ocr_text(png)
    (ARTIFACTS / "rerun_viewer.txt").write_text(text)
    titles = view_names(blueprint(2).root_container)
    assert len(titles) == 10  # arm, path, events, e1, e2, phi_hat, u, tau, kappa, V
    # the titles that do not depend on the data (tau and kappa carry the clipped range)
    fixed = [t for t in titles if not t.startswith(("Joint force", "Barrier gain", "V"))]
    missing = titles_on_screen(fixed, text)
    assert not missing, f"view titles not on screen: {missing}; OCR text in artifacts/rerun_viewer.txt"
    # the recording's own names: its series and its events (16 bound crossings and re-entries)
    flat = _norm(text)
    for name in ("L1 estimate", "L2 estimate", "L1 true", "u2", "bound_crossed", "bound_reentered", "run_completed"):
        assert _norm(name) in flat, f"{name!r} not on screen; OCR text in artifacts/rerun_viewer.txt"
    assert read_recording(CONSTANT).events


def test_two_viewers_run_at_once_and_each_stops_cleanly(tmp_path):
    env = dict(os.environ, TMPDIR=str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    first, url1 = start_view(str(PAPER), env=env)
    try:
        second, url2 = start_view(str(PAPER), env=env)
    except BaseException:
        stop(first, signal.SIGTERM)
        raise
    p1, p2 = ports_of(url1), ports_of(url2)
    try:
        assert len({*p1, *p2}) == 4, (url1, url2)
        for web, grpc in (p1, p2):
            with urllib.request.urlopen(f"http://127.0.0.1:{web}/", timeout=10) as r:
                assert r.status == 200
            assert listening(grpc)
        assert len(list((tmp_path / "tmp").glob("ppc-view-*/paper.rrd"))) == 2  # each rebuilt its own .rrd
    finally:
        code1 = stop(first, signal.SIGINT)
        code2 = stop(second, signal.SIGHUP)
    assert (code1, code2) == (0, 128 + signal.SIGHUP)
    assert gone(p1) and gone(p2)
    assert list((tmp_path / "tmp").iterdir()) == [], "temporary .rrd files left behind"


def test_native_view_without_a_display_says_use_web(tmp_path):
    rrd = tmp_path / "paper.rrd"
    assert run_cli("view", str(PAPER), "--save", str(rrd)).returncode == 0
    exe = shutil.which("ppc-mujoco")
    cmd = [exe] if exe else [sys.executable, "-m", "ppc_mujoco"]
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.run([*cmd, "view", str(rrd)], capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and "winit" not in proc.stderr.lower()
    assert len(proc.stderr.strip().splitlines()) == 1 and "use --web" in proc.stderr
