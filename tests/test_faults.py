"""Faults during a run: a soft servo that pushes the error out of the envelope, a
singular estimated Jacobian, the projection of φ̂. Each occurrence is an event, the run
ends as the scenario says, and nothing non-finite reaches MuJoCo or the recording.
And a controller that does not fit the arm is refused before the first step."""

import itertools
import shutil
import subprocess
import sys

import numpy as np
import pytest
import yaml

from ppc_mujoco.kernels import PPC, Dims, Observation, Output, new_work
from ppc_mujoco.kernels.events import new_event_buffer
from ppc_mujoco.maths.kinematics import planar_two_link
from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.simulation.record import STEP_NAMES
from ppc_mujoco.sinks.mcap import RESULT_METADATA_NAME, McapSink
from ppc_mujoco.spec.scenario import load_scenario
from ppc_mujoco.spec.variants import variant

from .conftest import ROOT, SCENARIOS, read_generic


def run_cli(*args):
    exe = shutil.which("ppc-mujoco")
    cmd = [exe] if exe else [sys.executable, "-m", "ppc_mujoco"]
    return subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=300)


def read_recording(path):
    return read_generic(path)


def assert_complete_and_finite(steps, n_expected):
    stamps = np.array([s for s, _ in steps])
    assert len(steps) == n_expected
    np.testing.assert_array_equal(stamps, np.arange(n_expected) * 1_000_000)
    for f in STEP_NAMES:
        values = np.array([np.asarray(getattr(d, f), dtype=float) for _, d in steps])
        assert np.all(np.isfinite(values)), f"non-finite {f}"


def soft_servo_text(**replace):
    text = (SCENARIOS / "soft_servo.yaml").read_text()
    text = text.replace("../models/", str(SCENARIOS.parent / "models") + "/")
    for old, new in replace.items():
        assert old in text, old
        text = text.replace(old, new)
    return text


def test_soft_servo_as_shipped_stops_at_the_crossing_exit_3(tmp_path):
    proc = run_cli("run", str(SCENARIOS / "soft_servo.yaml"), "--out", str(tmp_path))
    assert proc.returncode == 3, proc.stderr
    assert "Traceback" not in proc.stderr and "stopped" in proc.stdout and "bound_crossed" in proc.stdout
    steps, events, meta = read_recording(tmp_path / "soft_servo.mcap")
    assert [e.kind for e in events] == ["bound_crossed", "run_stopped"]
    t_cross = events[0].t
    assert 0.3 < t_cross < 1.0  # within the first second, as the scenario says
    # Every step up to and including the crossing step, nothing after it.
    assert steps[-1][1].t == pytest.approx(t_cross)
    assert_complete_and_finite(steps, round(t_cross / 0.001) + 1)
    last = steps[-1][1]
    assert np.any(np.abs(last.e) >= np.asarray(last.delta))
    assert meta[RESULT_METADATA_NAME]["status"] == "stopped"
    assert (tmp_path / "soft_servo.rrd").stat().st_size > 10_000
    assert not list(tmp_path.glob("*.partial"))


def test_soft_servo_continue_records_every_crossing_and_stays_finite(tmp_path):
    path = tmp_path / "soft_continue.yaml"
    path.write_text(soft_servo_text(**{"on_violation: stop": "on_violation: continue", "duration: 10.0": "duration: 3.0",
                                       "name: soft_servo": "name: soft_continue"}))
    proc = run_cli("run", str(path), "--out", str(tmp_path), "--no-rrd")
    assert proc.returncode == 0, proc.stderr  # ran as specified: to the end
    assert "LEFT" in proc.stdout
    steps, events, meta = read_recording(tmp_path / "soft_continue.mcap")
    assert_complete_and_finite(steps, 3000)
    kinds = [e.kind for e in events]
    assert "bound_crossed" in kinds and "bound_reentered" in kinds and "run_stopped" not in kinds
    # Each event's time is a logged step at which that axis is outside (crossed) or inside (re-entered).
    by_t = {round(d.t, 6): d for _, d in steps}
    for ev in events:
        d = by_t[round(ev.t, 6)]
        i = int(ev.message.split("|e_")[1].split("|")[0]) - 1
        outside = abs(d.e[i]) >= d.delta[i]
        assert outside == (ev.kind == "bound_crossed"), ev.message
    assert meta[RESULT_METADATA_NAME]["status"] == "completed"


def test_outside_the_envelope_the_command_is_finite_and_kappa_capped():
    # The compiled step of ppc (what the loop calls every control step) on errors on the
    # bound and far outside it.
    chain = planar_two_link()
    dims = Dims(n=2, m=2, p=2, period=0.001, param_names=("L1", "L2"), chain=chain)
    params = PPC.Params(k=[1.0, 1.0], Gamma=[30.0, 30.0], phi_hat0=[0.5, 0.3])
    delta = np.array([0.02, 0.01])
    q = np.array([0.135, 1.82])
    x = np.array([0.44, 0.45])
    for e in ([0.02, 0.0], [0.5, -3.0], [1e6, 1e6]):  # on the bound, far outside
        e = np.array(e)
        par, st = PPC.pack([params], [dims])
        obs = Observation(q=q.copy(), x=x.copy(), x_d=x + e, xdot_d=np.zeros(2), e=e.copy(), e_true=e.copy(),
                          upper=delta.copy(), lower=delta.copy(), log_rate=np.zeros(2), steady_upper=delta.copy(),
                          steady_lower=delta.copy(), period=np.array([dims.period]))
        out = Output(np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2))
        ev = new_event_buffer(1, 16)
        assert PPC.step(par, st, 0, 0, 0.0, obs, new_work(chain, 2, 2, 2), out, ev) == 0
        assert np.all(np.isfinite(out.u)) and np.all(np.isfinite(st.phi_hat))
        np.testing.assert_array_equal(out.kappa[np.abs(e) >= delta], 1000.0)  # kappa_max = 1/T
        assert np.isfinite(PPC.lyapunov(par, st, 0, obs, out, np.array([0.6, 0.4])))


def test_outside_the_envelope_in_a_run_kappa_sits_at_its_cap():
    # The same in a real run: the soft servo leaves the envelope; at every logged step
    # where the measured |e_i| is on or outside its bound, kappa_i is the cap 1/T.
    s = variant(SCENARIOS / "soft_servo.yaml", {"duration": 3.0, "on_violation": "continue"})
    r = simulate(s)
    assert r.success
    e, delta, kappa = (r.log.column(f) for f in ("e", "delta", "kappa"))
    outside = np.abs(e) >= delta
    assert outside.any()
    np.testing.assert_array_equal(kappa[outside], 1000.0)
    assert np.all(kappa <= 1000.0)
    for f in ("u", "phi_hat", "lyapunov", "kappa", "tau_servo", "tau_acting"):
        assert np.all(np.isfinite(r.log.column(f))), f


def test_phi_projection_is_logged_on_entering_and_leaving_not_every_step(tmp_path):
    path = tmp_path / "soft_bounded.yaml"
    path.write_text(soft_servo_text(**{"  # phi_bounds:": "  phi_bounds:", "duration: 10.0": "duration: 3.0",
                                       "on_violation: stop": "on_violation: continue"}))
    result = simulate(load_scenario(path), sinks=[McapSink(tmp_path / "b.mcap")])
    phi = result.log.column("phi_hat")
    assert np.all(phi >= 0.1) and np.all(phi <= 1.0)
    proj = [e for e in result.events if e.kind in ("phi_projected", "phi_released")]
    assert proj and len(proj) < result.log.count / 20
    for name in ("L1", "L2"):  # per parameter, projected and released alternate
        kinds = [e.kind for e in proj if f"estimate {name}" in e.message]
        assert all(a != b for a, b in itertools.pairwise(kinds)) and (not kinds or kinds[0] == "phi_projected")
    first = next(e for e in proj if e.kind == "phi_projected")
    assert f"at t = {first.t:.4f} s" in first.message
    steps, events, _ = read_recording(tmp_path / "b.mcap")
    assert [e.kind for e in events] == [e.kind for e in result.events]
    assert_complete_and_finite(steps, 3000)


def out_of_reach(singular: str):
    """The ideal arm sent towards a point out of its reach (1.08 m > 0.6 + 0.4 m): it
    stretches and Ĵ turns singular."""
    return variant(SCENARIOS / "paper.yaml", {
        "engine": "kinematic", "duration": 1.0, "bounds.Delta": [1.0, 1.0],
        "trajectory": {"name": "point", "position": [0.9, 0.6]},
        "controller.singular": singular, "controller.phi_hat0": [0.6, 0.4], "controller.min_det": 1e-3,
    })


def test_singular_jacobian_stop_ends_the_run_with_an_event():
    result = out_of_reach("stop")
    result = simulate(result)
    assert result.status == "stopped"
    assert [e.kind for e in result.events] == ["singular_jacobian"]
    assert np.all(np.isfinite(result.log.column("u")))


def test_singular_jacobian_hold_keeps_the_last_finite_command():
    result = simulate(out_of_reach("hold"))
    assert result.status == "completed" and result.log.count == 1000
    kinds = [e.kind for e in result.events]
    assert kinds[0] == "singular_jacobian" and "singular_released" in kinds
    assert all(a != b for a, b in itertools.pairwise(kinds))  # only on a change
    u = result.log.column("u")
    assert np.all(np.isfinite(u))
    k = int(round(result.events[0].t / 0.001))
    np.testing.assert_array_equal(u[k], u[k - 1])  # the held command


# --- refused before the first step ----------------------------------------------

def square_law_on_the_redundant_arm(tmp_path):
    """scenarios/three_link_redundant.yaml with the square-Jacobian ``ppc`` (and without the
    null-space keys it does not take): 3 joints for 2 task axes."""
    doc = yaml.safe_load((SCENARIOS / "three_link_redundant.yaml").read_text())
    doc["controller"]["name"] = "ppc"
    for key in ("null_space", "null_gain", "sigma_min", "damping", "q_rest"):
        doc["controller"].pop(key, None)
    doc["model"] = str(ROOT / "models" / "three_link.xml")
    doc["duration"] = 1.0
    path = tmp_path / "square_on_redundant.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def assert_refused_naming_the_controller(proc, path):
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr + proc.stdout
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert f"{path}: controller.name: " in lines[0] and "ppc_redundant" in lines[0], lines[0]


def test_square_law_on_a_redundant_arm_is_refused_by_validate(tmp_path):
    path = square_law_on_the_redundant_arm(tmp_path)
    proc = run_cli("validate", str(path))
    assert_refused_naming_the_controller(proc, path)
    assert "ok" not in proc.stdout


def test_square_law_on_a_redundant_arm_is_refused_by_run(tmp_path):
    path = square_law_on_the_redundant_arm(tmp_path)
    out = tmp_path / "out"
    proc = run_cli("run", str(path), "--out", str(out))
    assert_refused_naming_the_controller(proc, path)
    assert not list(tmp_path.rglob("*.partial"))
    assert not list(tmp_path.rglob("*.mcap")) and not list(tmp_path.rglob("*.rrd"))
