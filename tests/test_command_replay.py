"""A run's recorded commands replayed through ``mujoco.rollout`` (``arm.replay``): the ctrl
of every physics step, and the run's own states, bit for bit, for every shipped scenario."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ppc_mujoco.arm.replay import CommandReplay, held_controls
from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.simulation.poses import PoseSampler
from ppc_mujoco.simulation.prepare import prepare
from ppc_mujoco.spec.shipped import names
from ppc_mujoco.spec.variants import variant

from .conftest import ROOT

STEPS = 200


def test_the_ctrl_of_a_physics_step_is_its_hold_s_command_times_the_servo_s_factor():
    arm = type("ArmIds", (), {"actuator_ids": np.array([2, 0]), "ctrl_per_u": np.array([1.0, 0.5])})()
    u = np.array([[1.0, 2.0], [3.0, 4.0]])
    control = held_controls(arm, u, 3, np.array([-1.0, 7.0, -2.0]))
    assert control.shape == (6, 3)
    assert np.array_equal(control[:3], [[1.0, 7.0, 1.0]] * 3)  # u_0 held three steps; actuator 1 at its start ctrl
    assert np.array_equal(control[3:], [[2.0, 7.0, 3.0]] * 3)


@pytest.mark.parametrize("name", sorted(names("scenario")))
def test_the_replayed_commands_are_the_run_s_own_motion_at_every_instant(name):
    """The run's site position at every control instant, from the replay's states, is its
    recorded ``x_true`` to the bit: rollout's ``mj_step`` is the loop's ``mj_step1`` /
    ``mj_step2`` (an RK4 model, e.g. reacher, is stepped by Euler by both: load_arm sets it)."""
    s = variant(ROOT / "scenarios" / f"{name}.yaml", {"on_violation": "continue"})
    res = simulate(dataclasses.replace(s, duration=STEPS * prepare(s).scenario.control_period), keep_log=True)
    log, arm, sc = res.kept_log(), res.setup.arm, res.scenario
    u, x_true = log.column("u"), log.column("x_true")
    replay = CommandReplay(arm, sc.q0, u[:-1], sc.substeps)
    replay.run()
    qpos = replay.qpos()
    assert qpos.shape == ((len(u) - 1) * sc.substeps + 1, arm.model.nq)
    site = PoseSampler(replay.model, np.arange(arm.model.nq), [], arm.site_id)(qpos[::sc.substeps])[2]
    assert np.array_equal(site[:, arm.task_axes], x_true)
