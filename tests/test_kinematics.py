"""The paper's two-link kinematics (eqs. 23-26) as the one chain implementation computes
it (``maths.kinematics``, product of exponentials over ``planar_two_link()``), against
the closed forms written out here, finite differences and each other."""

import numpy as np
import pytest

from ppc_mujoco.errors import ScenarioError
from ppc_mujoco.maths.kinematics import (
    chain_pose,
    forward,
    jacobian,
    new_pose,
    planar_two_link,
    pose_forward,
    pose_jacobian,
    pose_regressor,
    regressor,
)
from ppc_mujoco.spec.variants import variant

from .conftest import SCENARIOS

CHAIN = planar_two_link()
rng = np.random.default_rng(0)


# -- the paper's closed forms (an independent reference) --------------------------------

def eq23(q, phi):
    l1, l2 = phi
    return np.array([l1 * np.cos(q[0]) + l2 * np.cos(q[0] + q[1]), l1 * np.sin(q[0]) + l2 * np.sin(q[0] + q[1])])


def eq24(q, phi):
    l1, l2 = phi
    s1, c1, s12, c12 = np.sin(q[0]), np.cos(q[0]), np.sin(q[0] + q[1]), np.cos(q[0] + q[1])
    return np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])


def eq26(q, u):
    s1, c1, s12, c12 = np.sin(q[0]), np.cos(q[0]), np.sin(q[0] + q[1]), np.cos(q[0] + q[1])
    return np.array([[-s1 * u[0], -s12 * (u[0] + u[1])], [c1 * u[0], c12 * (u[0] + u[1])]])


def numeric_jacobian(q, phi, h=1e-6):
    cols = []
    for j in range(len(q)):
        dq = np.zeros_like(q)
        dq[j] = h
        cols.append((forward(CHAIN, q + dq, phi) - forward(CHAIN, q - dq, phi)) / (2 * h))
    return np.stack(cols, axis=-1)


def samples(seed, count):
    r = np.random.default_rng(seed)
    return r.uniform(-np.pi, np.pi, (count, 2)), r.uniform(0.1, 1.0, (count, 2)), r.normal(size=(count, 2))


def test_the_chain_has_the_paper_structure():
    assert CHAIN.axes.shape == (2, 3) and CHAIN.param_dirs.shape == (2, 3) and CHAIN.const_vecs.shape == (0, 3)
    np.testing.assert_array_equal(CHAIN.task_axes, [0, 1])


def test_forward_matches_paper_initial_position():
    # Paper, Sec. V: q(0) = (0.135, 1.82) gives x(0) = (0.4446, 0.4516) with L = (0.6, 0.4).
    x0 = forward(CHAIN, np.array([0.135, 1.82]), np.array([0.6, 0.4]))
    assert x0.shape == (2,)
    np.testing.assert_allclose(x0, [0.4446, 0.4516], atol=5e-5)


@pytest.mark.parametrize("seed", range(5))
def test_forward_jacobian_regressor_are_eqs_23_24_26(seed):
    q, phi, u = samples(seed, 20)
    for i in range(len(q)):
        np.testing.assert_allclose(forward(CHAIN, q[i], phi[i]), eq23(q[i], phi[i]), rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(jacobian(CHAIN, q[i], phi[i]), eq24(q[i], phi[i]), rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(regressor(CHAIN, q[i], u[i]), eq26(q[i], u[i]), rtol=1e-14, atol=1e-15)


@pytest.mark.parametrize("seed", range(5))
def test_jacobian_against_finite_differences(seed):
    q, phi, _ = samples(seed, 7)
    for i in range(len(q)):
        j = jacobian(CHAIN, q[i], phi[i])
        assert j.shape == (2, 2)
        np.testing.assert_allclose(j, numeric_jacobian(q[i], phi[i]), atol=1e-8)


def test_regressor_identity():
    # Property 1 (eqs. 3, 25): J(q; phi) zeta == W(q, zeta) phi for any zeta.
    q, phi, zeta = samples(10, 50)
    for i in range(len(q)):
        lhs = jacobian(CHAIN, q[i], phi[i]) @ zeta[i]
        np.testing.assert_allclose(lhs, regressor(CHAIN, q[i], zeta[i]) @ phi[i], atol=1e-12)


def test_regressor_is_eq_26():
    q = np.array([0.3, -1.1])
    u = np.array([0.7, -0.2])
    s1, c1 = np.sin(0.3), np.cos(0.3)
    s12, c12 = np.sin(0.3 - 1.1), np.cos(0.3 - 1.1)
    expected = [[-s1 * 0.7, -s12 * 0.5], [c1 * 0.7, c12 * 0.5]]
    np.testing.assert_allclose(regressor(CHAIN, q, u), expected, atol=1e-15)


def test_one_pose_reused_over_many_configurations_equals_fresh_calls():
    """The loop keeps one ``Pose`` per thread and refills it every step (and for every run
    of a batch): nothing of one configuration may leak into the next."""
    pose = new_pose(CHAIN)
    x, jac, w = np.zeros(2), np.zeros((2, 2)), np.zeros((2, 2))
    q, phi, zeta = samples(11, 30)
    for i in range(len(q)):
        chain_pose(CHAIN, q[i], pose)
        pose_forward(CHAIN, pose, phi[i], x)
        pose_jacobian(CHAIN, pose, phi[i], jac)
        pose_regressor(CHAIN, pose, zeta[i], w)
        np.testing.assert_array_equal(x, forward(CHAIN, q[i], phi[i]))
        np.testing.assert_array_equal(jac, jacobian(CHAIN, q[i], phi[i]))
        np.testing.assert_array_equal(w, regressor(CHAIN, q[i], zeta[i]))


def test_unknown_kinematics_lists_the_known_names():
    # No kinematics registry any more: controller.kinematics is one of two names, checked at parse time.
    with pytest.raises(ScenarioError, match="controller.kinematics: expected one of 'planar_two_link' or 'mjcf', got 'nope'"):
        variant(SCENARIOS / "paper.yaml", {"controller.kinematics": "nope"})
