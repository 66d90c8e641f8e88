"""The control and adaptation laws (paper eqs. 6, 7, 12, 14) as ``ppc_mujoco.maths`` writes
them (scalar per axis: applied axis by axis here), against the paper's algebra; the small
linear algebra of ``maths.linalg`` against NumPy; and the compiled controller steps
(``kernels``) against the same algebra."""

import math

import numpy as np
import pytest

from ppc_mujoco.errors import RegistryError
from ppc_mujoco.kernels import PPC, ConstantGain, Dims, Output, base, get_controller_class, new_work, register_controller
from ppc_mujoco.kernels.events import new_event_buffer
from ppc_mujoco.maths.adaptation import adaptation_step
from ppc_mujoco.maths.barrier import RATIO_MAX, barrier_gain, barrier_potential, barrier_ratio
from ppc_mujoco.maths.kinematics import jacobian, planar_two_link, regressor
from ppc_mujoco.maths.linalg import damped_least_squares, determinant, gram, min_eigenvalue_sym, solve, solve_pair
from ppc_mujoco.maths.stats import exact_mcnemar, holm, kaplan_meier

from .kernel_helpers import OneRun, observation

CHAIN = planar_two_link()
PHI = np.array([0.6, 0.4])


# -- the laws composed from maths, axis by axis -------------------------------------------

def gains(e, k, delta):
    """Eq. 7 per axis."""
    return np.array([barrier_gain(e[i], k[i], delta[i]) for i in range(len(e))])


def command(q, phi_hat, xdot_d, kappa, e):
    """Eq. 6: u = Ĵ⁻¹(ẋ_d + κe), Ĵ = J(q; φ̂) (eq. 8)."""
    j_hat = jacobian(CHAIN, q, phi_hat)
    u = np.zeros(2)
    solve(j_hat, xdot_d + kappa * e, np.zeros((2, 2)), u)
    return u


def adaptation_rate(q, u, kappa, e, gamma):
    """Eq. 12: dφ̂/dt = −Γ Wᵀ(q, u) κ e (one Euler step of length 1 from 0)."""
    rate = np.zeros(len(gamma))
    adaptation_step(np.zeros(len(gamma)), regressor(CHAIN, q, u), kappa * e, gamma, 1.0, 1.0, 0.0, np.zeros(len(gamma)), rate)
    return rate


def lyapunov_ppc(e, phi_tilde, k, delta, gamma):
    """Eq. 14 from the barrier's term per axis."""
    return sum(barrier_potential(e[i], k[i], delta[i], delta[i]) for i in range(len(e))) + 0.5 * np.sum(phi_tilde**2 / gamma)


# -- the barrier --------------------------------------------------------------------------

def test_barrier_gain_values():
    k = np.array([1.0, 2.0])
    delta = np.array([0.02, 0.01])
    np.testing.assert_array_equal(gains(np.zeros(2), k, delta), k)
    # e_i^2 / Delta_i^2 = 1/2  ->  tan(pi/4) = 1  ->  kappa = 2 k
    e = delta / np.sqrt(2)
    np.testing.assert_allclose(gains(e, k, delta), 2 * k, rtol=1e-14)
    # symmetric in e, grows towards the bound, finite past it
    np.testing.assert_array_equal(gains(-e, k, delta), gains(e, k, delta))
    assert np.all(gains(0.999 * delta, k, delta) > 1e5 * k)
    assert np.all(np.isfinite(gains(1.5 * delta, k, delta)))
    ladder = [gains(f * delta, k, delta) for f in (0.0, 0.3, 0.6, 0.9, 0.99)]
    assert np.all(np.diff(ladder, axis=0) > 0)


def test_barrier_is_eq_7_and_its_potential_eq_14():
    rng = np.random.default_rng(1)
    for _ in range(200):
        k, delta = rng.uniform(0.1, 5.0), rng.uniform(1e-3, 0.1)
        e = rng.uniform(-0.99, 0.99) * delta
        arg = math.pi * e**2 / (2 * delta**2)
        assert barrier_ratio(e, delta) == pytest.approx(e**2 / delta**2, rel=1e-15)
        assert barrier_gain(e, k, delta) == pytest.approx(k * (1 + math.tan(arg) ** 2), rel=1e-13)
        steady = rng.uniform(1e-3, 0.1)
        assert barrier_potential(e, k, delta, steady) == pytest.approx(k * steady**2 / math.pi * math.tan(arg), rel=1e-13)
        assert barrier_potential(e, k, delta, delta) >= 0


def test_outside_the_envelope_the_ratio_is_held_below_the_pole():
    delta = 0.01
    for e in (delta, -delta, 1.5 * delta, -7 * delta):
        assert barrier_ratio(e, delta) == RATIO_MAX < 1.0
        assert barrier_gain(e, 2.0, delta) == pytest.approx(2.0 * (1 + math.tan(0.5 * math.pi * RATIO_MAX) ** 2), rel=1e-12)
        assert math.isfinite(barrier_gain(e, 1.0, delta)) and math.isfinite(barrier_potential(e, 1.0, delta, delta))
    # just inside: the ratio itself
    assert barrier_ratio(0.5 * delta, delta) == 0.25


# -- the closed loop ------------------------------------------------------------------------

def test_control_law_makes_estimated_velocity_the_reference():
    # Eq. 6 means J_hat u = xdot_d + kappa e exactly.
    q = np.array([0.135, 1.82])
    phi_hat = np.array([0.2, 0.2])
    xdot_d = np.array([0.1, -0.05])
    e = np.array([0.005, -0.002])
    kappa = gains(e, np.ones(2), np.array([0.02, 0.01]))
    u = command(q, phi_hat, xdot_d, kappa, e)
    np.testing.assert_allclose(jacobian(CHAIN, q, phi_hat) @ u, xdot_d + kappa * e, atol=1e-14)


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
        kappa = gains(e, k, delta)
        u = command(q, phi_hat, x_d_dot, kappa, e)
        e_dot = x_d_dot - jacobian(CHAIN, q, PHI) @ u  # eq. 5 with the true Jacobian
        ph_dot = adaptation_rate(q, u, kappa, e, gamma)
        h = 1e-7
        v = lambda e, ph: lyapunov_ppc(e, PHI - ph, k, delta, gamma)  # noqa: E731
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
    u = command(q, phi_hat, xdd, kappa, e)
    e_dot = xdd - jacobian(CHAIN, q, PHI) @ u
    ph_dot = adaptation_rate(q, u, kappa, e, gamma)
    h = 1e-7
    v = lambda e, ph: 0.5 * np.sum(kappa * e**2) + 0.5 * np.sum((PHI - ph) ** 2 / gamma)  # noqa: E731
    numeric = (v(e + h * e_dot, phi_hat + h * ph_dot) - v(e - h * e_dot, phi_hat - h * ph_dot)) / (2 * h)
    np.testing.assert_allclose(numeric, -np.sum(kappa**2 * e**2), rtol=1e-5)


def test_adaptation_step_is_euler_on_eq_12():
    rng = np.random.default_rng(6)
    for m, p in ((2, 2), (3, 2), (2, 3)):
        phi, w, gamma = rng.normal(size=p), rng.normal(size=(m, p)), rng.uniform(1, 40, p)
        kappa, e = rng.uniform(1, 3, m), rng.normal(size=m)
        out = np.zeros(p)
        adaptation_step(phi, w, kappa * e, gamma, 1e-3, 1.0, 0.0, phi, out)
        np.testing.assert_allclose(out, phi + 1e-3 * (-gamma * (w.T @ (kappa * e))), rtol=1e-14, atol=1e-16)


# -- the compiled steps compose exactly these laws -----------------------------------------

def ppc_run(k=(1.0, 1.5), gamma=(30.0, 20.0), phi_hat0=(0.2, 0.2)):
    params = PPC.Params(k=list(k), Gamma=list(gamma), phi_hat0=list(phi_hat0))
    return OneRun(PPC, params, chain=CHAIN, n=2, m=2, p=2, param_names=("L1", "L2"))


def test_ppc_step_is_eqs_6_7_12_and_its_v_eq_14():
    rng = np.random.default_rng(7)
    k, gamma, delta, period = np.array([1.0, 1.5]), np.array([30.0, 20.0]), np.array([0.02, 0.01]), 1e-3
    run = ppc_run(k, gamma)
    for _ in range(20):
        q = np.array([0.135, 1.82]) + rng.normal(scale=0.2, size=2)
        phi_hat = PHI + rng.normal(scale=0.15, size=2)
        run.phi_hat[:] = phi_hat
        e = rng.uniform(-0.9, 0.9, size=2) * delta
        xdd = rng.normal(scale=0.1, size=2)
        obs = observation(q=q, e=e, xdot_d=xdd, upper=delta)
        assert run.step(obs) == 0
        kappa = gains(e, k, delta)
        u = command(q, phi_hat, xdd, kappa, e)
        np.testing.assert_allclose(run.out.kappa, kappa, rtol=1e-14)
        np.testing.assert_allclose(run.out.u, u, rtol=1e-12, atol=1e-15)
        np.testing.assert_array_equal(run.out.phi_used, phi_hat)
        np.testing.assert_allclose(run.phi_hat, phi_hat + period * adaptation_rate(q, run.out.u, kappa, e, gamma), rtol=1e-14)
        assert run.lyapunov(obs, phi_hat, PHI) == pytest.approx(lyapunov_ppc(e, PHI - phi_hat, k, delta, gamma), rel=1e-13)


def test_constant_gain_step_and_its_v():
    rng = np.random.default_rng(8)
    kappa, gamma = np.array([0.825, 1.3]), np.array([30.0, 10.0])
    run = OneRun(ConstantGain, ConstantGain.Params(kappa=list(kappa), Gamma=list(gamma), phi_hat0=[0.2, 0.2]),
                 chain=CHAIN, n=2, m=2, p=2, param_names=("L1", "L2"))
    for _ in range(10):
        q = np.array([0.2, 1.5]) + rng.normal(scale=0.2, size=2)
        phi_hat = PHI + rng.normal(scale=0.15, size=2)
        run.phi_hat[:] = phi_hat
        e = rng.normal(scale=0.03, size=2)  # no bound in this law: anywhere
        xdd = rng.normal(scale=0.1, size=2)
        obs = observation(q=q, e=e, xdot_d=xdd, upper=[0.02, 0.01])
        assert run.step(obs) == 0
        np.testing.assert_array_equal(run.out.kappa, kappa)
        np.testing.assert_allclose(run.out.u, command(q, phi_hat, xdd, kappa, e), rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(run.phi_hat, phi_hat + 1e-3 * adaptation_rate(q, run.out.u, kappa, e, gamma), rtol=1e-14)
        expected = 0.5 * np.sum(kappa * e**2) + 0.5 * np.sum((PHI - phi_hat) ** 2 / gamma)
        assert run.lyapunov(obs, phi_hat, PHI) == pytest.approx(expected, rel=1e-13)


def test_a_batch_of_runs_equals_one_run_at_a_time():
    """The kernels step a batch (parameters and state indexed by the run): each run of a
    batch gets exactly what it would alone."""
    rng = np.random.default_rng(5)
    params = [PPC.Params(k=list(rng.uniform(0.5, 2, 2)), Gamma=list(rng.uniform(5, 40, 2)), phi_hat0=list(rng.uniform(0.2, 0.7, 2)))
              for _ in range(4)]
    dims = Dims(n=2, m=2, p=2, period=1e-3, param_names=("L1", "L2"), chain=CHAIN)
    par, st = PPC.pack(params, [dims] * 4)
    work, out, ev = new_work(CHAIN, 2, 2, 2), Output(np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2)), new_event_buffer(4, 64)
    for b, p in enumerate(params):
        obs = observation(q=rng.uniform(0, 1, 2) + [0, 1], e=rng.uniform(-0.005, 0.005, 2), xdot_d=rng.normal(size=2), upper=[0.02, 0.01])
        assert PPC.step(par, st, b, 0, 0.0, obs, work, out, ev) == 0
        alone = OneRun(PPC, p, chain=CHAIN, n=2, m=2, p=2)
        assert alone.step(obs) == 0
        np.testing.assert_array_equal(out.u, alone.out.u)
        np.testing.assert_array_equal(out.kappa, alone.out.kappa)
        np.testing.assert_array_equal(st.phi_hat[b], alone.phi_hat)


# -- maths.linalg against NumPy -------------------------------------------------------------

@pytest.mark.parametrize("n", [1, 2, 3, 4, 6])
def test_solve_and_determinant_against_numpy(n):
    rng = np.random.default_rng(n)
    for _ in range(30):
        a = rng.normal(size=(n, n))
        b = rng.normal(size=n)
        kept = a.copy()
        x = np.zeros(n)
        det = solve(a, b, np.zeros((n, n)), x)
        np.testing.assert_array_equal(a, kept)  # a is left unchanged
        np.testing.assert_allclose(x, np.linalg.solve(a, b), rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(a @ x, b, atol=1e-10)
        assert det == pytest.approx(np.linalg.det(a), rel=1e-10, abs=1e-14)
        assert determinant(a, np.zeros((n, n))) == pytest.approx(np.linalg.det(a), rel=1e-10, abs=1e-14)



def _bits(values) -> np.ndarray:
    return np.asarray(values, dtype=float).view(np.int64)


@pytest.mark.parametrize("n", [1, 2, 3, 6])
def test_solve_pair_is_two_solves_to_the_bit(n):
    """One elimination for two right-hand sides (the square laws' command and its feedforward
    part) gives each the bits of its own ``solve`` (and ``det``), pivoting or not: random and
    near-singular matrices, ties between pivots, zero pivots, NaN / inf / -0 entries, singular."""
    rng = np.random.default_rng(10 + n)
    cases = [rng.normal(size=(n, n)) for _ in range(30)] + [np.zeros((n, n)), np.ones((n, n)), -np.eye(n)[::-1].copy()]
    cases += [rng.integers(-2, 3, size=(n, n)).astype(float) for _ in range(30)]  # |pivot| ties, zero pivots
    for _ in range(10):
        a = rng.normal(size=(n, n))
        a[-1] = a[0] * (1.0 + 1e-15)  # near-singular
        cases.append(a)
    for special in (math.nan, math.inf, -math.inf, -0.0, 5e-324):
        for _ in range(5):
            a = rng.normal(size=(n, n))
            a[rng.integers(n), rng.integers(n)] = special
            cases.append(a)
    for a in cases:
        b, c = rng.normal(size=n), rng.normal(size=n)
        b[rng.integers(n)] = rng.choice([0.0, -0.0, math.nan, math.inf, 1.0])
        a_before = a.copy()
        x1, y1, x2, y2 = (np.zeros(n) for _ in range(4))
        with np.errstate(all="ignore"):
            det1 = solve(a, b, np.zeros((n, n)), x1)
            solve(a, c, np.zeros((n, n)), y1)
            det2 = solve_pair(a, b, c, np.zeros((n, n)), x2, y2)
        assert np.array_equal(_bits(x1), _bits(x2)) and np.array_equal(_bits(y1), _bits(y2)), a
        assert np.array_equal(_bits([det1]), _bits([det2])), a
        assert np.array_equal(_bits(a), _bits(a_before))


@pytest.mark.parametrize("x_is, y_is", [("b", "c"), ("c", "b"), ("c", None), ("b", None), (None, "b"), (None, "c")])
def test_solve_pair_writes_its_results_over_its_right_hand_sides_as_two_solves_would(x_is, y_is):
    """``x`` or ``y`` the same array as ``b`` or ``c`` (a caller solving in place): the results
    are those of two solves on the unchanged right-hand sides."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        a, b, c = rng.normal(size=(3, 3)), rng.normal(size=3), rng.normal(size=3)
        want_x, want_y = np.zeros(3), np.zeros(3)
        solve(a, b, np.zeros((3, 3)), want_x)
        solve(a, c, np.zeros((3, 3)), want_y)
        rhs = {"b": b.copy(), "c": c.copy()}
        x = rhs[x_is] if x_is else np.zeros(3)
        y = rhs[y_is] if y_is else np.zeros(3)
        solve_pair(a, rhs["b"], rhs["c"], np.zeros((3, 3)), x, y)
        assert np.array_equal(_bits(x), _bits(want_x)) and np.array_equal(_bits(y), _bits(want_y))


def test_determinant_of_singular_matrices_is_zero():
    for a in (np.zeros((2, 2)), np.array([[1.0, 2.0], [2.0, 4.0]]), np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [0.0, 0.0, 0.0]])):
        assert determinant(a, np.zeros(a.shape)) == 0.0


@pytest.mark.parametrize("m", [1, 2, 3, 5])
def test_gram_and_min_eigenvalue_against_numpy(m):
    rng = np.random.default_rng(10 + m)
    for _ in range(30):
        j = rng.normal(size=(m, m + 2))
        a = np.zeros((m, m))
        gram(j, a)
        np.testing.assert_allclose(a, j @ j.T, rtol=1e-14, atol=1e-14)
        s = rng.normal(size=(m, m))
        s = s + s.T
        kept = s.copy()
        low = min_eigenvalue_sym(s, np.zeros((m, m)))
        np.testing.assert_array_equal(s, kept)
        assert low == pytest.approx(np.linalg.eigvalsh(s)[0], rel=1e-10, abs=1e-12)


def damped_reference(j, v, z, sigma_min, damping):
    """``u = z + J⁺(v − Jz)`` with ``J⁺ = V diag(σ/(σ² + λ²)) Uᵀ`` and the variable damping
    ``λ² = (1 − (σ_m/σ_min)²) damping²`` below ``σ_min`` (σ_m the smallest singular value)."""
    u_, s, vt = np.linalg.svd(j, full_matrices=False)
    lam2 = (1 - (s[-1] / sigma_min) ** 2) * damping**2 if s[-1] < sigma_min else 0.0
    jp = vt.T @ np.diag(s / (s**2 + lam2)) @ u_.T
    return z + jp @ (v - j @ z), lam2


def call_damped(j, v, z, sigma_min, damping):
    m, n = j.shape
    u = np.zeros(n)
    lam2 = damped_least_squares(j, v, z, sigma_min, damping, np.zeros((m, m)), np.zeros((m, m)), np.zeros((m, m)), np.zeros(m),
                                np.zeros(m), u)
    return u, lam2


@pytest.mark.parametrize("shape", [(2, 2), (2, 3), (2, 5), (3, 4), (3, 6)])
def test_damped_least_squares_against_the_svd_formula(shape):
    m, n = shape
    rng = np.random.default_rng(m * 10 + n)
    for trial in range(40):
        left, _ = np.linalg.qr(rng.normal(size=(m, m)))
        right, _ = np.linalg.qr(rng.normal(size=(n, n)))
        sv = np.sort(rng.uniform(0.1, 2.0, m))[::-1]
        if trial % 2:  # half of them near a singularity: damped
            sv[-1] = rng.uniform(0.0, 0.02)
        j = left @ np.diag(sv) @ right[:m]
        v, z = rng.normal(size=m), rng.normal(size=n) * (trial % 3 != 0)
        u, lam2 = call_damped(j, v, z, 0.03, 0.05)
        ref, ref_lam2 = damped_reference(j, v, z, 0.03, 0.05)
        assert lam2 == pytest.approx(ref_lam2, rel=1e-9, abs=1e-15)
        assert (lam2 > 0) == (sv[-1] < 0.03)
        np.testing.assert_allclose(u, ref, rtol=1e-8, atol=1e-10)
        if lam2 == 0:  # the exact Moore-Penrose inverse: the task is met
            np.testing.assert_allclose(j @ u, v, atol=1e-10)


def test_damped_least_squares_at_an_exact_singularity_is_finite():
    j = np.array([[1.0, 1.0, 1.0], [0.0, 0.0, 0.0]])  # rank 1
    v, z = np.array([0.3, -0.2]), np.zeros(3)
    u, lam2 = call_damped(j, v, z, 0.02, 0.05)
    assert lam2 == pytest.approx(0.05**2)
    assert np.all(np.isfinite(u))
    ref, _ = damped_reference(j, v, z, 0.02, 0.05)
    np.testing.assert_allclose(u, ref, atol=1e-12)


# -- the controllers' registry ----------------------------------------------------------------

def test_a_controller_name_already_taken_is_refused():
    names, arrays = dict(base._REGISTRY), dict(base._BY_ARRAYS)

    class Impostor(PPC):
        name = "ppc"

    class Careless(ConstantGain):  # a new name, but its Arrays untagged and taken: the compiled dispatch could not tell them apart
        name = "constant_gain_careless"

    class Tagged(PPC):  # a new name on ppc's Arrays, whose tag names the law: fine
        name = "ppc_tagged"

    try:
        with pytest.raises(RegistryError, match="controller name 'ppc' is already taken by ppc_mujoco.kernels.ppc.PPC"):
            register_controller(Impostor)
        with pytest.raises(RegistryError, match="'constant_gain_careless' reuses the Arrays type of 'constant_gain'"):
            register_controller(Careless)
        assert names == base._REGISTRY and arrays == base._BY_ARRAYS
        assert register_controller(Tagged) is Tagged and get_controller_class("ppc_tagged") is Tagged
        assert arrays == base._BY_ARRAYS
        base._REGISTRY.pop("ppc_tagged")
        assert get_controller_class("ppc") is PPC
        assert register_controller(PPC) is PPC  # the same class again is not a clash
        assert names == base._REGISTRY and arrays == base._BY_ARRAYS
    finally:  # never leave a test controller registered
        base._REGISTRY.clear()
        base._REGISTRY.update(names)
        base._BY_ARRAYS.clear()
        base._BY_ARRAYS.update(arrays)


def test_unknown_controller_lists_the_registered_ones():
    with pytest.raises(RegistryError, match="unknown controller 'nope'; registered: .*constant_gain.*ppc.*ppc_redundant"):
        get_controller_class("nope")


def test_exact_mcnemar_is_the_two_sided_binomial_test_of_the_discordant_pairs():
    stats = pytest.importorskip("scipy.stats")
    for b, c in ((0, 5), (5, 0), (1, 4), (3, 3), (7, 20), (0, 1), (12, 2)):
        assert exact_mcnemar(b, c) == pytest.approx(stats.binomtest(b, b + c, 0.5).pvalue, rel=1e-12)
    assert exact_mcnemar(0, 0) == 1.0
    assert exact_mcnemar(0, 5) == pytest.approx(2 / 32)  # by hand: both tails of 5 fair coins all one way


def test_holm_by_hand():
    # p sorted 0.01, 0.02, 0.03, 0.5 (m = 4): 0.04, 0.06, max(0.06, 0.06), max(0.06, 0.5)
    assert holm([0.03, 0.5, 0.01, 0.02]) == pytest.approx([0.06, 0.5, 0.04, 0.06])
    assert holm([0.9, 0.8]) == pytest.approx([1.0, 1.0]) and holm([]) == []


def test_kaplan_meier_by_hand():
    """Six runs: crossings at 1, 2, 3, 5 s, censored at 2 and 4 s (held to the end of their run).
    S = 5/6 after 1 s, 5/6 · 4/5 = 2/3 after 2 s (the censored run of 2 s still at risk then),
    2/3 · 2/3 = 4/9 after 3 s, 0 after 5 s; Greenwood's sum at 3 s 1/30 + 1/20 + 1/6 = 1/4, so the
    log(−log) interval is (4/9)^exp(±1.96 · 0.5 / ln(9/4)) = [0.0662, 0.785]."""
    times, events = [1, 2, 2, 3, 4, 5], [True, True, False, True, False, True]
    (s0, *_), (s1, *_), (s2, *_), (s3, lo3, hi3), (s4, *_), (s5, *_) = kaplan_meier(times, events, [0.5, 1, 2.5, 3, 4.5, 5])
    assert (s0, s1, s2, s3, s4, s5) == pytest.approx((1.0, 5 / 6, 2 / 3, 4 / 9, 4 / 9, 0.0))
    assert (lo3, hi3) == pytest.approx((0.0662, 0.7849), abs=2e-4)
    assert kaplan_meier([10.0] * 3, [False] * 3, [10.0]) == [(1.0, 1.0, 1.0)]  # all held: no event, no width
