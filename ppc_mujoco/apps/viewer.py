"""Opening a recording in the Rerun viewer (``ppc-mujoco view``), natively or in a browser.

* The viewer is the ``rerun`` binary of *this* environment (the one shipped in the
  ``rerun-sdk`` wheel beside the SDK that wrote the file, ``rerun_command()``), never
  whichever ``rerun`` comes first on ``PATH``.
* ``--web``: ``rerun --serve-web`` on two ports (the web viewer over HTTP and the gRPC proxy
  that holds the data), each free by default (``free_port``), so several viewers run at
  once. The URL printed (and opened, where a browser can show it) is the one that loads
  the recording: ``http://HOST:WEB/?url=rerun%2Bhttp%3A%2F%2FHOST%3AGRPC%2Fproxy``.
* The server runs in a process group of its own and dies with us: SIGINT, SIGTERM or SIGHUP
  stop it (the whole group), and the temporary ``.rrd`` rebuilt from an MCAP file is
  removed. On Linux it is also told to end if we are killed (``PR_SET_PDEATHSIG``).
* Without a display the native viewer cannot open a window: that is said in one line, with
  the hint to use ``--web``, instead of the windowing library's error.
"""

from __future__ import annotations

import ctypes
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
import webbrowser
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Optional
from urllib.parse import quote, urlsplit

from ..errors import ViewerError

__all__ = ["rerun_command", "free_port", "web_url", "has_display", "WebViewer", "serve_web", "open_native", "verify_rrd",
           "spawn_native", "wait_for_stop",
           "STOP_SIGNALS"]

#: The signals that stop a viewer (and its server) cleanly.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
#: Lines of the native viewer's error output that mean "no window could be opened".
_NO_WINDOW = ("winit", "wayland", "x11", "display", "failed to create window", "eventloop", "no available adapter")


def rerun_command() -> list[str]:
    """The Rerun CLI of this Python environment: the binary in the ``rerun_cli`` package of
    the installed ``rerun-sdk`` (what its ``rerun`` script runs), else ``python -m rerun_cli``."""
    try:
        import rerun_cli  # noqa: PLC0415 (found only when a viewer is opened; rerun_cli has no other use)

        exe = Path(rerun_cli.__file__).parent / ("rerun.exe" if sys.platform.startswith("win") else "rerun")
        if exe.is_file() and os.access(exe, os.X_OK):
            return [str(exe)]
    except ImportError:
        pass
    return [sys.executable, "-m", "rerun_cli"]


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port free on ``host`` now (the OS picks it); ``ViewerError`` if ``host`` is not an
    address of this machine."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, 0))
        except OSError as exc:
            raise ViewerError(f"--bind {host}: {exc.strerror or exc} (an address of this machine, e.g. 127.0.0.1 "
                              "or 0.0.0.0 for every interface)") from None
        return int(s.getsockname()[1])


#: The URL schemes of a Rerun viewer's gRPC endpoint, and their default ports.
VIEWER_SCHEMES = {"rerun://": 9876, "rerun+http://": 9876, "rerun+https://": 443}


def check_viewer_url(url: str, timeout: float = 2.0) -> None:
    """A URL given to ``run --connect``: a Rerun gRPC endpoint that something listens at, or a
    one-line ``ViewerError`` (checked before the run, so that the run does not end midway)."""
    scheme = next((s for s in VIEWER_SCHEMES if url.startswith(s)), None)
    if scheme is None:
        raise ViewerError(f"--connect {url}: not a Rerun viewer URL (expected e.g. rerun+http://127.0.0.1:9876/proxy)")
    parts = urlsplit("http://" + url[len(scheme):])
    try:
        host, port = parts.hostname, parts.port or VIEWER_SCHEMES[scheme]
    except ValueError as exc:  # a port that is not a number
        raise ViewerError(f"--connect {url}: {exc}") from None
    if not host:
        raise ViewerError(f"--connect {url}: no host in the URL (expected e.g. rerun+http://127.0.0.1:9876/proxy)")
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except OSError as exc:
        raise ViewerError(f"--connect {url}: no viewer answers at {host}:{port} ({exc.strerror or exc}); start one "
                          "(`rerun`), or let the run start its own (--spawn, --serve-web)") from None


def _url_host(bind: str) -> str:
    if bind in ("0.0.0.0", "::", ""):
        return "127.0.0.1"
    return f"[{bind}]" if ":" in bind else bind


def web_url(bind: str, web_port: int, grpc_port: int) -> str:
    """The URL of the web viewer that loads the data from the gRPC proxy."""
    host = _url_host(bind)
    return f"http://{host}:{web_port}/?url=" + quote(f"rerun+http://{host}:{grpc_port}/proxy", safe="")


def has_display() -> bool:
    """Whether a native window (or a browser window) can be opened here."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _die_with_parent() -> None:
    """In the child before exec (Linux): SIGTERM when the parent dies, so a killed
    ``ppc-mujoco view`` leaves no server behind."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _stop_group(proc: subprocess.Popen, *, grace: float = 10.0) -> None:
    """SIGTERM the process group of ``proc``, then SIGKILL what is left after ``grace`` s."""
    for sig, wait in ((signal.SIGTERM, grace), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(proc.pid, sig)
        except (ProcessLookupError, PermissionError):
            break
        try:
            proc.wait(timeout=wait)
        except subprocess.TimeoutExpired:
            continue
        # the leader is gone; wait for any other member of the group
        deadline = time.monotonic() + wait
        while time.monotonic() < deadline:
            try:
                os.killpg(proc.pid, 0)
            except (ProcessLookupError, PermissionError):
                return
            time.sleep(0.05)
    try:
        proc.wait(timeout=5)
    except subprocess.TimeoutExpired:
        pass


@contextmanager
def stopping_signals() -> Iterator[list[int]]:
    """While inside: SIGINT, SIGTERM and SIGHUP are noted (in the list yielded) instead of
    ending the process, so the caller can stop its server and clean up; the previous handlers
    are restored after. Outside the main thread nothing is installed."""
    noted: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield noted
        return
    previous = {s: signal.getsignal(s) for s in STOP_SIGNALS}

    def note(signum, frame):
        noted.append(signum)

    for s in STOP_SIGNALS:
        signal.signal(s, note)
    try:
        yield noted
    finally:
        for s, h in previous.items():
            signal.signal(s, h if h is not None else signal.SIG_DFL)


@dataclass
class WebViewer:
    """A running ``rerun --serve-web`` for one file: its ``url``, ports and process."""

    url: str
    web_port: int
    grpc_port: int
    proc: subprocess.Popen
    log: list[str]

    @classmethod
    def start(cls, rrd: Optional[Path], *, bind: str = "127.0.0.1", web_port: int = 0, grpc_port: int = 0,
              timeout: float = 60.0) -> WebViewer:
        """Start the server (ports 0: free ones) and wait until both ports accept connections.
        ``rrd`` None: an empty server that SDKs stream to (``grpc_url``), holding what they send
        for the viewers that connect, also after the stream ended."""
        web_port = web_port or free_port(bind if bind not in ("0.0.0.0", "::") else "127.0.0.1")
        grpc_port = grpc_port or free_port(bind if bind not in ("0.0.0.0", "::") else "127.0.0.1")
        if web_port == grpc_port:
            raise ViewerError(f"--port and --grpc-port must differ, both are {web_port}")
        cmd = rerun_command() + ["--serve-web", "--bind", bind, "--web-viewer-port", str(web_port),
                                 "--port", str(grpc_port)] + ([str(rrd)] if rrd is not None else [])
        proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                start_new_session=True, preexec_fn=_die_with_parent if sys.platform.startswith("linux") else None)
        log: list[str] = []
        threading.Thread(target=_collect, args=(proc, log), daemon=True).start()
        viewer = cls(web_url(bind, web_port, grpc_port), web_port, grpc_port, proc, log)
        host = _url_host(bind).strip("[]")
        deadline = time.monotonic() + timeout
        waiting = {web_port, grpc_port}
        while waiting:
            if proc.poll() is not None:
                raise ViewerError(f"the Rerun server ended at once (exit {proc.returncode}): {viewer.last_error()}")
            if time.monotonic() > deadline:
                viewer.stop()
                raise ViewerError(f"the Rerun server did not listen on port(s) {sorted(waiting)} within {timeout:g} s")
            for port in sorted(waiting):  # a copy: a port that answers is discarded from the set
                try:
                    socket.create_connection((host, port), timeout=0.5).close()
                    waiting.discard(port)
                except OSError:
                    pass
            time.sleep(0.1)
        return viewer

    @property
    def grpc_url(self) -> str:
        """Where an SDK streams to (``rr.GrpcSink``)."""
        return f"rerun+http://127.0.0.1:{self.grpc_port}/proxy"

    def last_error(self) -> str:
        lines = [_plain(line) for line in self.log if line.strip()]
        errors = [line for line in lines if "ERROR" in line or "rror" in line]
        return (errors or lines or ["no output"])[-1]

    def running(self) -> bool:
        return self.proc.poll() is None

    def stop(self) -> None:
        _stop_group(self.proc)


def _plain(line: str) -> str:
    """A log line without its ANSI colours."""
    return re.sub(r"\x1b\[[0-9;]*m", "", line).strip()


def _collect(proc: subprocess.Popen, log: list[str]) -> None:
    assert proc.stdout is not None
    for line in proc.stdout:
        log.append(line)
        del log[:-200]


def serve_web(rrd: Path, *, bind: str = "127.0.0.1", web_port: int = 0, grpc_port: int = 0, open_browser: bool = True,
              say: Callable[[str], None] = print, cleanup: Callable[[], None] = lambda: None) -> int:
    """Serve ``rrd`` in the web viewer until SIGINT, SIGTERM or SIGHUP (or the server ends);
    print the URL, open it where a browser can show it. Returns 0 on Ctrl-C, 128 + the
    signal for SIGTERM / SIGHUP, the server's own code if it ended by itself. ``cleanup`` runs
    after the server is gone (the caller's temporary files)."""
    with stopping_signals() as noted:
        try:
            viewer = WebViewer.start(rrd, bind=bind, web_port=web_port, grpc_port=grpc_port)
        except BaseException:
            cleanup()
            raise
        try:
            say(f"serving {rrd.name} in the Rerun web viewer: {viewer.url}")
            say(f"  (web viewer on port {viewer.web_port}, data on gRPC port {viewer.grpc_port}; Ctrl-C stops it)")
            if open_browser and has_display():
                webbrowser.open(viewer.url)
            while not noted and viewer.running():
                time.sleep(0.1)
        finally:
            viewer.stop()
            cleanup()
    if noted:
        return 0 if noted[0] == signal.SIGINT else 128 + int(noted[0])
    code = viewer.proc.returncode
    if code:
        raise ViewerError(f"the Rerun server ended with exit {code}: {viewer.last_error()}")
    return 0


def open_native(rrd: Path, *, cleanup: Callable[[], None] = lambda: None) -> int:
    """Open ``rrd`` in the native viewer and wait for it to close. Without a display, or
    when the viewer cannot open a window, raise ``ViewerError`` with the hint to use --web."""
    if not has_display():
        cleanup()
        raise ViewerError("no display here (neither DISPLAY nor WAYLAND_DISPLAY is set), so the native viewer "
                          "cannot open a window: use --web to serve the web viewer and open the printed URL")
    cmd = rerun_command() + [str(rrd)]
    with stopping_signals() as noted:
        proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True,
                                preexec_fn=_die_with_parent if sys.platform.startswith("linux") else None)
        lines: list[str] = []
        reader = threading.Thread(target=_forward, args=(proc, lines), daemon=True)
        reader.start()
        try:
            while not noted and proc.poll() is None:
                time.sleep(0.1)
        finally:
            if proc.poll() is None:
                _stop_group(proc)
            reader.join(timeout=2)
            cleanup()
    if noted:
        return 0 if noted[0] == signal.SIGINT else 128 + int(noted[0])
    if proc.returncode:
        text = " ".join(_plain(line) for line in lines[-20:]).lower()
        if any(k in text for k in _NO_WINDOW):
            raise ViewerError("the native viewer could not open a window (no usable display or GPU here): "
                              "use --web to serve the web viewer and open the printed URL")
        raise ViewerError(f"the Rerun viewer ended with exit {proc.returncode}: "
                          f"{_plain(lines[-1]) if lines else 'no output'}")
    return 0


def spawn_native(*, timeout: float = 60.0) -> str:
    """Start a native viewer that listens for a stream (it stays open after the run; closing
    its window ends it) and return its gRPC URL. Without a display: ``ViewerError`` with the
    hint to use --serve-web."""
    if not has_display():
        raise ViewerError("no display here (neither DISPLAY nor WAYLAND_DISPLAY is set), so --spawn cannot open "
                          "the native viewer: use --serve-web and open the printed URL, or --connect URL")
    port = free_port()
    proc = subprocess.Popen(rerun_command() + ["--port", str(port), "--expect-data-soon"], stdin=subprocess.DEVNULL,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + timeout
    while True:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
            return f"rerun+http://127.0.0.1:{port}/proxy"
        except OSError:
            if proc.poll() is not None:
                raise ViewerError(f"the native viewer ended at once (exit {proc.returncode}): use --serve-web") from None
            if time.monotonic() > deadline:
                raise ViewerError(f"the native viewer did not listen on port {port} within {timeout:g} s") from None
            time.sleep(0.1)


def wait_for_stop(viewer: WebViewer, say: Callable[[str], None] = print) -> int:
    """Keep ``viewer`` serving until SIGINT, SIGTERM or SIGHUP, then stop it; the exit code as
    for ``serve_web``."""
    with stopping_signals() as noted:
        try:
            say(f"the viewer keeps serving at {viewer.url} (Ctrl-C stops it)")
            while not noted and viewer.running():
                time.sleep(0.1)
        finally:
            viewer.stop()
    if noted:
        return 0 if noted[0] == signal.SIGINT else 128 + int(noted[0])
    return 0


#: Lines of the native viewer's log that are not the user's business: its INFO and lower
#: lines (start-up, the gRPC listener) and its warning about running inside a container.
_CHATTER = re.compile(r"^\S*\s+(INFO|DEBUG|TRACE)\b|inside a Docker container")


def _forward(proc: subprocess.Popen, lines: list[str]) -> None:
    """Pass the viewer's warnings and errors on (they may matter to the user), not its
    chatter nor what says it has no window (``open_native`` says that in one line), and keep
    the log's end."""
    assert proc.stderr is not None
    for line in proc.stderr:
        lines.append(line)
        del lines[:-50]
        low = line.lower()
        if not any(k in low for k in _NO_WINDOW) and not _CHATTER.search(_plain(line)):
            sys.stderr.write(line)


def verify_rrd(path: Path) -> Optional[str]:
    """``None`` if ``rerun rrd verify`` accepts the file, else its reason in one line."""
    proc = subprocess.run(rerun_command() + ["rrd", "verify", str(path)], capture_output=True, text=True)
    if proc.returncode == 0 and "1 file verified" in proc.stdout + proc.stderr:
        return None
    why = [_plain(line) for line in (proc.stderr + proc.stdout).splitlines()
           if line.strip() and not line.startswith("Error: Verification failed")]
    return why[-1] if why else "failed"
