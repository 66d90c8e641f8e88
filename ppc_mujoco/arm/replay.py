"""A run's recorded commands replayed open loop through MuJoCo's own C rollout
(``mujoco.rollout``): the same model, start state, physics steps and ctrl as the run.

The compiled loop (``simulation/loop.py``, step 7) writes ``ctrl = ctrl_per_u u_k`` into the
controlled joints' servos once a control step and holds it over the hold's ``substeps``
physics steps, each an ``mj_step1`` / ``mj_step2``; every other actuator keeps the start
state's ctrl. ``held_controls`` is that ctrl, one row per physics step, and ``CommandReplay``
steps it with ``mujoco.rollout`` (one thread, no Python per step) from the engine's start
state (``Arm.reset``: ``mj_setState`` of the full physics state, the warm start and the ctrl).
``mujoco.rollout``'s ``mj_step`` is the loop's ``mj_step1`` + ``mj_step2`` for every
integrator but RK4, which the split step does not have (``mj_step2`` integrates by Euler);
an arm's model never asks for RK4 (``load_arm`` sets a model's RK4 to Euler, what the loop
steps it by: ``arm.physics.STEPPED_AS``). So the replay's states are the run's, bit for bit
(``tests/test_between_samples.py``, ``tests/test_command_replay.py``), and a benchmark's
rollout of them is MuJoCo doing the run's own motion.
"""

from __future__ import annotations

import mujoco
import numpy as np
from mujoco.rollout import Rollout

from .model import Arm

__all__ = ["held_controls", "CommandReplay"]

_FULL = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
#: What a rollout's control rows set at every step: every user input (ctrl first, then the applied
#: forces, ``eq_active``, the mocap poses, userdata); rollout resets what they leave out to the
#: model's defaults, and the run keeps the start state's (a keyframe's mocap poses).
_USER = int(mujoco.mjtState.mjSTATE_USER)


def held_controls(arm: Arm, u: np.ndarray, substeps: int, start_ctrl: np.ndarray) -> np.ndarray:
    """``(K substeps, nu)`` the ctrl of every physics step of ``K`` holds of the commands
    ``u (K, n)`` [rad/s]: ``ctrl_per_u u_k`` on the controlled joints' servos
    (``arm.actuator_ids``), held over the hold's ``substeps`` steps; every other actuator at
    ``start_ctrl (nu,)``, the start state's."""
    u = np.asarray(u, dtype=float).reshape(-1, len(arm.actuator_ids))
    control = np.repeat(np.asarray(start_ctrl, dtype=float)[None, :], len(u) * substeps, axis=0)
    control[:, arm.actuator_ids] = np.repeat(arm.ctrl_per_u * u, substeps, axis=0)
    return control


class CommandReplay:
    """The commands ``u (K, n)`` of a run of ``arm`` from ``q0`` (``Arm.reset``), held
    ``substeps`` physics steps each, ready to be stepped by ``mujoco.rollout`` (one thread):
    the start state, the ctrl of every step (``held_controls``) and the states' buffer are
    made here, so that ``run()`` is MuJoCo's C loop alone.

    Attributes:
      model: the model stepped (the arm's).
      control: ``(K substeps, nu)`` the ctrl of every physics step.
      inputs: ``(K substeps, nuser)`` every user input of every physics step (``mjSTATE_USER``):
        ``control`` in its first ``nu`` columns, the rest the start state's.
      start: ``(nstate,)`` the start state (``mjSTATE_FULLPHYSICS``).
      states: ``(K substeps, nstate)`` the state after each physics step (``run()`` fills it).
    """

    def __init__(self, arm: Arm, q0: np.ndarray, u: np.ndarray, substeps: int):
        self.model = arm.model
        self.data = mujoco.MjData(self.model)
        arm.reset(self.data, np.asarray(q0, dtype=float))
        self.start = np.empty(mujoco.mj_stateSize(self.model, _FULL))
        mujoco.mj_getState(self.model, self.data, self.start, _FULL)
        self.warmstart = self.data.qacc_warmstart.copy()
        self._mocap = (self.data.mocap_pos.copy(), self.data.mocap_quat.copy())  # rollout steps self.data
        control = held_controls(arm, u, substeps, self.data.ctrl)
        user = np.empty(mujoco.mj_stateSize(self.model, _USER))
        mujoco.mj_getState(self.model, self.data, user, _USER)
        self.inputs = np.repeat(user[None, :], len(control), axis=0)
        self.inputs[:, :self.model.nu] = control
        self.states = np.empty((len(control), len(self.start)))
        self._sensordata = np.empty((len(control), self.model.nsensordata))
        self._rollout = Rollout(nthread=0)

    @property
    def control(self) -> np.ndarray:
        """``(K substeps, nu)`` the ctrl of every physics step (a view of ``inputs``)."""
        return self.inputs[:, :self.model.nu]

    def run(self) -> np.ndarray:
        """``(K substeps, nstate)`` the states after every physics step, by ``mujoco.rollout``."""
        if len(self.inputs):
            # the arrays as made above (C order, float64): passed as they are, no check or copy per call
            self._rollout.rollout([self.model], [self.data], self.start[None], self.inputs[None], skip_checks=True,
                                  control_spec=_USER, nstep=len(self.inputs), initial_warmstart=self.warmstart[None],
                                  state=self.states[None], sensordata=self._sensordata[None])
        return self.states

    def mocap_start(self) -> tuple[np.ndarray, np.ndarray]:
        """``(mocap_pos, mocap_quat)`` of the start state (held over the replay), e.g. for a
        ``PoseSampler`` of its states."""
        return self._mocap[0].copy(), self._mocap[1].copy()

    def qpos(self) -> np.ndarray:
        """``(K substeps + 1, nq)`` the joint positions at the start and after every physics
        step (of the last ``run()``)."""
        at = mujoco.mj_stateSize(self.model, int(mujoco.mjtState.mjSTATE_TIME))
        return np.concatenate([self.start[None, at:at + self.model.nq], self.states[:, at:at + self.model.nq]])
