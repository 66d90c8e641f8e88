"""Redundant arms (docs/redundant.md): the damped pseudo-inverse (``maths.linalg``), the
null-space task (``maths.redundancy``), the law of ``kernels/ppc_redundant.py`` with its
Lyapunov derivative for z != 0, and the three-link scenario in both engines."""

import mujoco
import numpy as np
import pytest
import yaml

from ppc_mujoco.arm.chain import extract_chain
from ppc_mujoco.kernels import RedundantPPC
from ppc_mujoco.maths.adaptation import adaptation_step
from ppc_mujoco.maths.barrier import barrier_gain
from ppc_mujoco.maths.kinematics import forward, jacobian, make_chain, regressor
from ppc_mujoco.maths.linalg import damped_least_squares
from ppc_mujoco.maths.redundancy import joint_limit_gradient, posture_gradient
from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.spec.scenario import parse_scenario

from .conftest import SCENARIOS
from .kernel_helpers import OneRun, observation

SCENARIO = SCENARIOS / "three_link_redundant.yaml"
RANGE = np.array([[-1.2, 1.2], [0.0, 2.4], [0.85, 1.25]])
PHI = np.array([0.4, 0.35, 0.25])
DELTA = np.array([0.02, 0.01])


def three_link():
    """The planar three-link chain, written out (all hinges about z, links along x)."""
    return make_chain(is_slide=np.zeros(3, bool), axes=np.tile([0.0, 0, 1], (3, 1)), q_ref=np.zeros(3),
                      param_dirs=np.tile([1.0, 0, 0], (3, 1)), param_levels=[1, 2, 3], const_vecs=np.zeros((0, 3)),
                      const_levels=np.zeros(0, int), task_axes=[0, 1])


KIN = three_link()


def pinv_damped(j, sigma_min, damping):
    """J⁺ column by column from ``damped_least_squares`` (z = 0, v = unit vectors), and λ²."""
    m, n = j.shape
    cols, lam2 = [], None
    for i in range(m):
        u = np.zeros(n)
        lam2 = damped_least_squares(j, np.eye(m)[i], np.zeros(n), sigma_min, damping, np.zeros((m, m)), np.zeros((m, m)),
                                    np.zeros((m, m)), np.zeros(m), np.zeros(m), u)
        cols.append(u)
    return np.stack(cols, axis=1), lam2


def null_motion(j, z, sigma_min=1e-3, damping=0.05):
    """``(I − J⁺J) z``: ``damped_least_squares`` with v = 0."""
    m, n = j.shape
    u = np.zeros(n)
    damped_least_squares(j, np.zeros(m), z, sigma_min, damping, np.zeros((m, m)), np.zeros((m, m)), np.zeros((m, m)),
                         np.zeros(m), np.zeros(m), u)
    return u


def test_the_written_out_chain_is_the_models():
    model = mujoco.MjModel.from_xml_path(str(SCENARIOS.parent / "models" / "three_link.xml"))
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "end_effector")
    ex = extract_chain(model, site, [0, 1, 2], (0, 1))
    assert ex.param_names == ("L1", "L2", "L3")
    np.testing.assert_allclose(ex.phi, PHI)
    rng = np.random.default_rng(9)
    for q in rng.uniform(-2, 2, (10, 3)):
        np.testing.assert_allclose(jacobian(ex.chain, q, PHI), jacobian(KIN, q, PHI), atol=1e-14)


def test_damped_pseudo_inverse_is_exact_away_from_singularities_and_finite_at_them():
    rng = np.random.default_rng(0)
    regular = 0
    for q in rng.uniform(-2, 2, (20, 3)):
        j = jacobian(KIN, q, PHI)
        jp, lam2 = pinv_damped(j, 1e-3, 0.05)
        if np.linalg.svd(j, compute_uv=False)[-1] <= 1e-3:
            continue
        regular += 1
        np.testing.assert_allclose(jp, np.linalg.pinv(j), atol=1e-12)
        np.testing.assert_allclose(j @ jp, np.eye(2), atol=1e-12)
        assert lam2 == 0
        # (I − J⁺J) z does not move the task
        np.testing.assert_allclose(j @ null_motion(j, rng.normal(size=3)), 0, atol=1e-12)
    assert regular >= 15
    # stretched out: rank 1; the damped inverse stays finite, the exact one does not exist
    js = jacobian(KIN, np.zeros(3), PHI)
    jps, l2 = pinv_damped(js, 0.02, 0.05)
    assert l2 == pytest.approx(0.05**2) and np.all(np.isfinite(jps)) and np.abs(jps).max() < 1 / 0.05**2


def test_joint_limit_gradient_against_finite_differences():
    lo, hi = RANGE.T
    h_of = lambda q: np.sum((hi - lo) ** 2 / (4 * (hi - q) * (q - lo)))  # noqa: E731
    grad = lambda q: np.array([joint_limit_gradient(q[i], lo[i], hi[i]) for i in range(3)])  # noqa: E731
    rng = np.random.default_rng(1)
    eps = 1e-7
    for q in lo + (hi - lo) * rng.uniform(0.05, 0.95, (30, 3)):
        fd = [(h_of(q + eps * np.eye(3)[i]) - h_of(q - eps * np.eye(3)[i])) / (2 * eps) for i in range(3)]
        np.testing.assert_allclose(grad(q), fd, rtol=1e-6, atol=1e-6)
    # pushes away from the nearer limit; zero at mid-range; unlimited joints are left alone
    g = grad(np.array([1.1, 1.2, 0.9]))
    assert g[0] > 0 and abs(g[1]) < 1e-12 and g[2] < 0
    assert joint_limit_gradient(5.0, -np.inf, np.inf) == 0
    assert joint_limit_gradient(5.0, 0.0, np.inf) == 0


def test_posture_gradient():
    assert posture_gradient(0.7, 0.2) == pytest.approx(0.5)
    assert posture_gradient(-0.3, -0.3) == 0


def controller(null_space="joint_limits", null_gain=2.0, phi_hat0=(0.3, 0.3, 0.3)):
    params = RedundantPPC.Params(k=[1.0, 1.0], Gamma=[30.0, 30.0, 30.0], phi_hat0=list(phi_hat0), kinematics="mjcf",
                                 null_space=null_space, null_gain=null_gain)
    return OneRun(RedundantPPC, params, chain=KIN, n=3, m=2, p=3, param_names=("L1", "L2", "L3"), joint_range=RANGE)


def test_null_space_task_does_not_reach_the_estimated_task_velocity():
    rng = np.random.default_rng(2)
    for _ in range(10):
        q = np.array([-0.17, 1.2, 1.06]) + rng.normal(scale=0.1, size=3)
        x = forward(KIN, q, PHI)
        e, xdd = rng.uniform(-0.005, 0.005, 2), rng.normal(scale=0.1, size=2)
        obs = observation(q=q, x=x, e=e, xdot_d=xdd, upper=DELTA)
        with_z, without = controller(), controller("none")
        assert with_z.step(obs) == 0 and without.step(obs) == 0
        u1, u0 = with_z.out.u, without.out.u
        assert np.linalg.norm(u1 - u0) > 1e-3  # z does something...
        j_hat = jacobian(KIN, q, np.array([0.3, 0.3, 0.3]))
        kappa = np.array([barrier_gain(e[i], 1.0, DELTA[i]) for i in range(2)])
        np.testing.assert_allclose(with_z.out.kappa, kappa, rtol=1e-14)
        np.testing.assert_allclose(j_hat @ u1, xdd + kappa * e, atol=1e-12)  # ...but not to Ĵu (R2)
        np.testing.assert_allclose(j_hat @ u0, j_hat @ u1, atol=1e-12)
        # z = −k_null ∂H/∂q projected on the null space of Ĵ: u1 − u0 = (I − Ĵ⁺Ĵ) z
        z = -2.0 * np.array([joint_limit_gradient(q[i], RANGE[i, 0], RANGE[i, 1]) for i in range(3)])
        np.testing.assert_allclose(u1 - u0, null_motion(j_hat, z, 0.02, 0.05), atol=1e-12)


def test_lyapunov_derivative_with_a_null_space_task():
    """Eq. 19 for the redundant law: dV/dt = −eᵀκ²e along the ideal loop, z ≠ 0."""
    rng = np.random.default_rng(3)
    k, gamma = np.ones(2), np.full(3, 30.0)
    ctl = controller(null_gain=3.0)
    for _ in range(10):
        q = np.array([-0.17, 1.2, 1.06]) + rng.normal(scale=0.1, size=3)
        phi_hat = PHI + rng.normal(scale=0.05, size=3)
        ctl.phi_hat[:] = phi_hat
        e = rng.uniform(-0.7, 0.7, 2) * DELTA
        xdd = rng.normal(scale=0.1, size=2)
        obs = observation(q=q, x=forward(KIN, q, PHI), e=e, xdot_d=xdd, upper=DELTA)
        assert ctl.step(obs) == 0
        u, kappa = ctl.out.u.copy(), ctl.out.kappa.copy()
        e_dot = xdd - jacobian(KIN, q, PHI) @ u
        ph_dot = np.zeros(3)
        adaptation_step(np.zeros(3), regressor(KIN, q, u), kappa * e, gamma, 1.0, 1.0, 0.0, np.zeros(3), ph_dot)
        # the step advanced φ̂ by one period of this rate (eq. 12)
        np.testing.assert_allclose(ctl.phi_hat, phi_hat + 1e-3 * ph_dot, rtol=1e-14)
        # V of the controller (eq. 14) at the perturbed states
        v = lambda e, ph, q=q, xdd=xdd: ctl.lyapunov(observation(q=q, e=e, xdot_d=xdd, upper=DELTA), ph, PHI)  # noqa: E731
        eq14 = np.sum(k * DELTA**2 / np.pi * np.tan(np.pi * e**2 / (2 * DELTA**2))) + 0.5 * np.sum((PHI - phi_hat) ** 2 / gamma)
        assert v(e, phi_hat) == pytest.approx(eq14, rel=1e-13)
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
    e, q = r.log.column("e_true"), r.log.column("q_true")
    assert np.all(np.abs(e) < DELTA), np.abs(e).max(axis=0)
    margin = np.minimum(q - RANGE[:, 0], RANGE[:, 1] - q).min(axis=0)
    assert np.all(margin > 0.05), margin
    assert r.setup.param_names == ("L1", "L2", "L3")
    np.testing.assert_allclose(r.setup.phi_true, PHI)
    if engine == "kinematic":
        assert np.diff(r.log.column("lyapunov")).max() < 1e-8


def test_without_the_null_space_task_the_wrist_runs_past_its_limit():
    q = run("kinematic", 6.0, null_space="none").log.column("q_true")
    assert q[:, 2].max() > RANGE[2, 1]
