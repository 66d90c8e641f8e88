"""The rival laws and the robust modifications against their formulas, written here again
in plain NumPy from the closed-form kinematics of the paper's arm (eqs. 25–26), not from the
package's product-of-exponentials code: the Bechlioulis–Rovithakis log transformation, the
funnel gain, and σ-modification, dead zone, normalised gradient, freezing, a limited
adaptation gain and the error filter as options of ``ppc``. Then: each rival's V never
increases under the ideal engine, and each runs the paper's scenario inside the bounds."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from ppc_mujoco.apps import style
from ppc_mujoco.kernels import PPC, BechlioulisRovithakis, FunnelController, get_controller_class, registered_controllers
from ppc_mujoco.kernels.gain_law import GainArrays, GainLaw
from ppc_mujoco.maths.kinematics import planar_two_link
from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.spec.variants import variant

from .conftest import ROOT, SCENARIOS
from .kernel_helpers import OneRun, observation

CHAIN = planar_two_link()
T = 1e-3


def jacobian_np(q, phi):
    """Eq. 25."""
    l1, l2 = phi
    s1, c1, s12, c12 = np.sin(q[0]), np.cos(q[0]), np.sin(q[0] + q[1]), np.cos(q[0] + q[1])
    return np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])


def regressor_np(q, u):
    """Eq. 26: W(q, u) with J(q) u = W(q, u) φ."""
    s1, c1, s12, c12 = np.sin(q[0]), np.cos(q[0]), np.sin(q[0] + q[1]), np.cos(q[0] + q[1])
    return np.array([[-s1 * u[0], -s12 * (u[0] + u[1])], [c1 * u[0], c12 * (u[0] + u[1])]])


def random_state(rng, inside=0.97):
    q = rng.uniform(-1, 1, 2) + [0.2, 1.6]
    upper, lower = rng.uniform(0.005, 0.03, 2), rng.uniform(0.005, 0.03, 2)
    fraction = rng.uniform(-inside, inside, 2)  # e / (its active bound)
    e = np.where(fraction >= 0, fraction * upper, fraction * lower)
    return q, e, upper, lower, rng.normal(scale=0.2, size=2), rng.uniform(0.3, 0.8, 2)


def run_of(cls, **params):
    base = {"k": [1.3, 0.7], "Gamma": [30.0, 20.0], "phi_hat0": [0.4, 0.3]}
    return OneRun(cls, cls.Params(**{**base, **params}), chain=CHAIN, n=2, m=2, p=2, period=T)


@pytest.mark.parametrize("funnel", [False, True], ids=["constant_bounds", "shrinking_funnel"])
def test_bechlioulis_rovithakis_command_and_adaptation_are_their_formulas(funnel):
    rng = np.random.default_rng(11)
    k, gamma = np.array([1.3, 0.7]), np.array([30.0, 20.0])
    for _ in range(40):
        q, e, upper, lower, xdd, phi_hat = random_state(rng)
        rate = -rng.uniform(0, 2, 2) if funnel else np.zeros(2)
        steady_u, steady_l = (0.5 * upper, 0.5 * lower) if funnel else (upper, lower)
        run = run_of(BechlioulisRovithakis)
        run.phi_hat[:] = phi_hat
        obs = observation(q=q, e=e, xdot_d=xdd, upper=upper, lower=lower, log_rate=rate, steady_upper=steady_u,
                          steady_lower=steady_l)
        assert run.step(obs) == 0
        b = np.where(e >= 0, upper, lower)
        beta = np.where(e >= 0, steady_u, steady_l)
        xi = e / b
        eps = np.log((1 + xi) / (1 - xi))  # the transformed error of Bechlioulis and Rovithakis
        u = np.linalg.solve(jacobian_np(q, phi_hat), xdd + k * b / 2 * eps - rate * e)
        np.testing.assert_allclose(run.out.u, u, rtol=1e-10, atol=1e-13)
        np.testing.assert_allclose(run.out.kappa, k * np.arctanh(xi) / xi, rtol=1e-12)
        np.testing.assert_allclose(run.out.u_feedforward, np.linalg.solve(jacobian_np(q, phi_hat), xdd), rtol=1e-10, atol=1e-13)
        s = k * beta**2 * np.arctanh(xi) / (b * (1 - xi**2))
        np.testing.assert_allclose(run.phi_hat, phi_hat - T * gamma * (regressor_np(q, u).T @ s), rtol=1e-12)


def test_funnel_controller_command_and_adaptation_are_their_formulas():
    rng = np.random.default_rng(12)
    k, gamma = np.array([1.3, 0.7]), np.array([30.0, 20.0])
    for _ in range(40):
        q, e, upper, lower, xdd, phi_hat = random_state(rng)
        run = run_of(FunnelController, kappa_max=1e6)
        run.phi_hat[:] = phi_hat
        assert run.step(observation(q=q, e=e, xdot_d=xdd, upper=upper, lower=lower)) == 0
        b = np.where(e >= 0, upper, lower)
        kappa = k * b / (b - np.abs(e))  # the funnel gain 1/(rho - |e|), scaled to k at e = 0
        u = np.linalg.solve(jacobian_np(q, phi_hat), xdd + kappa * e)
        np.testing.assert_allclose(run.out.kappa, kappa, rtol=1e-12)
        np.testing.assert_allclose(run.out.u, u, rtol=1e-10, atol=1e-13)
        np.testing.assert_allclose(run.phi_hat, phi_hat - T * gamma * (regressor_np(q, u).T @ (kappa * e)), rtol=1e-12)


def barrier_kappa(k, e, b):
    return k * (1 + np.tan(np.pi * e**2 / (2 * b**2)) ** 2)


@pytest.mark.parametrize("option", ["sigma", "dead_zone", "normalise", "freeze_near", "adaptation_gain_max"])
def test_robust_modifications_of_the_adaptive_law_are_their_formulas(option):
    rng = np.random.default_rng(13)
    k, gamma = np.array([1.3, 0.7]), np.array([30.0, 20.0])
    params = {"sigma": {"sigma": 0.5, "sigma_centre": [0.5, 0.35]}, "dead_zone": {"dead_zone": 0.4},
              "normalise": {"normalise": True}, "freeze_near": {"freeze_near": 0.8},
              "adaptation_gain_max": {"adaptation_gain_max": 2.0}}[option]
    for _ in range(40):
        q, e, upper, lower, xdd, phi_hat = random_state(rng)
        run = run_of(PPC, kappa_max=1e6, **params)
        run.phi_hat[:] = phi_hat
        assert run.step(observation(q=q, e=e, xdot_d=xdd, upper=upper, lower=lower)) == 0
        b = np.where(e >= 0, upper, lower)
        kappa = barrier_kappa(k, e, b)
        u = np.linalg.solve(jacobian_np(q, phi_hat), xdd + kappa * e)
        np.testing.assert_allclose(run.out.u, u, rtol=1e-10, atol=1e-13)  # the command is the paper's
        w = regressor_np(q, u)
        s = kappa * e
        scale, leak = 1.0, np.zeros(2)
        if option == "sigma":
            leak = -0.5 * gamma * (phi_hat - [0.5, 0.35])
        elif option == "dead_zone":
            s = np.where(np.abs(e) < 0.4 * b, 0.0, s)
        elif option == "normalise":
            scale = 1 / (1 + np.sum(w**2))
        elif option == "freeze_near":
            s = s * (0.0 if np.any(np.abs(e) >= 0.8 * b) else 1.0)
        else:
            s = np.where(kappa > 2.0, 2.0 * e, s)
        np.testing.assert_allclose(run.phi_hat, phi_hat + T * (-scale * gamma * (w.T @ s) + leak), rtol=1e-12, atol=1e-15)


def test_the_error_filter_is_a_first_order_low_pass_of_the_measured_error():
    rng = np.random.default_rng(14)
    tau_f = 0.004
    alpha = 1 - np.exp(-T / tau_f)
    run = run_of(PPC, error_filter=tau_f)
    q, _, upper, lower, xdd, phi_hat = random_state(rng)
    run.phi_hat[:] = phi_hat
    filtered = None
    for k in range(5):
        e = rng.uniform(-0.5, 0.5, 2) * np.minimum(upper, lower)
        filtered = e.copy() if k == 0 else filtered + alpha * (e - filtered)
        phi_before = run.phi_hat.copy()
        assert run.step(observation(q=q, e=e, xdot_d=xdd, upper=upper, lower=lower), k=k) == 0
        b = np.where(filtered >= 0, upper, lower)
        kappa = barrier_kappa(np.array([1.3, 0.7]), filtered, b)
        u = np.linalg.solve(jacobian_np(q, phi_before), xdd + kappa * filtered)
        np.testing.assert_allclose(run.out.u, u, rtol=1e-10, atol=1e-13)


@pytest.mark.parametrize("name,k", [("bechlioulis_rovithakis", 2.0), ("funnel_controller", 1.0)])
def test_each_rival_keeps_the_bound_and_its_v_never_rises_under_the_ideal_engine(name, k):
    """(With k = 1 the log transformation leaves the bound at T = 1 ms: its V(0) allows
    |e2| up to 1 − 2e-7 of Δ2, which a 1 ms step overshoots; docs/studies.md.)"""
    scenario = variant(SCENARIOS / "paper.yaml", {"duration": 3.0, "engine": "kinematic", "controller.name": name,
                                                 "controller.k": [k, k]})
    r = simulate(scenario)
    v = r.kept_log().column("lyapunov")
    assert r.status == "completed" and np.all(r.metrics.held)
    assert r.metrics.v_max_rise < 1e-5 * v[0], (r.metrics.v_max_rise, v[0])  # integration error (ppc: 1e-6)
    assert v[-1] < 0.2 * v[0]


def gain_laws() -> list[type[GainLaw]]:
    """The registered laws given by their triple (gain, drive, potential)."""
    classes = [get_controller_class(name) for name in registered_controllers()]
    return [cls for cls in classes if isinstance(cls, type) and issubclass(cls, GainLaw)]


def test_the_gain_laws_share_one_arrays_type_and_step_with_their_own_gain():
    """One skeleton: every gain law packs into ``GainArrays`` (its name in ``tag``), and the
    step of each one computes its own κ (capped), drive and V from its own functions."""
    laws = gain_laws()
    assert {PPC, BechlioulisRovithakis, FunnelController} <= set(laws)
    rng = np.random.default_rng(31)
    q, e, upper, lower, xdd, _ = random_state(rng, inside=0.9)
    for cls in laws:
        run = run_of(cls, kappa_max=50.0)
        assert type(run.par) is GainArrays and run.par.tag.name == cls.name
        assert run.step(observation(q=q, e=e, xdot_d=xdd, upper=upper, lower=lower)) == 0
        b = np.where(e >= 0, upper, lower)
        k = np.array([1.3, 0.7])
        kappa = np.minimum([cls.gain(e[i], k[i], b[i]) for i in range(2)], 50.0)
        np.testing.assert_allclose(run.out.kappa, kappa, rtol=1e-15)
        np.testing.assert_allclose(run.work.drive, [cls.drive(e[i], k[i], kappa[i], b[i], b[i]) for i in range(2)],
                                   rtol=1e-15)
        phi = np.array([0.6, 0.4])
        v = run.lyapunov(observation(q=q, e=e, xdot_d=xdd, upper=upper, lower=lower), run.out.phi_used, phi)
        tilde = phi - run.out.phi_used
        expected = sum(cls.potential(e[i], k[i], b[i], b[i]) for i in range(2)) + 0.5 * np.sum(tilde**2 / [30.0, 20.0])
        np.testing.assert_allclose(v, expected, rtol=1e-14)


def test_each_gain_laws_drive_is_the_derivative_of_its_potential():
    """What makes V fall (``docs/rivals.md``): ``dP/de = s`` with the law's own (uncapped) gain,
    and P grows on the way to the bound; checked for every registered law of this kind."""
    rng = np.random.default_rng(32)
    for cls in gain_laws():
        for _ in range(20):
            k, bound = rng.uniform(0.5, 2.0), rng.uniform(0.005, 0.03)
            steady = bound * rng.uniform(0.3, 1.0)
            e = bound * rng.uniform(-0.95, 0.95)
            h = 1e-7 * bound
            numeric = (cls.potential(e + h, k, bound, steady) - cls.potential(e - h, k, bound, steady)) / (2 * h)
            drive = cls.drive(e, k, cls.gain(e, k, bound), bound, steady)
            np.testing.assert_allclose(numeric, drive, rtol=1e-5, atol=1e-12, err_msg=cls.name)
        near = [cls.potential(f * 0.01, 1.0, 0.01, 0.01) for f in (0.0, 0.5, 0.9, 0.99, 0.999999)]
        assert near[0] == 0.0 and np.all(np.diff(near) > 0) and near[-1] > 5 * near[2], (cls.name, near)


def test_the_engine_steps_each_gain_law_by_its_tag():
    """The compiled loop picks each law's step by the name in its arrays (they share one
    type): the logged κ of a short ideal run is that law's gain of the logged error."""
    for cls in gain_laws():
        scenario = variant(SCENARIOS / "paper.yaml", {"duration": 0.05, "engine": "kinematic", "controller.name": cls.name})
        log = simulate(scenario).kept_log()
        e, kappa = log.column("e"), log.column("kappa")
        delta, k = (0.02, 0.01), (1.0, 1.0)
        want = np.minimum([[cls.gain(row[i], k[i], delta[i]) for i in range(2)] for row in e], 1.0 / scenario.control_period)
        np.testing.assert_allclose(kappa, want, rtol=1e-15, err_msg=cls.name)


def test_every_registered_law_has_its_own_colour(monkeypatch):
    """A law the figure style does not name (here one registered on the fly) is never coloured as ppc."""
    names = [*registered_controllers(), "tanh_barrier"]
    monkeypatch.setattr(style, "registered_controllers", lambda: names)
    laws = [n for n in names if not n.startswith("ppc")]
    colours = [style.law_colour(n) for n in laws]
    assert style.law_colour("ppc") not in colours and len(set(colours)) == len(laws)
    assert style.law_marker("tanh_barrier_k2") == style.law_marker("tanh_barrier") != style.law_marker("ppc")


def test_ppc_without_its_kappa_cap_is_drawn_apart_from_ppc_and_its_modifications():
    """``ppc_no_kappa_cap`` (scenarios/studies/laws.yaml) is the paper's law itself, not a robust
    modification: a style of its own, neither ppc's nor the σ-modification's."""
    styles = {label: (style.law_colour(label), style.law_marker(label))
              for label in ("ppc", "ppc_no_kappa_cap", "ppc_sigma_modification", "ppc_error_filter")}
    assert len(set(styles.values())) == len(styles), styles


CACHED = """
import json
from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.simulation.loop import loop_function
from ppc_mujoco.spec.variants import variant
for name in ("ppc", "funnel_controller"):
    simulate(variant(%r, {"duration": 0.01, "engine": "kinematic", "controller.name": name}))
stats = loop_function().stats
print(json.dumps({"hits": sum(stats.cache_hits.values()), "misses": sum(stats.cache_misses.values())}))
"""


def test_a_second_process_loads_the_compiled_loop_from_the_cache():
    """The laws share one Arrays type but not one numba type (the tag's type is the law's
    name): each has its own entry of the cached loop, which the next process loads."""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_DISABLE_JIT"}
    code = CACHED % str(SCENARIOS / "paper.yaml")
    for _ in range(2):
        out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, check=True)
    stats = json.loads(out.stdout.splitlines()[-1])
    assert stats == {"hits": 2, "misses": 0}, stats
