"""Live: ``run --foxglove`` streams the run over foxglove-sdk's WebSocket server (loopback), paced
by ``--realtime``; a client of the Foxglove WebSocket protocol (``websockets``) subscribes to
every channel and decodes what it gets with the ROS 2 decoder of ``mcap-ros2-support``."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import struct
import subprocess
import sys
import time

import numpy as np
import pytest
from mcap_ros2._dynamic import generate_dynamic
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from ppc_mujoco.apps.live import Pacer, both

TOPICS = {"/ppc/step", "/ppc/events", "/joint_states", "/tf", "/tf_static", "/clock", "/ppc/scene"}


def _cli():
    exe = shutil.which("ppc-mujoco")
    return [exe] if exe else [sys.executable, "-m", "ppc_mujoco"]


def test_pacer_sleeps_until_the_wall_clock_has_caught_up():
    now = [100.0]
    slept = []

    def sleep(s):
        slept.append(s)
        now[0] += s

    pacer = Pacer(0.001, 2.0, clock=lambda: now[0], sleep=sleep)
    # the first block (sent) starts the clock, start-up and compilation not counted: the
    # second is due 1000 steps of 1 ms at 2x later
    pacer(1000)
    assert slept == [pytest.approx(0.5)]
    now[0] += 0.1  # the second block took 0.1 s to step: 0.4 s more until the third is due
    pacer(1000)
    assert slept == [pytest.approx(0.5), pytest.approx(0.4)]
    now[0] += 2.0  # behind: no sleep
    pacer(1000)
    assert len(slept) == 2
    with pytest.raises(ValueError):
        Pacer(0.001, 0.0)
    calls = []
    assert both(None, None) is None
    both(calls.append, None, lambda n: calls.append(-n))(5)
    assert calls == [5, -5]


def _receive(url: str, deadline: float):
    """Every message of every channel until the server closes: ``{topic: [(arrival, log_time,
    payload)]}`` and the channels' schemas."""
    channels: dict[int, dict] = {}
    subs: dict[int, str] = {}
    got: dict[str, list] = {}
    with connect(url, subprotocols=["foxglove.sdk.v1", "foxglove.websocket.v1"], max_size=None, open_timeout=30) as ws:
        while time.monotonic() < deadline:
            try:
                msg = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
            except (ConnectionClosed, TimeoutError):
                break
            if isinstance(msg, str):
                op = json.loads(msg)
                if op["op"] == "advertise":
                    channels.update({c["id"]: c for c in op["channels"]})
                    if {c["topic"] for c in channels.values()} >= TOPICS and not subs:
                        time.sleep(0.3)  # the server registers a channel just after advertising it
                        for c in channels.values():
                            subs[len(subs)] = c["topic"]
                        ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                            {"id": k, "channelId": cid} for k, cid in enumerate(channels)]}))
            else:
                opcode, sub, log_time = struct.unpack_from("<BIQ", msg)
                assert opcode == 1
                got.setdefault(subs[sub], []).append((time.monotonic(), log_time, msg[13:]))
    schemas = {c["topic"]: (c["schemaName"], c["schema"], c["encoding"]) for c in channels.values()}
    return got, schemas


def test_run_foxglove_streams_every_step_paced_to_a_client(short_scenario, tmp_path):
    scen = short_scenario(duration=2.0)
    proc = subprocess.Popen([*_cli(), "run", str(scen), "--out", str(tmp_path / "out"), "--no-rrd", "-q",
                             "--foxglove", "--foxglove-port", "0", "--foxglove-wait", "60", "--realtime", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        assert proc.stdout is not None
        first = proc.stdout.readline()
        m = re.match(r"streaming the run to Foxglove: (ws://127\.0\.0\.1:\d+) ", first)
        assert m, first + (proc.stderr.read() if proc.stderr else "")
        got, schemas = _receive(m.group(1), time.monotonic() + 240)
        assert proc.wait(timeout=120) == 0, proc.stderr.read() if proc.stderr else ""
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert set(schemas) == TOPICS and all(enc == "cdr" for _, _, enc in schemas.values())
    decode = {topic: generate_dynamic(name, text)[name] for topic, (name, text, _) in schemas.items()}
    steps = [decode["/ppc/step"](p) for _, _, p in got["/ppc/step"]]
    # every step, in order, decoded by the standard decoder, log time = simulation time
    assert len(steps) == 2000
    t = np.array([s.t for s in steps])
    np.testing.assert_allclose(t, np.arange(2000) * 1e-3, atol=1e-12)
    assert [lt for _, lt, _ in got["/ppc/step"]] == [round(x * 1e9) for x in t]
    assert len(got["/joint_states"]) == len(got["/tf"]) == len(got["/clock"]) == 2000
    js = decode["/joint_states"](got["/joint_states"][-1][2])
    np.testing.assert_array_equal(js.position, steps[-1].q_true)
    tf = decode["/tf"](got["/tf"][0][2])
    assert {tr.header.frame_id for tr in tf.transforms} >= {"world"}
    assert decode["/tf_static"](got["/tf_static"][0][2]).transforms
    # paced: 2 s of simulated time at 2x, the first block unpaced, is at least 0.5 s of wall clock
    arrivals = [a for a, _, _ in got["/ppc/step"]]
    assert arrivals[-1] - arrivals[0] > 0.45, arrivals[-1] - arrivals[0]


def test_foxglove_port_taken_is_one_line(short_scenario, tmp_path):
    import socket

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        proc = subprocess.run([*_cli(), "run", str(short_scenario(duration=0.2)), "--out", str(tmp_path), "-q",
                               "--foxglove", "--foxglove-port", str(port)], capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0 and "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"ppc-mujoco: error: cannot serve Foxglove on 127.0.0.1:{port}: "), proc.stderr
    assert not list(tmp_path.glob("*.mcap"))
