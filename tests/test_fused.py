"""The fused two-link law against the general path of laws.py and the controllers, and
the fused engine loop against the general loop."""

import dataclasses

import numpy as np
import pytest

from ppc_mujoco.controllers import ControlContext, ConstantGainController, PPCController
from ppc_mujoco.engines import STEP_FIELDS, simulate
from ppc_mujoco.fused import ARRAY, SCALAR, step
from ppc_mujoco.scenario import load_scenario

from .conftest import SCENARIOS

CTX = ControlContext(n_joints=2, n_task=2, delta=np.array([0.02, 0.01]), period=1e-3)


def controllers():
    yield PPCController(PPCController.Params(k=[1.0, 2.0], Gamma=[30.0, 10.0], phi_hat0=[0.3, 0.5]), CTX)
    yield PPCController(
        PPCController.Params(k=[1.0, 2.0], Gamma=[30.0, 10.0], phi_hat0=[0.3, 0.5], phi_bounds=([0.1, 0.1], [0.31, 0.52])), CTX
    )
    yield ConstantGainController(ConstantGainController.Params(kappa=[0.8, 1.5], Gamma=[30.0, 30.0], phi_hat0=[0.2, 0.2]), CTX)


@pytest.mark.parametrize("controller", list(controllers()), ids=["ppc", "ppc_box", "constant_gain"])
def test_fused_step_matches_the_controller_on_floats_and_arrays(controller):
    rng = np.random.default_rng(3)
    law = controller.fused_law()
    if controller.phi_lo is not None:  # the projection logs events: the general path only
        assert law is None
        return
    phi_true = np.array([0.6, 0.4])
    n = 200
    q = rng.uniform([-1, 0.3], [1, 2.5], (n, 2))
    x = rng.uniform(0.2, 0.7, (n, 2))
    x_d = x + rng.uniform(-1, 1, (n, 2)) * CTX.delta * 1.2  # some outside the envelope
    xdot_d = rng.normal(size=(n, 2)) * 0.3
    arr = step(ARRAY, law, *q.T, *x.T, *x_d.T, *xdot_d.T, np.full(n, controller.phi_hat0[0]), np.full(n, controller.phi_hat0[1]), *np.tile(phi_true, (n, 1)).T)
    for i in range(n):
        controller.reset()
        u = controller.compute(0.0, q[i], x[i], x_d[i], xdot_d[i])
        sig = controller.signals()
        v = controller.lyapunov(x_d[i] - x[i], phi_true)
        sc = step(SCALAR, law, *q[i], *x[i], *x_d[i], *xdot_d[i], *controller.phi_hat0.tolist(), *phi_true)
        # floats and arrays: bit for bit
        assert sc[:7] == tuple(float(a[i]) for a in arr[:7]) and (sc[7] == arr[7][i] or np.isinf(sc[7]))
        # against the general path: to rounding
        np.testing.assert_allclose(sc[0:2], u, rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(sc[2:4], sig["kappa"], rtol=1e-13)
        np.testing.assert_allclose(sc[4:6], controller.phi_hat, rtol=1e-12)
        assert np.isfinite(v) and sc[7] == pytest.approx(v, rel=1e-9)  # finite outside the envelope too


@pytest.mark.parametrize("name", ["paper", "paper_constant_gain"])
@pytest.mark.parametrize("engine", ["mujoco", "kinematic"])
def test_fused_loop_matches_the_general_loop(name, engine):
    s = dataclasses.replace(load_scenario(SCENARIOS / f"{name}.yaml"), duration=3.0).with_engine(engine)
    a, b = simulate(s), simulate(s, fused=False)
    assert (a.status, a.log.count) == (b.status, b.log.count)
    assert [(e.t, e.kind) for e in a.events] == [(e.t, e.kind) for e in b.events]
    for f in STEP_FIELDS:
        np.testing.assert_allclose(a.log.column(f), b.log.column(f), rtol=1e-10, atol=1e-9 if f == "tau" else 1e-13, err_msg=f)  # tau = kv (u - qdot): kv ~ 2000 amplifies rounding
    np.testing.assert_allclose(a.context.controller.phi_hat, b.context.controller.phi_hat, rtol=1e-12)


def test_fused_loop_stops_like_the_general_loop():
    s = dataclasses.replace(load_scenario(SCENARIOS / "paper_constant_gain.yaml"), duration=3.0, on_violation="stop")
    a, b = simulate(s), simulate(s, fused=False)
    assert a.status == b.status == "stopped" and a.log.count == b.log.count
    assert [e.kind for e in a.events] == [e.kind for e in b.events] == ["bound_crossed", "run_stopped"]
    assert a.message == b.message


def test_rerun_poses_from_the_batch_equal_mj_kinematics_per_row(tmp_path):
    import mujoco

    from ppc_mujoco.recording.rerun import RerunSink

    s = dataclasses.replace(load_scenario(SCENARIOS / "paper.yaml"), duration=1.2)
    result = simulate(s)
    sink = RerunSink(tmp_path / "a.rrd")
    sink.begin(result.context)
    q = result.log.column("q")
    for rows in (q[:1000], q[1000:]):  # a full block, then a shorter one on the same batch
        pos, quat, site = sink._poses(rows)
        data = mujoco.MjData(sink.model)
        for i in range(0, len(rows), 37):
            data.qpos[result.context.arm.qpos_adr] = rows[i]
            mujoco.mj_kinematics(sink.model, data)
            assert np.array_equal(pos[i], data.xpos[sink.bodies]) and np.array_equal(quat[i], data.xquat[sink.bodies])
            assert np.array_equal(site[i], data.site_xpos[result.context.arm.site_id])
    sink.end(result)


def test_a_row_interrupted_before_its_servo_force_is_committed_with_zero_force():
    """A signal inside mj_step2 arrives after the step's row is buffered but before its
    force is known: the row is kept (tau 0, as the general loop leaves it), not lost."""
    from ppc_mujoco.engines import StepLog
    from ppc_mujoco.fused_loop import ROW_WIDTH, _commit

    log = StepLog(3, 2, 2, 2)
    full = [float(i) for i in range(ROW_WIDTH)]
    buf = full + full[: ROW_WIDTH - 2]
    _commit(buf, log, np.array([0.02, 0.01]))
    assert log.count == 2 and buf == []
    np.testing.assert_array_equal(log.tau[0], full[-2:])
    np.testing.assert_array_equal(log.tau[1], [0.0, 0.0])
    np.testing.assert_array_equal(log.q[1], full[1:3])
