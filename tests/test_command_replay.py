"""A run's recorded commands replayed through ``mujoco.rollout`` (``arm.replay``): the ctrl
of every physics step, and the run's own states, bit for bit, for every shipped scenario."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from ppc_mujoco.apps.between_samples import physics_steps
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


#: A two-link arm with velocity servos, its end effector the site ``tip``.
_LINKS = """
      <body name="link1">
        <joint name="shoulder"/>
        <geom fromto="0 0 0 0.5 0 0" mass="1"/>
        <body name="link2" pos="0.5 0 0">
          <joint name="elbow"/>
          <geom fromto="0 0 0 0.4 0 0" mass="0.5"/>
          <body name="hand" pos="0.4 0 0"><geom type="sphere" size="0.03" mass="0.1"/><site name="tip"/></body>
        </body>
      </body>"""


def _keyframed(name: str, world: str, mpos: str, contacts: bool) -> str:
    """The arm in ``world`` (``{links}`` where it goes), starting at the keyframe ``home``: q, and
    the mocap body at ``mpos``."""
    collide = "" if contacts else ' contype="0" conaffinity="0"'
    return f"""<mujoco model="{name}">
  <option timestep="0.001" integrator="implicitfast"/>
  <default><joint axis="0 0 1" armature="0.01" damping="0.1"/><geom type="capsule" size="0.02"{collide}/></default>
  <worldbody>{world.format(links=_LINKS)}
  </worldbody>
  <actuator><velocity joint="shoulder" kv="200"/><velocity joint="elbow" kv="100"/></actuator>
  <keyframe><key name="home" qpos="0.3 1.5" mpos="{mpos}"/></keyframe>
</mujoco>
"""


#: A mocap block that the keyframe puts against the hand (its body ``pos`` is 3 m away).
OBSTACLE = _keyframed("obstacle", '{links}\n    <body name="block" mocap="true" pos="3 3 0"><geom type="box" size="0.05 0.05 0.05"/></body>',
                      "0.40 0.60 0", contacts=True)
#: The arm's base a mocap body that the keyframe moves 0.11 m from its ``pos``.
MOCAP_BASE = _keyframed("mocap_base", '\n    <body name="base" mocap="true" pos="0 0 0"><geom type="box" size="0.05 0.05 0.05"/>'
                        '{links}\n    </body>', "0.1 -0.05 0", contacts=False)


def keyframed_scenario(folder: Path, model: str, duration: float = 0.2) -> Path:
    """``folder/arm.xml`` (``model``) and a scenario of it from its keyframe ``home``."""
    (folder / "arm.xml").write_text(model)
    path = folder / "keyframed.yaml"
    path.write_text(
        f"model: arm.xml\nend_effector: {{site: tip}}\njoints: [shoulder, elbow]\nq0: home\nduration: {duration}\n"
        "trajectory: {name: paper_circle, center: start, radius: 0.02}\n"
        "controller: {name: ppc, kinematics: mjcf, k: [1, 1], Gamma: [10, 10], phi_hat0: [0.4, 0.3]}\n"
        "bounds: {Delta: [0.02, 0.02]}\n")
    return path


def test_a_keyframe_s_mocap_pose_is_in_the_replay_as_in_the_run(tmp_path):
    """The run starts at the keyframe, whose mocap block touches the hand (``mpos``, not the
    body's ``pos``); the engine sets it (``mjSTATE_INTEGRATION`` has the mocap poses), so the
    replay must too: ``mujoco.rollout`` resets every user input not in ``control_spec`` to the
    model's default (the mocap body's ``pos``, 3 m away)."""
    res = simulate(variant(keyframed_scenario(tmp_path, OBSTACLE)), keep_log=True)
    log, arm, sc = res.kept_log(), res.setup.arm, res.scenario
    u, q_true = log.column("u"), log.column("q_true")
    replay = CommandReplay(arm, sc.q0, u[:-1], sc.substeps)
    replay.run()
    assert np.array_equal(replay.qpos()[::sc.substeps][:, arm.qpos_adr], q_true)


def test_an_arm_on_a_keyframe_s_mocap_base_is_replayed_and_judged_between_samples_where_the_run_was(tmp_path):
    """The arm's base is a mocap body the keyframe moves 0.11 m: the replay's site at every
    control instant (``physics_steps``, the between-samples judgement) is the run's ``x_true``,
    the mocap pose held as in the run (not the model's, which would put every point 0.11 m off)."""
    res = simulate(variant(keyframed_scenario(tmp_path, MOCAP_BASE)), keep_log=True)
    x_true = res.kept_log().column("x_true")
    t, x, every = physics_steps(res)
    assert every == res.scenario.substeps and len(t) == len(x) == (len(x_true) - 1) * every + 1
    assert np.array_equal(x[::every], x_true)
