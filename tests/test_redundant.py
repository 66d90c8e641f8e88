"""Redundant arms (docs/redundant.md): the damped pseudo-inverse, the null-space task,
the Lyapunov derivative with z != 0, and the three-link scenario in both engines."""

import numpy as np
import pytest
import yaml

from ppc_mujoco.controllers import ControlContext, RedundantPPCController
from ppc_mujoco.engines import simulate
from ppc_mujoco.kinematics import SerialChain
from ppc_mujoco.laws import adaptation_rate, barrier_gain, lyapunov_ppc
from ppc_mujoco.redundancy import damped_pseudo_inverse, joint_limit_gradient, null_space_projector
from ppc_mujoco.scenario import parse_scenario

from .conftest import SCENARIOS

SCENARIO = SCENARIOS / "three_link_redundant.yaml"
RANGE = np.array([[-1.2, 1.2], [0.0, 2.4], [0.85, 1.25]])
PHI = np.array([0.4, 0.35, 0.25])


def three_link() -> SerialChain:
    """The planar three-link chain, written out (all hinges about z, links along x)."""
    return SerialChain(
        n_joints=3, n_task=2, param_names=("L1", "L2", "L3"), is_slide=np.zeros(3, bool), axes=np.tile([0.0, 0, 1], (3, 1)),
        q_ref=np.zeros(3), param_dirs=np.tile([1.0, 0, 0], (3, 1)), param_levels=np.array([1, 2, 3]),
        const_vecs=np.zeros((0, 3)), const_levels=np.zeros(0, int), task_axes=np.array([0, 1]),
    )


KIN = three_link()


def test_damped_pseudo_inverse_is_exact_away_from_singularities_and_finite_at_them():
    rng = np.random.default_rng(0)
    q = rng.uniform(-2, 2, (20, 3))
    j = KIN.jacobian(q, PHI)
    jp, lam2 = damped_pseudo_inverse(j, 1e-3, 0.05)
    sv = np.linalg.svd(j, compute_uv=False)[:, -1]
    regular = sv > 1e-3
    np.testing.assert_allclose(jp[regular], np.linalg.pinv(j[regular]), atol=1e-12)
    np.testing.assert_allclose(j[regular] @ jp[regular], np.broadcast_to(np.eye(2), (regular.sum(), 2, 2)), atol=1e-12)
    assert np.all(lam2[regular] == 0)
    # stretched out: rank 1; the damped inverse stays finite, the exact one does not exist
    js = KIN.jacobian(np.zeros(3), PHI)
    jps, l2 = damped_pseudo_inverse(js, 0.02, 0.05)
    assert l2 == pytest.approx(0.05**2) and np.all(np.isfinite(jps)) and np.abs(jps).max() < 1 / 0.05**2
    p = null_space_projector(j[regular], jp[regular])
    np.testing.assert_allclose(j[regular] @ p, 0, atol=1e-12)


def test_joint_limit_gradient_against_finite_differences():
    lo, hi = RANGE.T
    h_of = lambda q: np.sum((hi - lo) ** 2 / (4 * (hi - q) * (q - lo)), axis=-1)  # noqa: E731
    rng = np.random.default_rng(1)
    q = lo + (hi - lo) * rng.uniform(0.05, 0.95, (30, 3))
    eps = 1e-7
    fd = np.stack([(h_of(q + eps * np.eye(3)[i]) - h_of(q - eps * np.eye(3)[i])) / (2 * eps) for i in range(3)], axis=-1)
    np.testing.assert_allclose(joint_limit_gradient(q, RANGE), fd, rtol=1e-6, atol=1e-6)
    # pushes away from the nearer limit; zero at mid-range; unlimited joints are left alone
    g = joint_limit_gradient(np.array([1.1, 1.2, 0.9]), RANGE)
    assert g[0] > 0 and abs(g[1]) < 1e-12 and g[2] < 0
    assert joint_limit_gradient(np.array([5.0]), np.array([[-np.inf, np.inf]]))[0] == 0


def controller(null_space="joint_limits", null_gain=2.0):
    params = RedundantPPCController.Params(
        k=[1.0, 1.0], Gamma=[30.0, 30.0, 30.0], phi_hat0=[0.3, 0.3, 0.3], kinematics="mjcf", null_space=null_space, null_gain=null_gain
    )
    ctx = ControlContext(n_joints=3, n_task=2, delta=np.array([0.02, 0.01]), period=1e-3, kinematics=KIN, joint_range=RANGE)
    return RedundantPPCController(params, ctx)


def test_null_space_task_does_not_reach_the_estimated_task_velocity():
    rng = np.random.default_rng(2)
    for _ in range(10):
        q = np.array([-0.17, 1.2, 1.06]) + rng.normal(scale=0.1, size=3)
        x, x_d, xdd = KIN.forward(q, PHI), KIN.forward(q, PHI) + rng.uniform(-0.005, 0.005, 2), rng.normal(scale=0.1, size=2)
        with_z, without = controller(), controller("none")
        u1, u0 = with_z.compute(0.0, q, x, x_d, xdd), without.compute(0.0, q, x, x_d, xdd)
        assert np.linalg.norm(u1 - u0) > 1e-3  # z does something...
        j_hat = KIN.jacobian(q, with_z.phi_hat0)
        kappa = barrier_gain(x_d - x, np.ones(2), np.array([0.02, 0.01]))
        np.testing.assert_allclose(j_hat @ u1, xdd + kappa * (x_d - x), atol=1e-12)  # ...but not to Ĵu (R2)
        np.testing.assert_allclose(j_hat @ u0, j_hat @ u1, atol=1e-12)


def test_lyapunov_derivative_with_a_null_space_task():
    """Eq. 19 for the redundant law: dV/dt = −eᵀκ²e along the ideal loop, z ≠ 0."""
    rng = np.random.default_rng(3)
    k, delta, gamma = np.ones(2), np.array([0.02, 0.01]), np.full(3, 30.0)
    for _ in range(10):
        ctl = controller(null_gain=3.0)
        q = np.array([-0.17, 1.2, 1.06]) + rng.normal(scale=0.1, size=3)
        phi_hat = PHI + rng.normal(scale=0.05, size=3)
        ctl.phi_hat = phi_hat.copy()
        e = rng.uniform(-0.7, 0.7, 2) * delta
        xdd = rng.normal(scale=0.1, size=2)
        x = KIN.forward(q, PHI)
        u = ctl.compute(0.0, q, x, x + e, xdd)
        kappa = barrier_gain(e, k, delta)
        e_dot = xdd - KIN.jacobian(q, PHI) @ u
        ph_dot = adaptation_rate(KIN.regressor(q, u), kappa, e, gamma)
        v = lambda e, ph: lyapunov_ppc(e, PHI - ph, k, delta, gamma)  # noqa: E731
        h = 1e-7
        numeric = (v(e + h * e_dot, phi_hat + h * ph_dot) - v(e - h * e_dot, phi_hat - h * ph_dot)) / (2 * h)
        np.testing.assert_allclose(numeric, -np.sum(kappa**2 * e**2), rtol=1e-5, atol=1e-12)


def run(engine, duration, **controller_changes):
    data = yaml.safe_load(SCENARIO.read_text())
    data["duration"] = duration
    data["controller"].update(controller_changes)
    return simulate(parse_scenario(data, path=SCENARIO).with_engine(engine))


@pytest.mark.parametrize("engine", ["kinematic", "mujoco"])
def test_three_link_holds_the_bounds_and_the_joint_limits(engine):
    r = run(engine, 6.0)
    assert r.success and r.log.count == 6000
    e, q = r.log.column("e"), r.log.column("q")
    assert np.all(np.abs(e) < [0.02, 0.01]), np.abs(e).max(axis=0)
    margin = np.minimum(q - RANGE[:, 0], RANGE[:, 1] - q).min(axis=0)
    assert np.all(margin > 0.05), margin
    assert r.context.param_names == ("L1", "L2", "L3")
    np.testing.assert_allclose(r.context.phi_true, PHI)
    if engine == "kinematic":
        assert np.diff(r.log.column("lyapunov")).max() < 1e-8


def test_without_the_null_space_task_the_wrist_runs_past_its_limit():
    q = run("kinematic", 6.0, null_space="none").log.column("q")
    assert q[:, 2].max() > RANGE[2, 1]
