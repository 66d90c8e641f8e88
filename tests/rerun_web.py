"""Open an .rrd in the real Rerun web viewer in headless Chromium and take a screenshot.

Used by the real-viewer test and to make the README picture:

    python -m tests.rerun_web recordings/paper.rrd docs/rerun_paper.png
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
]


@dataclass
class ViewerShot:
    png: Path
    console_errors: list[str] = field(default_factory=list)
    page_text: str = ""
    canvas_nonblank: bool = False
    failed_requests: list[tuple[str, str]] = field(default_factory=list)  # (url, error)


OFFLINE_ERRORS = ("net::ERR_NAME_NOT_RESOLVED", "net::ERR_INTERNET_DISCONNECTED", "net::ERR_CONNECTION_REFUSED",
                  "net::ERR_ADDRESS_UNREACHABLE", "net::ERR_NETWORK_ACCESS_DENIED")


def is_local(url: str) -> bool:
    from urllib.parse import urlparse

    return urlparse(url).hostname in ("127.0.0.1", "localhost", "::1")


def real_errors(shot: ViewerShot) -> list[str]:
    """Console errors other than those an offline machine causes: when every failed
    request went to an external host and failed to resolve or connect, the browser's
    'Failed to load resource: net::ERR_...' and the viewer's 'TypeError: Failed to
    fetch' for them are the network's, not the viewer's."""
    external_only = all(not is_local(u) and any(e in err for e in OFFLINE_ERRORS) for u, err in shot.failed_requests)
    out = []
    for msg in shot.console_errors:
        offline = msg.startswith("Failed to load resource: net::ERR_") and any(e in msg for e in OFFLINE_ERRORS)
        fetch = msg.startswith("TypeError: Failed to fetch")
        if external_only and shot.failed_requests and (offline or fetch):
            continue
        out.append(msg)
    return out


def ocr_text(png: Path) -> str | None:
    """The text in a screenshot, by Tesseract; None if ``tesseract`` is not installed."""
    exe = shutil.which("tesseract")
    if exe is None:
        return None
    proc = subprocess.run([exe, str(png), "-", "--psm", "11"], capture_output=True, text=True, timeout=300)
    return proc.stdout


def viewer_available() -> str | None:
    """None if the viewer can be driven here, else the reason it cannot."""
    from ppc_mujoco.apps.viewer import rerun_command

    if not Path(CHROMIUM).exists():
        return f"{CHROMIUM} not installed"
    if not Path(rerun_command()[0]).exists():
        return "no rerun CLI in this environment"
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "playwright not installed"
    return None


def open_url(url: str, png: Path, *, width: int = 1600, height: int = 900, settle: float = 25.0, scale: float = 1.0,
             until=None) -> ViewerShot:
    """Open ``url`` (a web viewer already served) in headless Chromium and screenshot it
    into ``png`` after ``settle`` seconds, or as soon as ``until(page)`` is true (checked
    every 2 s, ``settle`` at most)."""
    from playwright.sync_api import sync_playwright

    shot = ViewerShot(png=png)
    if "renderer=" not in url:
        url += "&renderer=webgl"  # the software rasterizer of headless Chromium renders WebGL, not WebGPU
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        page = browser.new_page(viewport={"width": width, "height": height}, device_scale_factor=scale)
        page.on("console", lambda m: shot.console_errors.append(m.text) if m.type == "error" else None)
        page.on("requestfailed", lambda r: shot.failed_requests.append((r.url, r.failure or "")))
        page.on("pageerror", lambda e: shot.console_errors.append(str(e)))
        page.goto(url, wait_until="load", timeout=60_000)
        page.wait_for_selector("canvas", timeout=60_000)
        png.parent.mkdir(parents=True, exist_ok=True)
        deadline = time.time() + settle
        if until is None:
            time.sleep(settle)
        else:
            time.sleep(min(8.0, settle))
            while time.time() < deadline and not until(page):
                time.sleep(2.0)
        page.screenshot(path=str(png))
        shot.page_text = page.evaluate("document.body.innerText") or ""
        browser.close()
    try:
        import numpy as np
        from matplotlib.image import imread  # optional

        img = imread(png)
        shot.canvas_nonblank = float(np.std(img[..., :3])) > 0.02
    except Exception:
        shot.canvas_nonblank = png.stat().st_size > 50_000
    return shot


def screenshot(rrd: Path, png: Path, *, width: int = 1600, height: int = 900, settle: float = 25.0,
               scale: float = 1.0) -> ViewerShot:
    """Serve ``rrd`` with ``ppc-mujoco view --web`` (free ports) and screenshot it."""
    from ppc_mujoco.apps.viewer import WebViewer

    viewer = WebViewer.start(rrd)
    try:
        return open_url(viewer.url, png, width=width, height=height, settle=settle, scale=scale)
    finally:
        viewer.stop()


if __name__ == "__main__":
    result = screenshot(Path(sys.argv[1]), Path(sys.argv[2]))
    print("console errors:", result.console_errors)
    print("failed requests:", result.failed_requests)
    print("nonblank:", result.canvas_nonblank)
