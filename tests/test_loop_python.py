"""The one compiled loop (``simulation.loop``) against itself run as plain Python
(``NUMBA_DISABLE_JIT=1``, what a user steps through in a debugger), the Rerun sink's
block-wise poses against ``mj_kinematics``, and the row of a step whose force is never
computed.

(There used to be a fused fast path checked against the general one here; there is one
path now, so those comparisons are gone with it.)"""

import dataclasses
import json
import os
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.sinks.rerun import RerunSink
from ppc_mujoco.spec.scenario import load_scenario
from ppc_mujoco.spec.variants import variant

from .conftest import ROOT, SCENARIOS

COLUMNS = ("u", "phi_hat", "e_true", "lyapunov", "kappa", "q_true", "tau_servo", "tau_acting")

#: (scenario file, overrides): short runs of each controller, both engines, a funnel, a stop.
CASES = {
    "paper": ("paper.yaml", {"duration": 0.3}),
    "paper_kinematic": ("paper.yaml", {"duration": 0.3, "engine": "kinematic"}),
    "three_link_redundant": ("three_link_redundant.yaml", {"duration": 0.3}),
    "funnel": ("funnel.yaml", {"duration": 0.3}),
    # the rivals share ppc's Arrays type: the law is picked by the name in it, in Python too
    "funnel_bechlioulis_rovithakis": ("funnel.yaml", {"duration": 0.3, "controller.name": "bechlioulis_rovithakis"}),
    "paper_funnel_controller": ("paper.yaml", {"duration": 0.3, "controller.name": "funnel_controller"}),
    "constant_gain_stop": ("paper_constant_gain.yaml", {"duration": 3.0, "on_violation": "stop"}),
}

#: Run in a child process with NUMBA_DISABLE_JIT=1: the same runs, their columns into an .npz.
CHILD = """
import json, sys
import numpy as np
from numba.core import config
from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.spec.variants import variant

assert config.DISABLE_JIT, "NUMBA_DISABLE_JIT was not seen"
cases, columns, out = json.loads(sys.argv[1]), json.loads(sys.argv[2]), sys.argv[3]
arrays, info = {}, {}
for name, (path, overrides) in cases.items():
    r = simulate(variant(path, overrides))
    for c in columns:
        arrays[f"{name}/{c}"] = r.log.column(c)
    info[name] = {"status": r.status, "message": r.message, "count": r.log.count,
                  "events": [[e.t, e.kind, e.message] for e in r.events]}
np.savez(out, **arrays)
with open(out + ".json", "w") as f:
    json.dump(info, f)
"""


@pytest.fixture(scope="module")
def python_runs(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("python_loop") / "runs.npz")
    cases = {name: (str(SCENARIOS / path), overrides) for name, (path, overrides) in CASES.items()}
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    p = subprocess.run([sys.executable, "-c", CHILD, json.dumps(cases), json.dumps(COLUMNS), out], capture_output=True, text=True,
                       cwd=ROOT, env=env, timeout=900)
    assert p.returncode == 0, p.stderr
    with open(out + ".json") as f:
        info = json.load(f)
    return np.load(out), info


@pytest.mark.parametrize("name", list(CASES))
def test_the_loop_run_as_python_gives_the_compiled_result(python_runs, name):
    arrays, info = python_runs
    path, overrides = CASES[name]
    r = simulate(variant(SCENARIOS / path, overrides))
    py = info[name]
    assert (r.status, r.message, r.log.count) == (py["status"], py["message"], py["count"])
    assert [[e.t, e.kind, e.message] for e in r.events] == py["events"]
    worst = {c: float(np.max(np.abs(r.log.column(c) - arrays[f"{name}/{c}"]), initial=0.0)) for c in COLUMNS}
    for c in COLUMNS:  # bit for bit: the same arithmetic in the same order
        np.testing.assert_array_equal(r.log.column(c), arrays[f"{name}/{c}"], err_msg=f"{c}; largest differences {worst}")


def test_a_step_whose_force_is_never_computed_is_kept_with_zero_force():
    """``on_violation: stop`` ends the run on the crossing step: that row is recorded (the
    bound it broke is in it), its u is not applied, so its servo force is 0."""
    s = dataclasses.replace(load_scenario(SCENARIOS / "paper_constant_gain.yaml"), duration=3.0, on_violation="stop")
    r = simulate(s)
    assert r.status == "stopped" and [e.kind for e in r.events] == ["bound_crossed", "run_stopped"]
    log = r.log
    last = log.count - 1
    assert log.t[last] == pytest.approx(r.events[0].t)
    e, delta = log.column("e_true"), log.column("delta")
    assert np.any(np.abs(e[last]) >= delta[last]) and np.all(np.abs(e[:last]) < delta[:last])
    np.testing.assert_array_equal(log.column("tau_servo")[last], [0.0, 0.0])
    assert np.all(np.any(log.column("tau_servo")[1:last] != 0.0, axis=1))


def test_rerun_poses_equal_mj_kinematics_per_row(tmp_path):
    """The sink draws the arm from poses computed for a whole block at once
    (``simulation.poses.PoseSampler``): each row is what ``mj_kinematics`` gives at that q."""
    s = dataclasses.replace(load_scenario(SCENARIOS / "paper.yaml"), duration=1.2)
    result = simulate(s)
    sink = RerunSink(tmp_path / "a.rrd")
    sink.begin(result.setup)
    arm = result.setup.arm
    q = result.log.column("q_true")
    for rows in (q[:1000], q[1000:]):  # a full block, then a shorter one on the same sampler
        pos, quat, site = sink.poses(rows)
        data = mujoco.MjData(sink.model)
        for i in range(0, len(rows), 37):
            data.qpos[arm.qpos_adr] = rows[i]
            mujoco.mj_kinematics(sink.model, data)
            assert np.array_equal(pos[i], data.xpos[sink.bodies]) and np.array_equal(quat[i], data.xquat[sink.bodies])
            assert np.array_equal(site[i], data.site_xpos[arm.site_id])
    sink.end(result)
    sink.commit()  # the engine does this once every sink of a run has ended
    assert (tmp_path / "a.rrd").is_file()
