"""Time-varying, asymmetric bounds (docs/funnel.md): the performance function, the
Lyapunov derivative of the funnel law, the scenario keys, and runs in both engines."""

import re
import shutil
import subprocess

import numpy as np
import pytest

from ppc_mujoco.controllers import ControlContext, PPCController
from ppc_mujoco.engines import simulate
from ppc_mujoco.errors import ScenarioError
from ppc_mujoco.funnel import PerformanceBounds, active_bound, lyapunov_funnel, performance_function, performance_rate
from ppc_mujoco.kinematics import PlanarTwoLink
from ppc_mujoco.laws import adaptation_rate, barrier_gain, control_law
from ppc_mujoco.scenario import loads_scenario

from .conftest import ROOT, SCENARIOS

KIN = PlanarTwoLink()
PHI = np.array([0.6, 0.4])


def funnel_text(duration: float, bounds: str | None = None) -> str:
    text = (SCENARIOS / "funnel.yaml").read_text().replace("duration: 15.0", f"duration: {duration}")
    text = text.replace("model: ../models/two_link.xml", f"model: {ROOT / 'models' / 'two_link.xml'}")
    if bounds is not None:
        text = re.sub(r"bounds:\n(  .*\n)+", "bounds:\n" + bounds, text)
    return text


def test_performance_function_and_its_rate():
    rho0, rho_inf, l = np.array([0.06, 0.08]), np.array([0.005, 0.01]), np.array([0.4, 2.0])
    t = np.linspace(0, 10, 51)
    rho = performance_function(t, rho0, rho_inf, l)
    np.testing.assert_allclose(rho[0], rho0)
    np.testing.assert_allclose(rho[-1], rho_inf + (rho0 - rho_inf) * np.exp(-10 * l))
    h = 1e-6
    fd = (performance_function(t + h, rho0, rho_inf, l) - performance_function(t - h, rho0, rho_inf, l)) / (2 * h)
    np.testing.assert_allclose(performance_rate(t, rho0, rho_inf, l), fd / rho, rtol=1e-6, atol=1e-10)
    assert np.all(np.diff(rho, axis=0) < 0)


def test_funnel_lyapunov_derivative():
    """(F6): along the ideal loop, dV/dt = −Σ (β/b)² κ² e² — including the explicit time
    dependence of the funnel, which the ρ̇/ρ term of the command must cancel."""
    rng = np.random.default_rng(11)
    bounds = PerformanceBounds(np.array([0.06, 0.08]), np.array([0.005, 0.005]), np.array([0.4, 0.7]), np.array([1.0, 0.5]))
    k, gamma = np.array([1.0, 1.5]), np.array([30.0, 20.0])
    beta_of = lambda e: active_bound(e, bounds.rho_inf, bounds.lower * bounds.rho_inf)  # noqa: E731
    for _ in range(20):
        t = rng.uniform(0, 5)
        q = np.array([0.135, 1.82]) + rng.normal(scale=0.2, size=2)
        phi_hat = PHI + rng.normal(scale=0.15, size=2)
        b_now = lambda e, t: active_bound(e, bounds.upper_at(t), bounds.lower_at(t))  # noqa: E731
        e = rng.uniform(-0.7, 0.7, size=2) * b_now(np.ones(2), t)
        e = np.where(e < 0, e * bounds.lower, e)
        xdd = rng.normal(scale=0.1, size=2)
        b = b_now(e, t)
        kappa = barrier_gain(e, k, b)
        u = control_law(KIN.jacobian(q, phi_hat), xdd, kappa - bounds.rate_at(t), e)
        e_dot = xdd - KIN.jacobian(q, PHI) @ u
        ph_dot = adaptation_rate(KIN.regressor(q, u), (beta_of(e) / b) ** 2 * kappa, e, gamma)
        v = lambda e, ph, t: lyapunov_funnel(e, PHI - ph, k, b_now(e, t), beta_of(e), gamma)  # noqa: E731
        h = 1e-7
        numeric = (v(e + h * e_dot, phi_hat + h * ph_dot, t + h) - v(e - h * e_dot, phi_hat - h * ph_dot, t - h)) / (2 * h)
        np.testing.assert_allclose(numeric, -np.sum((beta_of(e) / b) ** 2 * kappa**2 * e**2), rtol=1e-5, atol=1e-12)


def test_constant_bounds_give_the_paper_law_exactly():
    params = PPCController.Params(k=[1.0, 1.0], Gamma=[30.0, 30.0], phi_hat0=[0.2, 0.2])
    ctx = dict(n_joints=2, n_task=2, delta=np.array([0.02, 0.01]), period=1e-3)
    paper = PPCController(params, ControlContext(**ctx))
    asym = PPCController(params, ControlContext(**ctx, bounds=PerformanceBounds.constant([0.02, 0.01], [1.0, 1.0 - 1e-16])))
    q, x_d, xdd = np.array([0.135, 1.82]), np.array([0.45, 0.45]), np.array([0.1, 0.0])
    x = KIN.forward(q, PHI)
    assert paper.paper_bounds and not asym.paper_bounds
    np.testing.assert_allclose(paper.compute(0.0, q, x, x_d, xdd), asym.compute(0.0, q, x, x_d, xdd), rtol=1e-15)
    np.testing.assert_allclose(paper.phi_hat, asym.phi_hat, rtol=1e-15)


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
    return {e: simulate(loads_scenario(funnel_text(4.0), path=str(SCENARIOS / "funnel.yaml")).with_engine(e)) for e in ("kinematic", "mujoco")}


@pytest.mark.parametrize("engine", ["kinematic", "mujoco"])
def test_error_stays_inside_the_shrinking_funnel(short_runs, engine):
    r = short_runs[engine]
    assert r.success
    log = r.log
    t, e, upper = log.column("t"), log.column("e"), log.column("delta")
    # the logged bound is rho(t), loose at the start and tight by the end
    np.testing.assert_allclose(upper, performance_function(t, [0.06, 0.08], [0.005, 0.005], [0.4, 0.4]), rtol=1e-15)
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
    from ppc_mujoco.recording.rerun import RerunSink

    def rows(path, entity):
        out = subprocess.run([rerun, "rrd", "print", str(path)], capture_output=True, text=True, timeout=120, check=True).stdout
        return sum(int(m.group(1)) for m in re.finditer(rf"with (\d+) rows .* - {re.escape(entity)} - data columns: \[Scalars", out))

    funnel = loads_scenario(funnel_text(1.5), path=str(SCENARIOS / "funnel.yaml")).with_engine("kinematic")
    simulate(funnel, sinks=[RerunSink(tmp_path / "funnel.rrd")])
    assert rows(tmp_path / "funnel.rrd", "/error/e2/bounds") == 1500
    const = loads_scenario(funnel_text(1.5, "  Delta: [0.06, 0.08]\n"), path=str(SCENARIOS / "funnel.yaml")).with_engine("kinematic")
    simulate(const, sinks=[RerunSink(tmp_path / "const.rrd")])
    assert rows(tmp_path / "const.rrd", "/error/e2/bounds") == 2
