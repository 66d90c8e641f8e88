"""Time in the recordings: the Rerun file's ``step`` timeline beside ``time`` (read back with the
Rerun CLI of this environment), and the MCAP's convention (log times = simulation time, with
``/clock``)."""

from __future__ import annotations

import re
import shutil
import subprocess

import numpy as np
import pytest

from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.sinks.mcap import McapSink, read_recording
from ppc_mujoco.sinks.rerun import STEP_TIMELINE, TIMELINE, RerunSink
from ppc_mujoco.spec.scenario import load_scenario


def _rows(text: str, entity: str) -> list[tuple[int, str]]:
    """(step, time) of every row of ``entity``'s data chunks in ``rerun rrd print -vvv``."""
    out = []
    for chunk in re.split(r"\n(?=Chunk\()", text):
        if re.match(rf"Chunk\(\S+\) with \d+ rows .* - {re.escape(entity)} - ", chunk) and "Scalars:scalars" in chunk:
            head = re.search(r"│ │ RowId\s+┆(.*)│ │", chunk).group(1)
            names = [c.strip() for c in head.split("┆")]
            for line in re.findall(r"│ │ row_\S+\s+┆(.*)│ │", chunk):
                cells = dict(zip(names, (c.strip() for c in line.split("┆"))))
                out.append((int(cells[STEP_TIMELINE]), cells[TIMELINE]))
    return out


def test_rerun_has_a_step_timeline_beside_time(short_scenario, tmp_path):
    rerun = shutil.which("rerun")
    if rerun is None:
        pytest.skip("rerun CLI not on PATH")
    path = short_scenario(0.3, name="tenth", **{"on_violation: continue": "on_violation: continue\noutput:\n  every: 10"})
    scenario = load_scenario(path)
    simulate(scenario, sinks=[RerunSink(tmp_path / "tenth.rrd"), McapSink(tmp_path / "tenth.mcap")])
    text = subprocess.run([rerun, "rrd", "print", "-vvv", str(tmp_path / "tenth.rrd")], capture_output=True, text=True,
                          timeout=120, check=True).stdout
    rows = _rows(text, "/lyapunov")
    # every 10th control step is recorded: step k = 0, 10, 20, ... at t = k ms
    assert [k for k, _ in rows] == list(range(0, 300, 10))
    assert rows[1][1] == "PT0.01S" and rows[-1][1] == "PT0.29S"
    # and the MCAP's log times are the simulation time of the same steps (the contract's convention)
    rec = read_recording(tmp_path / "tenth.mcap")
    np.testing.assert_array_equal(rec.step_times, np.arange(0, 300, 10) * 1_000_000)
    assert rec.message_counts["/clock"] == 30
