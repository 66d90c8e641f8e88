"""The paper's experiment in both engines: the claims of Sec. V, and the physics run
against the ideal one."""

import numpy as np
import pytest

from ppc_mujoco.maths.kinematics import forward, planar_two_link
from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.spec.scenario import load_scenario

from .conftest import SCENARIOS

DELTA = np.array([0.02, 0.01])
PHI_TRUE = np.array([0.6, 0.4])


@pytest.fixture(scope="module")
def runs():
    out = {}
    for name in ("paper", "paper_constant_gain"):
        for engine in ("mujoco", "kinematic"):
            out[name, engine] = simulate(load_scenario(SCENARIOS / f"{name}.yaml").with_engine(engine))
    return out


@pytest.mark.parametrize("engine", ["mujoco", "kinematic"])
def test_ppc_holds_the_bounds_and_converges(runs, engine):
    r = runs["paper", engine]
    assert r.success
    e = r.log.column("e")
    assert len(e) == 20000
    assert np.all(np.abs(e) < DELTA), np.abs(e).max(axis=0)
    # e -> 0: the last second is far inside the envelope.
    assert np.all(np.abs(e[-1000:]).max(axis=0) < 0.1 * DELTA)
    # the estimates approach the true lengths from (0.2, 0.2)
    np.testing.assert_allclose(r.log.column("phi_hat")[-1], PHI_TRUE, atol=0.01)
    assert not [ev for ev in r.events if ev.kind == "bound_crossed"]
    # the run's figures say the same
    assert np.all(r.metrics.held) and np.all(r.metrics.max_ratio < 1.0)


def test_ppc_command_is_smooth(runs):
    # Fig. 5: u smooth; its step-to-step change is small against its size.
    u = runs["paper", "mujoco"].log.column("u")
    assert np.abs(np.diff(u, axis=0)).max() < 0.01 * np.abs(u).max()


@pytest.mark.parametrize("engine", ["mujoco", "kinematic"])
def test_constant_gain_leaves_both_bounds(runs, engine):
    # Fig. 1: with kappa = 0.825 both error components exceed their bounds.
    r = runs["paper_constant_gain", engine]
    e = np.abs(r.log.column("e"))
    assert np.all(e.max(axis=0) > DELTA)
    crossed = {ev.message.split("|")[1] for ev in r.events if ev.kind == "bound_crossed"}
    assert crossed == {"e_1", "e_2"}
    assert not np.any(r.metrics.held)
    assert r.success  # on_violation: continue


def test_mujoco_follows_the_ideal_run(runs):
    e_mj = runs["paper", "mujoco"].log.column("e")
    e_kin = runs["paper", "kinematic"].log.column("e")
    gap = np.abs(e_mj - e_kin).max(axis=0)
    # The stiff servo of models/two_link.xml keeps the physics within 1 % of each bound.
    assert np.all(gap < 0.01 * DELTA), gap


def test_lyapunov_does_not_increase_under_the_ideal_engine(runs):
    for name in ("paper", "paper_constant_gain"):
        r = runs[name, "kinematic"]
        v = r.log.column("lyapunov")
        assert v[-1] < 1e-3 * v[0]
        # explicit sampling of a continuous law: increases only at integration-error level
        rise = np.diff(v).max()
        assert rise < 1e-8, rise
        # the figure the loop keeps as it goes is that very increase
        assert r.metrics.v_max_rise == rise, (r.metrics.v_max_rise, rise)
        assert r.metrics.v_max_rise < 1e-8


def test_step_log_is_consistent(runs):
    log = runs["paper", "mujoco"].log
    np.testing.assert_allclose(log.column("e"), log.column("x_d") - log.column("x"), atol=0)
    np.testing.assert_allclose(log.column("t"), np.arange(20000) * 1e-3)
    assert np.all(np.isfinite(log.column("lyapunov")))
    # without sensing the controller measures the truth
    np.testing.assert_array_equal(log.column("x"), log.column("x_true"))
    np.testing.assert_array_equal(log.column("q"), log.column("q_true"))
    np.testing.assert_array_equal(log.column("e"), log.column("e_true"))
    # measured x is the MuJoCo site: the paper's forward map with the true lengths at q
    chain = planar_two_link()
    q = log.column("q")
    fk = np.array([forward(chain, q[k], PHI_TRUE) for k in range(len(q))])
    np.testing.assert_allclose(log.column("x"), fk, atol=1e-12)


def test_kinematic_engine_integrates_q_exactly(runs):
    log = runs["paper", "kinematic"].log
    q, u = log.column("q"), log.column("u")
    np.testing.assert_allclose(q[1:], q[:-1] + 1e-3 * u[:-1], rtol=0, atol=1e-13)
    # the ideal plant follows the command: qdot is u
    np.testing.assert_array_equal(log.column("qdot"), u)


@pytest.mark.parametrize("name", ["paper", "paper_constant_gain"])
def test_tau_is_zero_under_the_kinematic_engine_and_the_servo_force_under_mujoco(runs, name):
    assert np.all(runs[name, "kinematic"].log.column("tau_servo") == 0.0)
    tau = runs[name, "mujoco"].log.column("tau_servo")
    assert np.all(np.isfinite(tau)) and np.abs(tau).max() > 0
