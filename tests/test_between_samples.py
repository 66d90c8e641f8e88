"""The bound between samples (``apps.between_samples``): the motion of a hold rebuilt from a
run's log and judged between the control instants."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ppc_mujoco import load_scenario
from ppc_mujoco.apps.between_samples import dense_motion, judge, judge_run, physics_steps
from ppc_mujoco.apps.studies import Runner, load_study
from ppc_mujoco.arm.model import load_arm
from ppc_mujoco.simulation.engine import simulate

from .conftest import ROOT


@pytest.fixture(scope="module")
def paper():
    scenario = load_scenario(ROOT / "scenarios" / "paper.yaml")
    return scenario, load_arm(scenario)


def test_the_dense_motion_is_the_engine_s_linear_hold_with_the_instants_as_recorded():
    t = np.array([0.0, 0.01, 0.02])
    q = np.array([[0.0, 1.0], [0.1, 0.9], [0.3, 0.9]])
    u = np.array([[10.0, -10.0], [20.0, 0.0], [5.0, 5.0]])
    t_d, q_d = dense_motion(t, q, u, 0.01, 4)
    assert len(t_d) == 2 * 4 + 1 and np.array_equal(t_d[::4], t) and np.array_equal(q_d[::4], q)
    assert t_d[5] == pytest.approx(0.0125) and q_d[5] == pytest.approx([0.1 + 0.0025 * 20.0, 0.9])
    assert q_d[2] == pytest.approx([0.05, 0.95])


def test_a_motion_that_leaves_the_bound_between_two_instants_that_both_hold(paper):
    """Joint 1 turns by 2π − 0.01 rad over one 10 ms hold: at both instants the end effector is
    within (0.22, 0.45) of the bounds of the desired point, half way through the hold it is on the
    far side of the base. The instants hold; the motion between them does not."""
    scenario, arm = paper
    period = 0.01
    q0 = np.asarray(scenario.q0, dtype=float)
    u = np.array([(2 * math.pi - 0.01) / period, 0.0])
    t = np.array([0.0, period])
    q = np.array([q0, q0 + period * u])
    us = np.array([u, u])
    b = judge(t, q, us, period, 16, arm, scenario.trajectory, scenario.bounds)
    assert b.ratio_samples < 0.5 and math.isnan(b.crossing_samples)  # both instants hold
    assert b.ratio_between > 10.0 and 0.0 < b.crossing_dense < period  # the motion crossed between them
    # the same instants with a slow hold (a turn of −0.01 rad) hold between them too
    slow = np.array([-0.01 / period, 0.0])
    calm = judge(t, np.array([q0, q0 + period * slow]), np.array([slow, slow]), period, 16, arm, scenario.trajectory,
                 scenario.bounds)
    assert calm.ratio_between < 0.5 and math.isnan(calm.crossing_dense)


def test_a_real_run_rebuilt_at_its_instants_is_the_engine_s_own_and_the_motion_crosses_no_later(tmp_path, monkeypatch):
    """Draw 0 of the control period study at T = 33 ms (kinematic engine) breaks at an instant:
    the rebuilt x_true at the instants is the recorded one bit for bit, the instants' first
    crossing is the loop's, and the motion left the bound within the hold before it."""
    monkeypatch.chdir(tmp_path)
    sf, path = load_study(ROOT / "scenarios" / "studies" / "control_period.yaml")
    runner = Runner(sf, path, threads=1, say=lambda line: None)
    draw = runner.draws([0])[0]
    res = simulate(runner.scenario({**draw, "engine": "kinematic", "control_period": 0.033}))
    b = judge_run(res, 16)
    assert b.rebuilt == 0.0
    crossing = float(np.nanmin(res.metrics.first_crossing))
    assert b.crossing_samples == crossing and b.ratio_samples >= 1.0
    assert crossing - 0.033 < b.crossing_dense <= crossing


def test_a_mujoco_run_replayed_is_the_loop_s_own_at_every_instant(tmp_path, monkeypatch):
    """Draw 0 at T = 33 ms under MuJoCo (33 physics steps a hold): the replay by the loop's calls
    gives the recorded x_true at every instant bit for bit, its crossing at the instants is the
    loop's, and the physics steps between them are judged too."""
    monkeypatch.chdir(tmp_path)
    sf, path = load_study(ROOT / "scenarios" / "studies" / "control_period.yaml")
    runner = Runner(sf, path, threads=1, say=lambda line: None)
    draw = runner.draws([0])[0]
    (res,) = runner.logged([{**draw, "control_period": 0.033}])
    assert res.scenario.engine == "mujoco" and res.scenario.substeps == 33
    t, x, every = physics_steps(res)
    assert x.shape == (len(t), 2)
    assert every == 33 and len(t) == 33 * (len(res.kept_log().column("t")) - 1) + 1
    b = judge_run(res, 16)
    assert b.rebuilt == 0.0 and not math.isnan(b.ratio_between)
    crossing = float(np.nanmin(res.metrics.first_crossing))
    assert b.crossing_samples == crossing and crossing - 0.033 < b.crossing_dense <= crossing
