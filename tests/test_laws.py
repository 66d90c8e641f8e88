"""The control and adaptation laws (eqs. 6, 7, 12, 14) against the paper's algebra."""

import numpy as np

from ppc_mujoco.kinematics import PlanarTwoLink
from ppc_mujoco.laws import (
    adaptation_rate,
    barrier_gain,
    control_law,
    lyapunov_constant_gain,
    lyapunov_ppc,
)

KIN = PlanarTwoLink()
PHI = np.array([0.6, 0.4])


def test_barrier_gain_values():
    k = np.array([1.0, 2.0])
    delta = np.array([0.02, 0.01])
    np.testing.assert_allclose(barrier_gain(np.zeros(2), k, delta), k)
    # e_i^2 / Delta_i^2 = 1/2  ->  tan(pi/4) = 1  ->  kappa = 2 k
    e = delta / np.sqrt(2)
    np.testing.assert_allclose(barrier_gain(e, k, delta), 2 * k)
    # symmetric in e, grows towards the bound, finite past it
    assert np.all(barrier_gain(-e, k, delta) == barrier_gain(e, k, delta))
    near = barrier_gain(0.999 * delta, k, delta)
    assert np.all(near > 1e5 * k)
    assert np.all(np.isfinite(barrier_gain(1.5 * delta, k, delta)))


def test_control_law_makes_estimated_velocity_the_reference():
    # Eq. 6 means J_hat u = xdot_d + kappa e exactly.
    q = np.array([0.135, 1.82])
    phi_hat = np.array([0.2, 0.2])
    xdot_d = np.array([0.1, -0.05])
    e = np.array([0.005, -0.002])
    kappa = barrier_gain(e, np.ones(2), np.array([0.02, 0.01]))
    j_hat = KIN.jacobian(q, phi_hat)
    u = control_law(j_hat, xdot_d, kappa, e)
    np.testing.assert_allclose(j_hat @ u, xdot_d + kappa * e, atol=1e-14)


def test_lyapunov_derivative_is_minus_e_kappa2_e():
    """Eq. 19: along the ideal closed loop (q_dot = u), dV/dt = -e^T kappa^2 e.

    Integrate the continuous dynamics over a tiny step with the laws as implemented and
    compare the finite difference of V with eq. 19. A sign error anywhere in eqs. 6, 12
    or 14 breaks this by O(1).
    """
    rng = np.random.default_rng(3)
    k = np.array([1.0, 1.5])
    delta = np.array([0.02, 0.01])
    gamma = np.array([30.0, 20.0])
    for _ in range(20):
        q = np.array([0.135, 1.82]) + rng.normal(scale=0.2, size=2)
        phi_hat = PHI + rng.normal(scale=0.15, size=2)
        e = rng.uniform(-0.7, 0.7, size=2) * delta
        x_d_dot = rng.normal(scale=0.1, size=2)

        def rates(q, phi_hat, e):
            kappa = barrier_gain(e, k, delta)
            u = control_law(KIN.jacobian(q, phi_hat), x_d_dot, kappa, e)
            e_dot = x_d_dot - KIN.jacobian(q, PHI) @ u  # eq. 5 with the true Jacobian
            phi_hat_dot = adaptation_rate(KIN.regressor(q, u), kappa, e, gamma)
            return u, e_dot, phi_hat_dot, kappa

        h = 1e-7
        u, e_dot, ph_dot, kappa = rates(q, phi_hat, e)
        v = lambda e, ph: lyapunov_ppc(e, PHI - ph, k, delta, gamma)
        numeric = (v(e + h * e_dot, phi_hat + h * ph_dot) - v(e - h * e_dot, phi_hat - h * ph_dot)) / (2 * h)
        np.testing.assert_allclose(numeric, -np.sum(kappa**2 * e**2), rtol=1e-5, atol=1e-12)


def test_constant_gain_lyapunov_derivative():
    rng = np.random.default_rng(4)
    kappa = np.array([0.825, 0.825])
    gamma = np.array([30.0, 30.0])
    q = np.array([0.2, 1.5])
    phi_hat = np.array([0.3, 0.25])
    e = rng.normal(scale=0.01, size=2)
    xdd = np.array([0.05, 0.02])
    u = control_law(KIN.jacobian(q, phi_hat), xdd, kappa, e)
    e_dot = xdd - KIN.jacobian(q, PHI) @ u
    ph_dot = adaptation_rate(KIN.regressor(q, u), kappa, e, gamma)
    h = 1e-7
    v = lambda e, ph: lyapunov_constant_gain(e, PHI - ph, kappa, gamma)
    numeric = (v(e + h * e_dot, phi_hat + h * ph_dot) - v(e - h * e_dot, phi_hat - h * ph_dot)) / (2 * h)
    np.testing.assert_allclose(numeric, -np.sum(kappa**2 * e**2), rtol=1e-5)


def test_laws_broadcast_over_a_batch():
    rng = np.random.default_rng(5)
    q = rng.uniform(0, 1, size=(6, 2)) + [0, 1]
    phi_hat = rng.uniform(0.2, 0.7, size=(6, 2))
    e = rng.uniform(-0.005, 0.005, size=(6, 2))
    xdd = rng.normal(size=(6, 2))
    k, delta, gamma = np.ones(2), np.array([0.02, 0.01]), np.array([30.0, 30.0])
    kappa = barrier_gain(e, k, delta)
    u = control_law(KIN.jacobian(q, phi_hat), xdd, kappa, e)
    rate = adaptation_rate(KIN.regressor(q, u), kappa, e, gamma)
    for b in range(6):
        kb = barrier_gain(e[b], k, delta)
        ub = control_law(KIN.jacobian(q[b], phi_hat[b]), xdd[b], kb, e[b])
        np.testing.assert_allclose(u[b], ub, rtol=1e-13)
        np.testing.assert_allclose(rate[b], adaptation_rate(KIN.regressor(q[b], ub), kb, e[b], gamma), rtol=1e-13)
