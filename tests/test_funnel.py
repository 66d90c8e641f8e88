"""Time-varying, asymmetric bounds (docs/funnel.md): the performance function
(``maths.bounds``), the Lyapunov derivative of the funnel law (``kernels/ppc.py``:
``barrier_gains_of``, ``barrier_lyapunov``), the scenario keys, and runs in both engines."""

import dataclasses
import re
import shutil
import subprocess

import numpy as np
import pytest

from ppc_mujoco.errors import ScenarioError
from ppc_mujoco.kernels import PPC
from ppc_mujoco.kernels.ppc import barrier_gains_of, barrier_lyapunov
from ppc_mujoco.maths.adaptation import adaptation_step
from ppc_mujoco.maths.barrier import barrier_gain
from ppc_mujoco.maths.bounds import active_bound, bound_rate, bound_ratio, upper_bound
from ppc_mujoco.maths.kinematics import jacobian, planar_two_link, regressor
from ppc_mujoco.maths.linalg import solve
from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.sinks.rerun import RerunSink
from ppc_mujoco.spec.scenario import PerformanceBounds, load_scenario, loads_scenario

from .conftest import ROOT, SCENARIOS
from .kernel_helpers import OneRun, observation

CHAIN = planar_two_link()
PHI = np.array([0.6, 0.4])


def funnel_text(duration: float, bounds: str | None = None) -> str:
    text = (SCENARIOS / "funnel.yaml").read_text().replace("duration: 15.0", f"duration: {duration}")
    text = text.replace("model: ../models/two_link.xml", f"model: {ROOT / 'models' / 'two_link.xml'}")
    if bounds is not None:
        text = re.sub(r"bounds:\n(  .*\n)+", "bounds:\n" + bounds, text)
    return text


def rho(t, rho0, rho_inf, rate):
    """The performance function, written out: (ρ0 − ρ∞) e^(−l t) + ρ∞."""
    return (np.asarray(rho0) - rho_inf) * np.exp(-np.multiply.outer(t, rate)) + rho_inf


def test_performance_function_and_its_rate():
    rho0, rho_inf, rate_l = np.array([0.06, 0.08]), np.array([0.005, 0.01]), np.array([0.4, 2.0])
    t = np.linspace(0, 10, 51)
    h = 1e-6
    up = lambda t: np.array([[upper_bound(ti, rho0[i], rho_inf[i], rate_l[i]) for i in range(2)] for ti in t])  # noqa: E731
    value = up(t)
    np.testing.assert_allclose(value, rho(t, rho0, rho_inf, rate_l), rtol=1e-15)
    np.testing.assert_array_equal(value[0], rho0)
    fd = (up(t + h) - up(t - h)) / (2 * h)
    rate = np.array([[bound_rate(ti, rho0[i], rho_inf[i], rate_l[i]) for i in range(2)] for ti in t])
    np.testing.assert_allclose(rate, fd / value, rtol=1e-6, atol=1e-10)
    assert np.all(np.diff(value, axis=0) < 0)
    # the paper's constant bound: rho = Delta and rho_dot / rho = 0 exactly
    assert upper_bound(3.7, 0.02, 0.02, 0.0) == 0.02 and bound_rate(3.7, 0.02, 0.02, 0.0) == 0.0
    assert upper_bound(3.7, 0.02, 0.02, 0.4) == 0.02 and bound_rate(3.7, 0.02, 0.02, 0.4) == 0.0


def test_active_bound_and_ratio():
    assert active_bound(0.01, 0.02, 0.005) == 0.02 and active_bound(-0.01, 0.02, 0.005) == 0.005
    assert active_bound(0.0, 0.02, 0.005) == 0.02
    assert bound_ratio(0.01, 0.02, 0.005) == 0.5 and bound_ratio(-0.01, 0.02, 0.005) == 2.0
    assert bound_ratio(0.02, 0.02, 0.005) == 1.0 and bound_ratio(-0.005, 0.02, 0.005) == 1.0


BOUNDS = PerformanceBounds(np.array([0.06, 0.08]), np.array([0.005, 0.005]), np.array([0.4, 0.7]), np.array([1.0, 0.5]))


def funnel_obs(t, e, q, xdd, bounds=BOUNDS):
    """What the loop observes at t (the bounds as ``simulation.loop`` evaluates them)."""
    up = np.array([upper_bound(t, bounds.rho0[i], bounds.rho_inf[i], bounds.rate[i]) for i in range(bounds.size)])
    rate = np.array([bound_rate(t, bounds.rho0[i], bounds.rho_inf[i], bounds.rate[i]) for i in range(bounds.size)])
    return observation(q=q, e=e, xdot_d=xdd, upper=up, lower=bounds.lower * up, log_rate=rate, steady_upper=bounds.rho_inf,
                       steady_lower=bounds.lower * bounds.rho_inf)


def test_funnel_lyapunov_derivative():
    """(F6): along the ideal loop, dV/dt = −Σ (β/b)² κ² e² — including the explicit time
    dependence of the funnel, which the ρ̇/ρ term of the command must cancel."""
    rng = np.random.default_rng(11)
    k, gamma = np.array([1.0, 1.5]), np.array([30.0, 20.0])
    run = OneRun(PPC, PPC.Params(k=list(k), Gamma=list(gamma), phi_hat0=[0.2, 0.2]), chain=CHAIN, n=2, m=2, p=2)
    for _ in range(20):
        t = rng.uniform(0, 5)
        q = np.array([0.135, 1.82]) + rng.normal(scale=0.2, size=2)
        phi_hat = PHI + rng.normal(scale=0.15, size=2)
        up = rho(t, BOUNDS.rho0, BOUNDS.rho_inf, BOUNDS.rate)
        e = rng.uniform(-0.7, 0.7, size=2) * up
        e = np.where(e < 0, e * BOUNDS.lower, e)
        xdd = rng.normal(scale=0.1, size=2)
        obs = funnel_obs(t, e, q, xdd)
        kappa, kappa_u, drive = np.zeros(2), np.zeros(2), np.zeros(2)
        barrier_gains_of(k, 1e3, obs, obs.e, kappa, kappa_u, drive)
        b = np.array([active_bound(e[i], obs.upper[i], obs.lower[i]) for i in range(2)])
        beta = np.array([active_bound(e[i], BOUNDS.rho_inf[i], BOUNDS.lower[i] * BOUNDS.rho_inf[i]) for i in range(2)])
        np.testing.assert_allclose(kappa, [barrier_gain(e[i], k[i], b[i]) for i in range(2)], rtol=1e-15)
        np.testing.assert_allclose(kappa_u, kappa - obs.log_rate, rtol=1e-15)
        np.testing.assert_allclose(drive, (beta / b) ** 2 * kappa * e, rtol=1e-14)
        # the command: u = Ĵ⁻¹(ẋ_d + (κ − ρ̇/ρ) e), as the ppc step computes it
        u = np.zeros(2)
        solve(jacobian(CHAIN, q, phi_hat), xdd + kappa_u * e, np.zeros((2, 2)), u)
        run.phi_hat[:] = phi_hat
        assert run.step(obs, t=t) == 0
        np.testing.assert_allclose(run.out.u, u, rtol=1e-12, atol=1e-15)
        np.testing.assert_array_equal(run.out.kappa, kappa)
        e_dot = xdd - jacobian(CHAIN, q, PHI) @ u
        ph_dot = np.zeros(2)
        adaptation_step(np.zeros(2), regressor(CHAIN, q, u), drive, gamma, 1.0, 1.0, 0.0, np.zeros(2), ph_dot)

        def v(e, ph, t, q=q, xdd=xdd):
            return barrier_lyapunov(k, gamma, funnel_obs(t, e, q, xdd), ph, PHI)

        h = 1e-7
        numeric = (v(e + h * e_dot, phi_hat + h * ph_dot, t + h) - v(e - h * e_dot, phi_hat - h * ph_dot, t - h)) / (2 * h)
        np.testing.assert_allclose(numeric, -np.sum((beta / b) ** 2 * kappa**2 * e**2), rtol=1e-5, atol=1e-12)


def test_constant_bounds_give_the_paper_law_exactly():
    """With ρ0 = ρ∞ = Δ the funnel law is eqs. 6, 7, 12 of the paper: κ of eq. 7, no ρ̇/ρ
    term, weight (β/b)² = 1; a lower factor one rounding away from 1 changes nothing."""
    rng = np.random.default_rng(12)
    k, delta = np.array([1.0, 1.0]), np.array([0.02, 0.01])
    params = PPC.Params(k=list(k), Gamma=[30.0, 30.0], phi_hat0=[0.2, 0.2])
    paper = OneRun(PPC, params, chain=CHAIN, n=2, m=2, p=2)
    asym = OneRun(PPC, params, chain=CHAIN, n=2, m=2, p=2)
    for _ in range(20):
        e = rng.uniform(-0.9, 0.9, 2) * delta
        q, xdd = np.array([0.135, 1.82]) + rng.normal(scale=0.1, size=2), rng.normal(scale=0.1, size=2)
        obs = funnel_obs(rng.uniform(0, 10), e, q, xdd, PerformanceBounds.constant(delta))
        np.testing.assert_array_equal(obs.upper, delta)
        np.testing.assert_array_equal(obs.log_rate, 0.0)
        kappa, kappa_u, drive = np.zeros(2), np.zeros(2), np.zeros(2)
        barrier_gains_of(k, 1e3, obs, obs.e, kappa, kappa_u, drive)
        eq7 = k * (1 + np.tan(np.pi * e**2 / (2 * delta**2)) ** 2)
        np.testing.assert_allclose(kappa, eq7, rtol=1e-13)
        np.testing.assert_array_equal(kappa_u, kappa)
        np.testing.assert_array_equal(drive, kappa * e)
        near = funnel_obs(0.0, e, q, xdd, PerformanceBounds.constant(delta, [1.0, 1.0 - 1e-16]))
        assert paper.step(obs) == 0 and asym.step(near) == 0
        # one ulp of the bound, amplified by the barrier near it (d ln κ / d ln b ≈ 16 at 0.9 Δ)
        np.testing.assert_allclose(paper.out.u, asym.out.u, rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(paper.phi_hat, asym.phi_hat, rtol=1e-14)


def test_a_constant_funnel_runs_exactly_as_the_paper_bound():
    paper = dataclasses.replace(load_scenario(SCENARIOS / "paper.yaml"), duration=0.5)
    flat = dataclasses.replace(paper, bounds=PerformanceBounds(np.array([0.02, 0.01]), np.array([0.02, 0.01]), np.array([0.4, 0.4]),
                                                               np.ones(2)))
    a, b = simulate(paper), simulate(flat)
    for name in ("u", "kappa", "phi_hat", "e_true", "delta", "lyapunov"):
        np.testing.assert_array_equal(a.log.column(name), b.log.column(name), err_msg=name)


def test_a_funnel_that_does_not_shrink_is_its_starting_bound():
    """With ``l = 0`` the bound stays at ρ0 for ever, so ρ0 is also its steady value β: the law
    (the adaptation's weight (β/b)², V's β²) is the paper's with Δ = ρ0, not one weighted by
    a ρ∞ the bound never reaches."""
    paper = dataclasses.replace(load_scenario(SCENARIOS / "paper.yaml"), duration=0.5)
    delta = np.array([0.02, 0.01])
    still = dataclasses.replace(paper, bounds=PerformanceBounds(delta, delta / 2, np.zeros(2), np.ones(2)))
    a, b = simulate(paper), simulate(still)
    for name in ("u", "kappa", "phi_hat", "e_true", "delta", "lyapunov"):
        np.testing.assert_array_equal(a.log.column(name), b.log.column(name), err_msg=name)


@pytest.mark.parametrize(
    "bounds, message",
    [
        ("  Delta: [0.02, 0.01]\n  rho0: [0.1, 0.1]\n", "either Delta or rho0/rho_inf/l"),
        ("  rho0: [0.1, 0.1]\n  rho_inf: [0.01, 0.01]\n", "missing l"),
        ("  rho0: [0.01, 0.1]\n  rho_inf: [0.02, 0.01]\n  l: [1, 1]\n", "rho0[0] = 0.01 is below rho_inf[0]"),
        ("  rho0: [0.1, 0.1]\n  rho_inf: [0.01, 0.01]\n  l: [1, 1]\n  lower: [1, 0]\n", "bounds.lower[1]: expected a number > 0, got 0"),
        ("  rho0: [0.1, 0.1]\n  rho_inf: [0.01, 0.01]\n  l: [1]\n", "l has 1"),
    ],
)
def test_bad_bounds_are_named(bounds, message):
    with pytest.raises(ScenarioError, match=re.escape(message)) as err:
        loads_scenario(funnel_text(1.0, bounds), path="f.yaml")
    assert str(err.value).startswith("f.yaml: bounds")


def test_start_outside_the_lower_bound_is_refused():
    # e2(0) = +0.048 fits under rho0 = 0.08; moving the centre down 11 cm puts it at -0.062 < -0.5 rho0.
    text = funnel_text(1.0).replace("center: [0.45, 0.45]", "center: [0.45, 0.34]")
    with pytest.raises(ScenarioError, match=r"q0: \|e_2\(0\)\| = .* not inside the lower bound"):
        simulate(loads_scenario(text, path=str(SCENARIOS / "funnel.yaml")))


@pytest.fixture(scope="module")
def short_runs():
    scenario = loads_scenario(funnel_text(4.0), path=str(SCENARIOS / "funnel.yaml"))
    return {e: simulate(scenario.with_engine(e)) for e in ("kinematic", "mujoco")}


@pytest.mark.parametrize("engine", ["kinematic", "mujoco"])
def test_error_stays_inside_the_shrinking_funnel(short_runs, engine):
    r = short_runs[engine]
    assert r.success
    log = r.log
    t, e, upper = log.column("t"), log.column("e_true"), log.column("delta")
    np.testing.assert_array_equal(log.column("e"), e)  # no sensing: the controller sees the truth
    # the logged bound is rho(t), loose at the start and tight by the end
    np.testing.assert_allclose(upper, rho(t, [0.06, 0.08], [0.005, 0.005], [0.4, 0.4]), rtol=1e-15)
    assert np.all(e < upper) and np.all(e > -np.array([1.0, 0.5]) * upper)
    assert not [ev for ev in r.events if ev.kind == "bound_crossed"]
    # the funnel does the work: the error leaves the old constant band of the start
    assert np.abs(e[0, 1]) > 0.04 and np.all(np.abs(e[-200:]) < upper[-200:])


def test_lyapunov_does_not_increase_under_the_ideal_engine(short_runs):
    v = short_runs["kinematic"].log.column("lyapunov")
    assert np.all(np.isfinite(v))
    assert np.diff(v).max() < 1e-8, np.diff(v).max()
    assert v[-1] < 0.8 * v[0]


def test_rerun_logs_the_bound_per_step_when_it_varies(tmp_path):
    rerun = shutil.which("rerun")
    if rerun is None:
        pytest.skip("rerun CLI not on PATH")

    def rows(path, entity):
        out = subprocess.run([rerun, "rrd", "print", str(path)], capture_output=True, text=True, timeout=120, check=True).stdout
        return sum(int(m.group(1)) for m in re.finditer(rf"with (\d+) rows .* - {re.escape(entity)} - data columns: \[Scalars", out))

    funnel = loads_scenario(funnel_text(1.5), path=str(SCENARIOS / "funnel.yaml")).with_engine("kinematic")
    simulate(funnel, sinks=[RerunSink(tmp_path / "funnel.rrd")])
    assert rows(tmp_path / "funnel.rrd", "/error/e2/bounds") == 1500
    const = loads_scenario(funnel_text(1.5, "  Delta: [0.06, 0.08]\n"), path=str(SCENARIOS / "funnel.yaml")).with_engine("kinematic")
    simulate(const, sinks=[RerunSink(tmp_path / "const.rrd")])
    assert rows(tmp_path / "const.rrd", "/error/e2/bounds") == 2
