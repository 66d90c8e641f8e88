"""The two-link kinematics (eqs. 23-26) against finite differences and each other."""

import numpy as np
import pytest

from ppc_mujoco.kinematics import PlanarTwoLink, get_kinematics

KIN = PlanarTwoLink()
rng = np.random.default_rng(0)


def numeric_jacobian(q, phi, h=1e-6):
    cols = []
    for j in range(q.shape[-1]):
        dq = np.zeros_like(q)
        dq[..., j] = h
        cols.append((KIN.forward(q + dq, phi) - KIN.forward(q - dq, phi)) / (2 * h))
    return np.stack(cols, axis=-1)


def test_forward_matches_paper_initial_position():
    # Paper, Sec. V: q(0) = (0.135, 1.82) gives x(0) = (0.4446, 0.4516) with L = (0.6, 0.4).
    x0 = KIN.forward(np.array([0.135, 1.82]), np.array([0.6, 0.4]))
    np.testing.assert_allclose(x0, [0.4446, 0.4516], atol=5e-5)


@pytest.mark.parametrize("seed", range(5))
def test_jacobian_against_finite_differences(seed):
    r = np.random.default_rng(seed)
    q = r.uniform(-np.pi, np.pi, size=(7, 2))
    phi = r.uniform(0.1, 1.0, size=(7, 2))
    np.testing.assert_allclose(KIN.jacobian(q, phi), numeric_jacobian(q, phi), atol=1e-8)


def test_regressor_identity():
    # Property 1 (eq. 3): J(q; phi) zeta == W(q, zeta) phi for any zeta.
    q = rng.uniform(-np.pi, np.pi, size=(50, 2))
    phi = rng.uniform(0.1, 1.0, size=(50, 2))
    zeta = rng.normal(size=(50, 2))
    lhs = np.einsum("bij,bj->bi", KIN.jacobian(q, phi), zeta)
    rhs = np.einsum("bip,bp->bi", KIN.regressor(q, zeta), phi)
    np.testing.assert_allclose(lhs, rhs, atol=1e-12)


def test_regressor_is_eq_26():
    q = np.array([0.3, -1.1])
    u = np.array([0.7, -0.2])
    s1, c1 = np.sin(0.3), np.cos(0.3)
    s12, c12 = np.sin(0.3 - 1.1), np.cos(0.3 - 1.1)
    expected = [[-s1 * 0.7, -s12 * 0.5], [c1 * 0.7, c12 * 0.5]]
    np.testing.assert_allclose(KIN.regressor(q, u), expected, atol=1e-15)


def test_batched_equals_one_by_one():
    q = rng.uniform(-3, 3, size=(4, 3, 2))
    phi = rng.uniform(0.1, 1, size=(4, 3, 2))
    big = KIN.jacobian(q, phi)
    assert big.shape == (4, 3, 2, 2)
    for a in range(4):
        for b in range(3):
            np.testing.assert_array_equal(big[a, b], KIN.jacobian(q[a, b], phi[a, b]))


def test_registry_lists_names_on_error():
    with pytest.raises(KeyError, match="planar_two_link"):
        get_kinematics("nope")
