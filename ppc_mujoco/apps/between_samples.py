"""The bound between samples: is it kept on the continuous motion, not only at the control instants?

The compiled loop judges the bound once a control step, at the control instants
``t_k = k T`` (``simulation/loop.py``, step 6: the true error at ``t_k``, before the command is
applied); under MuJoCo the physics substeps of a hold (``T`` a multiple of the timestep) are not
judged, and under the kinematic engine nothing is judged between two instants either. Under the
kinematic engine the motion between the instants is known exactly: ``q̇ = u_k`` is constant over
the hold, so

    q(t_k + s T) = q_k + s T u_k,   0 ≤ s < 1,

(the engine's own update ``q_{k+1} = q_k + T u_k`` at s = 1) and ``x_true(t) = f(q(t))`` is the
model's forward kinematics (MuJoCo's ``mj_kinematics``, as the kinematic engine computes it at
the instants). ``dense_motion`` rebuilds a run's recorded ``q, u`` at ``samples`` points a hold,
``judge`` gives the largest ``|e_i|/bound_i`` at the instants and between them, and the first
crossing on each: the instants' verdict is the loop's own, the dense one can only be earlier
(the instants are among its points). No loop change: it re-runs nothing but the kinematics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from ..arm.replay import CommandReplay
from ..maths.bounds import bound_ratio, upper_bound
from ..simulation.poses import PoseSampler
from ..simulation.results import RunResult

__all__ = ["dense_motion", "site_positions", "bound_ratios", "Between", "judge", "judge_points", "physics_steps", "judge_run"]


def dense_motion(t: np.ndarray, q: np.ndarray, u: np.ndarray, period: float, samples: int) -> tuple[np.ndarray, np.ndarray]:
    """``(t_dense (M,), q_dense (M, n))``: every hold between two recorded instants ``t_k``,
    ``t_{k+1}`` cut into ``samples`` points ``t_k + (s / samples) T`` (s = 0 the instant itself),
    ``q = q_k + (s / samples) T u_k``, and the last instant; ``M = (N − 1) samples + 1``."""
    t, q, u = np.asarray(t, dtype=float), np.asarray(q, dtype=float), np.asarray(u, dtype=float)
    frac = np.arange(samples) / samples
    k = np.arange(len(t) - 1)
    t_dense = (k[:, None] + frac[None, :]).reshape(-1) * period
    q_dense = (q[:-1, None, :] + (frac[None, :, None] * period) * u[:-1, None, :]).reshape(-1, q.shape[1])
    t_dense = np.concatenate([t_dense, t[-1:]])
    q_dense = np.concatenate([q_dense, q[-1:]])
    # the instants exactly as recorded (t_k = k T as the loop computes it, q_k as it integrated it)
    t_dense[::samples] = t
    q_dense[::samples] = q
    return t_dense, q_dense


def site_positions(arm: Any, q: np.ndarray) -> np.ndarray:
    """``(M, m)`` the end-effector's task coordinates at the joint angles ``q (M, n)``: the
    model's forward kinematics, the other joints at the start state (as the kinematic engine)."""
    data = mujoco.MjData(arm.model)
    arm.reset(data, np.asarray(q[0], dtype=float))
    out = np.empty((len(q), len(arm.task_axes)))
    for i, qi in enumerate(np.asarray(q, dtype=float)):
        data.qpos[arm.qpos_adr] = qi
        mujoco.mj_kinematics(arm.model, data)
        out[i] = arm.site_position(data)
    return out


def bound_ratios(t: np.ndarray, e: np.ndarray, bounds: Any) -> np.ndarray:
    """``(M, m)`` ``|e_i| / bound_i`` (the active side: ``e_i / ρ_i(t)`` above 0, ``−e_i / (δ_i ρ_i(t))``
    below; ≥ 1 is outside, the loop's crossing rule) at the times ``t (M,)``."""
    e = np.asarray(e, dtype=float)
    out = np.empty_like(e)
    for i in range(e.shape[1]):
        rho0, rho_inf, rate, low = (float(bounds.rho0[i]), float(bounds.rho_inf[i]), float(bounds.rate[i]),
                                    float(bounds.lower[i]))
        for j, (tj, ej) in enumerate(zip(t, e[:, i])):
            up = upper_bound(float(tj), rho0, rho_inf, rate)
            out[j, i] = bound_ratio(float(ej), up, low * up)
    return out


@dataclass(frozen=True)
class Between:
    """A run judged at its control instants and on its motion between them.

    Attributes:
      ratio_samples: the largest ``|e_i|/bound_i`` at the instants (the loop's verdict: ≥ 1 broke).
      ratio_between: the largest at the points strictly between two instants.
      crossing_samples, crossing_dense: the first time with a ratio ≥ 1 at the instants, and on
        every point (NaN: none).
      rebuilt: the largest difference between the rebuilt ``x_true`` at the instants and the
        recorded one [m] (0 when the rebuild is the engine's own kinematics).
    """

    ratio_samples: float
    ratio_between: float
    crossing_samples: float
    crossing_dense: float
    rebuilt: float


def _first(t: np.ndarray, ratio: np.ndarray) -> float:
    hit = np.flatnonzero(ratio >= 1.0)
    return float(t[hit[0]]) if hit.size else math.nan


def judge(t: np.ndarray, q: np.ndarray, u: np.ndarray, period: float, samples: int, arm: Any, trajectory: Any,
          bounds: Any, x_true: np.ndarray | None = None) -> Between:
    """The run of recorded ``t, q, u (N, ·)`` (kinematic engine) judged at its instants and at
    ``samples`` points a hold (``trajectory`` gives ``x_d(t)``, ``bounds`` the bound); ``x_true``,
    the recorded positions at the instants, checks the rebuild."""
    t_dense, q_dense = dense_motion(t, q, u, period, samples)
    return judge_points(t_dense, site_positions(arm, q_dense), samples, trajectory, bounds, x_true)


def judge_points(t_dense: np.ndarray, x: np.ndarray, every: int, trajectory: Any, bounds: Any,
                 x_true: np.ndarray | None = None) -> Between:
    """The end effector at ``x (M, m)`` at times ``t_dense (M,)``, every ``every``-th point an
    instant, judged against the bound at the instants and between them."""
    x_d = np.asarray(trajectory.evaluate(t_dense)[0])
    ratio = np.max(bound_ratios(t_dense, x_d - x, bounds), axis=1)
    at = np.zeros(len(t_dense), dtype=bool)
    at[::every] = True
    rebuilt = math.nan if x_true is None else float(np.max(np.abs(x[at] - np.asarray(x_true))))
    between = ratio[~at]
    return Between(float(np.max(ratio[at])), float(np.max(between)) if between.size else math.nan,
                   _first(t_dense[at], ratio[at]), _first(t_dense, ratio), rebuilt)


def physics_steps(result: RunResult) -> tuple[np.ndarray, np.ndarray, int]:
    """``(t (M,), x (M, m), substeps)``: a MuJoCo run replayed from the engine's start state with
    its recorded commands, the end effector at every physics step (``substeps`` of them a hold,
    the first of each at the control instant): the commands held over each hold's physics steps
    through MuJoCo's own rollout (``arm.replay.CommandReplay``, the run's states bit for bit),
    the site at each state's positions by the model's forward kinematics (``PoseSampler``:
    ``mj_kinematics``, as ``mj_step1`` computes it). A run that stopped at its crossing is
    replayed up to that instant (the last recorded command's hold is not in the log)."""
    sc, arm = result.scenario, result.setup.arm
    log = result.kept_log()
    u, steps = log.column("u"), len(log.column("t"))
    substeps, h = sc.substeps, arm.model.opt.timestep
    replay = CommandReplay(arm, sc.q0, u[:steps - 1], substeps)
    replay.run()
    site = PoseSampler(replay.model, np.arange(replay.model.nq), [], arm.site_id,
                       mocap_start=replay.mocap_start())(replay.qpos())[2]
    k, sub = np.divmod(np.arange(len(site)), substeps)
    return k * sc.control_period + sub * h, site[:, arm.task_axes], substeps


def judge_run(result: RunResult, samples: int) -> Between:
    """``judge`` on a run made with its step log (``keep_log``): under the kinematic engine its
    hold rebuilt at ``samples`` points; under MuJoCo its physics steps replayed (``physics_steps``)."""
    log = result.kept_log()
    sc = result.scenario
    if sc.engine == "mujoco":
        t, x, every = physics_steps(result)
        return judge_points(t, x, every, sc.trajectory, sc.bounds, x_true=log.column("x_true"))
    return judge(log.column("t"), log.column("q_true"), log.column("u"), sc.control_period, samples, result.setup.arm,
                 sc.trajectory, sc.bounds, x_true=log.column("x_true"))
