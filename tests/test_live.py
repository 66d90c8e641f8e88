"""Live viewing: ``ppc-mujoco run --serve-web`` streams the run to a Rerun server while it
goes, in blocks, and keeps serving after it until a signal; ``--spawn`` without a display
says what to use instead. The data a late viewer gets is read back with the Rerun CLI of
this environment (``rerun URL --save FILE``, on a free port of its own)."""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import time

from ppc_mujoco.apps.viewer import free_port, rerun_command

from .test_viewer import gone, ports_of


def _cli():
    exe = shutil.which("ppc-mujoco")
    return [exe] if exe else [sys.executable, "-m", "ppc_mujoco"]


def test_run_serve_web_streams_the_run_in_blocks_and_serves_until_sigterm(short_scenario, tmp_path):
    scen = short_scenario(duration=5.0)
    proc = subprocess.Popen([*_cli(), "run", str(scen), "--out", str(tmp_path / "out"), "--serve-web", "--no-open"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    saver = None
    try:
        assert proc.stdout is not None
        first = proc.stdout.readline()
        assert first.startswith("streaming the run to the Rerun web viewer: http://127.0.0.1:"), first
        url = re.search(r"(http://\S+)", first).group(1)
        lines = [first]
        while "keeps serving" not in lines[-1]:
            lines.append(proc.stdout.readline())
            assert lines[-1], "".join(lines) + (proc.stderr.read() if proc.stderr else "")
        assert "completed (5000 steps" in "".join(lines)
        web, grpc = ports_of(url)
        # a viewer that connects after the run still gets all of it
        copy = tmp_path / "late.rrd"
        saver = subprocess.Popen(rerun_command() + [f"rerun+http://127.0.0.1:{grpc}/proxy", "--save", str(copy),
                                                    "--port", str(free_port())],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        size, deadline = -1, time.time() + 60
        while time.time() < deadline:
            time.sleep(1.0)
            now = copy.stat().st_size if copy.exists() else 0
            if now > 500_000 and now == size:
                break
            size = now
        os.killpg(saver.pid, signal.SIGTERM)
        saver.wait(timeout=30)
        stats = subprocess.run(rerun_command() + ["rrd", "stats", str(copy)], capture_output=True, text=True, timeout=120)
        text = stats.stdout + stats.stderr
        for entity in ("/error/e1", "/error/e2", "/u", "/phi_hat/estimate", "/world/arm", "/events"):
            assert entity in text, entity
        chunks = int(re.search(r"/u: (\d+)", text).group(1))
        assert chunks >= 5, text  # 5000 steps streamed in blocks of 1000, not in one piece at the end
    finally:
        if saver is not None and saver.poll() is None:
            os.killpg(saver.pid, signal.SIGKILL)
        proc.send_signal(signal.SIGTERM)
        code = proc.wait(timeout=60)
    assert code == 143, proc.stderr.read() if proc.stderr else ""
    assert gone((web, grpc))
    assert (tmp_path / "out" / "short.rrd").stat().st_size > 100_000  # the file is written as well


def test_spawn_without_a_display_says_what_to_use(short_scenario, tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.run([*_cli(), "run", str(short_scenario(duration=0.1)), "--out", str(tmp_path), "--spawn"],
                          capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "--serve-web" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
