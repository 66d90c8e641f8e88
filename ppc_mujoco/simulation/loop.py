"""The one stepping loop, compiled: every run, single or in a batch, under either engine.

``run_rows(rows, k0, k1, ...)`` (compiled by ``loop_function()``) advances each run ``b`` in ``rows`` from its next step to
``min(k1, its planned steps)``, on one thread's ``MjData`` (the run's MuJoCo state is
loaded at the start and saved at the end; a batch of runs shares a few ``MjData``, one per
thread, as ``mujoco.batch`` does). Per control step ``k`` at ``t = k T``:

1. the plant at t: ``mj_step1`` (positions and velocities at t; ``mujoco`` engine) or the
   ideal joints ``q`` put into ``qpos`` and ``mj_kinematics`` (``kinematic`` engine), then
   the true ``q`` and site position ``x``;
2. sensing: the measured ``q`` and ``x`` (camera noise, latency, sample period, dropouts;
   encoder noise), from draws the engine made with NumPy for the block;
3. the active bounds at t (``maths.bounds``) and the errors ``e = x_d − x`` (measured) and
   ``e_true = x_d − x_true``;
4. the controller's step (``kernels.controller_step``): a fault stops the run before the
   step is recorded, as does a non-finite command;
5. the record of the step (runs that are recorded), V, the running figures (on ``e_true``);
6. bound events on ``e_true`` (crossing, re-entry); ``on_violation: stop`` stops after the row;
7. the plant over the control period: ``ctrl = u`` (times the servo's command per unit of u:
   its gear), ``mj_step2`` (the servo force at the start of the step, at the joint:
   ``tau_servo`` = gear × actuator force), then ``substeps − 1`` further ``mj_step1`` /
   ``mj_step2`` (unstable physics stops the run), or ``q ← q + T u``; over every physics
   step the force that acted at the joint, ``M Δq̇/h + bias − passive`` (``M``, bias and
   passive forces at the start of that step, which ``mj_step2`` leaves in the data),
   averaged over the control period (``tau_acting``), and their running figures.

A run whose event buffer could not take another step's events pauses; the engine drains
the buffer and calls again. The loop is written once; ``NUMBA_DISABLE_JIT=1`` runs it as
Python (``maths.jit``).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import math
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, NamedTuple, Optional

import numba
import numpy as np

from ..compile_cache import compile_lock, compiled_cache_dir
from ..kernels import Observation, Output, controller_files, controller_lyapunov, controller_step
from ..kernels.events import BOUND_CROSSED, BOUND_REENTERED, NON_FINITE_COMMAND, RUN_STOPPED, UNSTABLE, emit
from ..maths.bounds import active_bound, bound_and_rate, bound_ratio, steady_bound
from ..maths.jit import njit
from .natives import get_state, mj_kinematics, mj_step1, mj_step2, mul_inertia, set_state

__all__ = ["Plant", "ThreadData", "DesiredPath", "BoundArrays", "Sensing", "Record", "Progress", "run_rows",
           "RUNNING", "COMPLETED", "STOPPED", "NEAR_BOUND", "MAX_VALUE", "Scratch", "new_scratch",
           "loop_function", "ready_loop", "compiled_for", "LoopReady", "Compiling"]

#: Status of a run.
RUNNING, COMPLETED, STOPPED = 0, 1, 2

#: "Near the bound" means ``|e_i| >= NEAR_BOUND`` times its active bound.
NEAR_BOUND = 0.9
#: MuJoCo's ``mjMAXVAL``: a state value beyond it (or not finite) is unstable physics.
MAX_VALUE = 1e10


class Plant(NamedTuple):
    """The arms of a batch (leading axis B). ``model (B,)`` ``MjModel`` addresses;
    ``physics (B,)`` True for the ``mujoco`` engine, False for the ideal ``kinematic`` one;
    ``substeps steps (B,)`` physics steps per control step and planned control steps;
    ``period (B,)`` T [s]; ``state (B, S)`` MuJoCo integration states (``state_spec``);
    ``q_ideal (B, n)`` the kinematic engine's joints; ``qpos_adr dof_adr actuator (n,)``,
    ``site`` and ``task_axes (m,)`` (shared by the batch); ``ctrl_per_u (B, n)`` the servo
    command per unit of u (``ctrl = ctrl_per_u u``: the gear of a ``<velocity>`` servo),
    ``gear (B, n)`` (the joint's servo force is ``gear · actuator_force``), ``arm.servo``;
    ``timestep (B,)`` h [s]."""

    model: np.ndarray
    physics: np.ndarray
    substeps: np.ndarray
    steps: np.ndarray
    period: np.ndarray
    state: np.ndarray
    state_spec: int
    q_ideal: np.ndarray
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    actuator: np.ndarray
    site: int
    task_axes: np.ndarray
    ctrl_per_u: np.ndarray
    gear: np.ndarray
    timestep: np.ndarray


class ThreadData(NamedTuple):
    """One thread's ``MjData``: its ``address`` and views of ``qpos qvel qacc ctrl actuator_force``,
    ``qfrc_bias qfrc_passive (nv,)`` and ``site_xpos (nsite, 3)``; scratch ``qvel_start
    dqdot force (nv,)`` for the force that acts over a physics step."""

    address: int
    qpos: np.ndarray
    qvel: np.ndarray
    qacc: np.ndarray
    ctrl: np.ndarray
    actuator_force: np.ndarray
    site_xpos: np.ndarray
    qfrc_bias: np.ndarray
    qfrc_passive: np.ndarray
    qvel_start: np.ndarray
    dqdot: np.ndarray
    force: np.ndarray


class DesiredPath(NamedTuple):
    """``x_d xdot_d (G, block, m)``: the G distinct desired paths over the block; ``of (B,)``
    which one each run follows."""

    x_d: np.ndarray
    xdot_d: np.ndarray
    of: np.ndarray


class BoundArrays(NamedTuple):
    """``rho0 rho_inf decay lower_factor (B, m)`` of ``−lower_factor ρ(t) < e < ρ(t)`` with
    ``ρ(t) = (rho0 − rho_inf) e^(−decay t) + rho_inf`` (the scenario's ``bounds.rate`` and
    ``bounds.lower``)."""

    rho0: np.ndarray
    rho_inf: np.ndarray
    decay: np.ndarray
    lower_factor: np.ndarray


class Sensing(NamedTuple):
    """The measurement model per run (``on (B,)``: off means the controller sees the truth):
    ``camera_noise (B, m)`` [m], ``latency sample (B,)`` [steps], ``dropout (B,)``,
    ``encoder_noise (B, n)`` [rad]; the block's standard-normal and uniform draws
    ``camera_draw (B, block, m)``, ``dropout_draw (B, block)``, ``encoder_draw (B, block, n)``
    (rows at the block's steps); the camera's samples in flight ``ring (B, D+1, m)``,
    ``ring_lost (B, D+1)`` and the delivered one ``held (B, m)``."""

    on: np.ndarray
    camera_noise: np.ndarray
    latency: np.ndarray
    sample: np.ndarray
    dropout: np.ndarray
    encoder_noise: np.ndarray
    camera_draw: np.ndarray
    dropout_draw: np.ndarray
    encoder_draw: np.ndarray
    ring: np.ndarray
    ring_lost: np.ndarray
    held: np.ndarray


class Record(NamedTuple):
    """``rows (R, block, width)`` step records of the recorded runs; ``slot (B,)`` a run's
    index in ``rows`` (-1: not recorded); ``offsets`` of the step fields by name
    (``record.StepOffsets``)."""

    rows: np.ndarray
    slot: np.ndarray
    offsets: tuple


class Progress(NamedTuple):
    """``k_next (B,)`` the next step; ``status (B,)``; ``outside (B, m)`` the bounds' state;
    ``stop_on_violation (B,)``; ``phi_true (B, p)`` the model's parameters (for V);
    ``figures (B, W)`` at ``figure_offsets`` (by name, ``record.FigureOffsets``);
    ``event_room`` records a step may need."""

    k_next: np.ndarray
    status: np.ndarray
    outside: np.ndarray
    stop_on_violation: np.ndarray
    phi_true: np.ndarray
    figures: np.ndarray
    figure_offsets: tuple
    event_room: int


@njit(inline=True)
def _put(row: np.ndarray, o: int, values: np.ndarray) -> None:
    for i in range(values.shape[0]):
        row[o + i] = values[i]


@njit(inline=True)
def _unstable(data: Any) -> bool:
    for a in (data.qpos, data.qvel, data.qacc):
        for i in range(a.shape[0]):
            v = a[i]
            if not (abs(v) <= MAX_VALUE):
                return True
    return False


@njit(inline=True)
def _measure(sensing: Any, b: int, k: int, k0: int, x_true: np.ndarray, q_true: np.ndarray, x: np.ndarray, q: np.ndarray) -> None:
    """The measured ``x`` and ``q`` at step ``k`` from the true ones (see ``Sensing``)."""
    if not sensing.on[b]:
        for i in range(x.shape[0]):
            x[i] = x_true[i]
        for j in range(q.shape[0]):
            q[j] = q_true[j]
        return
    r = k - k0
    for j in range(q.shape[0]):
        q[j] = q_true[j] + sensing.encoder_noise[b, j] * sensing.encoder_draw[b, r, j]
    d = sensing.latency[b]
    s = sensing.sample[b]
    if k % s == 0:  # a sample is taken; delivered at k + d unless lost
        slot = k % (d + 1)
        for i in range(x.shape[0]):
            sensing.ring[b, slot, i] = x_true[i] + sensing.camera_noise[b, i] * sensing.camera_draw[b, r, i]
        sensing.ring_lost[b, slot] = k > 0 and sensing.dropout_draw[b, r] < sensing.dropout[b]
        if k == 0:  # before the first delivery: the sample of the arm at rest at x(0)
            for i in range(x.shape[0]):
                sensing.held[b, i] = sensing.ring[b, slot, i]
    j = k - d
    if j >= 0 and j % s == 0:
        slot = j % (d + 1)
        if not sensing.ring_lost[b, slot]:
            for i in range(x.shape[0]):
                sensing.held[b, i] = sensing.ring[b, slot, i]
    for i in range(x.shape[0]):
        x[i] = sensing.held[b, i]


class Scratch(NamedTuple):
    """A thread's arrays for one step: the observation, the controller's output, the true
    ``q qdot (n,)`` and ``x (m,)``, the bounds' new state ``outside (m,)``, the joint forces
    ``tau_servo tau_acting (n,)``."""

    obs: Observation
    out: Output
    q_true: np.ndarray
    qdot: np.ndarray
    x_true: np.ndarray
    outside: np.ndarray
    tau_servo: np.ndarray
    tau_acting: np.ndarray


def new_scratch(n: int, m: int, p: int) -> Scratch:
    sizes = {"q": n, "period": 1}
    return Scratch(Observation(*(np.zeros(sizes.get(f, m)) for f in Observation._fields)),
                   Output(np.zeros(n), np.zeros(m), np.zeros(p), np.zeros(n)), np.zeros(n), np.zeros(n), np.zeros(m),
                   np.zeros(m), np.zeros(n), np.zeros(n))


@njit(inline=True)
def _acting_force(model: int, d: int, data: Any, plant: Any, h: float, weight: float, tau_acting: np.ndarray) -> None:
    """Add ``weight (M Δq̇/h + bias − passive)`` of the physics step just taken to ``tau_acting
    (n,)``: ``data.qvel_start`` holds q̇ before the step; ``M``, bias and passive forces are
    still those of its start (``mj_step2`` integrates without recomputing them)."""
    nv = data.qvel.shape[0]
    for v in range(nv):
        data.dqdot[v] = (data.qvel[v] - data.qvel_start[v]) / h
    mul_inertia(model, d, data.force, data.dqdot)
    for j in range(tau_acting.shape[0]):
        v = plant.dof_adr[j]
        tau_acting[j] += weight * (data.force[v] + data.qfrc_bias[v] - data.qfrc_passive[v])


@njit(inline=True)
def _record_row(row: np.ndarray, o: Any, t: float, obs: Any, qdot: np.ndarray, out: Any, v: float, q_true: np.ndarray,
                x_true: np.ndarray) -> None:
    """Write the step into ``row`` at the offsets ``o`` of the step table (the forces 0 until
    the plant's step gives them)."""
    row[o.t] = t
    _put(row, o.q, obs.q)
    _put(row, o.qdot, qdot)
    _put(row, o.x, obs.x)
    _put(row, o.x_d, obs.x_d)
    _put(row, o.xdot_d, obs.xdot_d)
    _put(row, o.e, obs.e)
    _put(row, o.delta, obs.upper)
    _put(row, o.kappa, out.kappa)
    _put(row, o.u, out.u)
    _put(row, o.phi_hat, out.phi_used)
    row[o.lyapunov] = v
    for j in range(qdot.shape[0]):
        row[o.tau_servo + j] = 0.0
        row[o.tau_acting + j] = 0.0
    _put(row, o.q_true, q_true)
    _put(row, o.x_true, x_true)
    _put(row, o.e_true, obs.e_true)


@njit(inline=True)
def _update_figures(fig: np.ndarray, fo: Any, k: int, tail_from: int, obs: Any, out: Any, v: float) -> None:
    """The running figures of the step (``record.FIGURE_FIELDS``) at the offsets ``fo``."""
    m = obs.e.shape[0]
    rows_before = fig[fo.rows]
    fig[fo.rows] = rows_before + 1.0
    near_any = False
    at_pole = False
    for i in range(m):
        e = obs.e_true[i]
        ratio = bound_ratio(e, obs.upper[i], obs.lower[i])
        if abs(e) > fig[fo.max_abs_e + i]:
            fig[fo.max_abs_e + i] = abs(e)
        if ratio > fig[fo.max_ratio + i]:
            fig[fo.max_ratio + i] = ratio
        fig[fo.sumsq_e + i] += e * e
        if ratio >= 1.0 and fig[fo.first_crossing + i] < 0.0:
            fig[fo.first_crossing + i] = k
        fig[fo.final_e + i] = e
        if ratio >= NEAR_BOUND:
            fig[fo.near + i] += 1.0
            near_any = True
        if out.kappa[i] > fig[fo.kappa_peak + i]:
            fig[fo.kappa_peak + i] = out.kappa[i]
        kappa_e = abs(out.kappa[i] * obs.e[i])
        if kappa_e > fig[fo.kappa_e_peak + i]:
            fig[fo.kappa_e_peak + i] = kappa_e
        if bound_ratio(obs.e[i], obs.upper[i], obs.lower[i]) >= 1.0:
            at_pole = True
    if k >= tail_from:
        fig[fo.tail_rows] += 1.0
        for i in range(m):
            fig[fo.sumsq_e_tail + i] += obs.e_true[i] * obs.e_true[i]
    if near_any:
        fig[fo.near_any] += 1.0
    if at_pole:
        fig[fo.at_pole] += 1.0
    norm2 = 0.0
    feedback2 = 0.0
    change2 = 0.0
    for j in range(out.u.shape[0]):
        u = out.u[j]
        if abs(u) > fig[fo.u_peak + j]:
            fig[fo.u_peak + j] = abs(u)
        fig[fo.sumsq_u + j] += u * u
        norm2 += u * u
        fb = u - out.u_feedforward[j]
        feedback2 += fb * fb
        du = u - fig[fo.u_last + j]
        change2 += du * du
        fig[fo.u_last + j] = u
    fig[fo.sumsq_u_norm] += norm2
    fig[fo.sumsq_u_feedback] += feedback2
    if rows_before > 0.0:
        fig[fo.sumsq_du] += change2
    for j in range(out.phi_used.shape[0]):
        fig[fo.phi_final + j] = out.phi_used[j]
    if rows_before > 0.0 and v - fig[fo.v_last] > fig[fo.v_max_rise]:
        fig[fo.v_max_rise] = v - fig[fo.v_last]
    fig[fo.v_last] = v


@njit(inline=True)
def _update_force_figures(fig: np.ndarray, fo: Any, tau_servo: np.ndarray, tau_acting: np.ndarray) -> None:
    """The running figures of the forces of the plant's step."""
    for j in range(tau_servo.shape[0]):
        a = abs(tau_servo[j])
        if a > fig[fo.tau_servo_peak + j]:
            fig[fo.tau_servo_peak + j] = a
        fig[fo.sumsq_tau_servo + j] += tau_servo[j] * tau_servo[j]
        a = abs(tau_acting[j])
        if a > fig[fo.tau_acting_peak + j]:
            fig[fo.tau_acting_peak + j] = a
        fig[fo.sumsq_tau_acting + j] += tau_acting[j] * tau_acting[j]


@njit(inline=True)
def _apply_bound_events(ev: Any, progress: Any, b: int, k: int, obs: Any, outside: np.ndarray) -> bool:
    """Bound events of the step on the true error: crossings first, then re-entries
    (``outside (m,)`` scratch). True when the run stops on it (``on_violation: stop``)."""
    m = obs.e_true.shape[0]
    changed = False
    now_out = False
    for i in range(m):
        e = obs.e_true[i]
        out_i = e >= obs.upper[i] or e <= -obs.lower[i]
        outside[i] = 1.0 if out_i else 0.0
        now_out = now_out or out_i
        if out_i and not progress.outside[b, i]:
            emit(ev, b, BOUND_CROSSED, k, i, abs(e), active_bound(e, obs.upper[i], obs.lower[i]))
            changed = True
    for i in range(m):
        e = obs.e_true[i]
        if progress.outside[b, i] and outside[i] == 0.0:
            emit(ev, b, BOUND_REENTERED, k, i, abs(e), active_bound(e, obs.upper[i], obs.lower[i]))
            changed = True
        progress.outside[b, i] = outside[i] != 0.0
    if changed and now_out and progress.stop_on_violation[b]:
        emit(ev, b, RUN_STOPPED, k, 0, 0.0, 0.0)
        return True
    return False


def run_rows(rows: np.ndarray, k0: int, k1: int, plant: Any, data: Any, path: Any, bounds: Any, sensing: Any, par: Any,
             st: Any, record: Any, progress: Any, work: Any, scratch: Any, ev: Any) -> None:
    """Advance the runs ``rows`` (an ``int64`` array of batch indices) over the block
    ``[k0, k1)`` on one thread (``data``, ``work``, ``scratch``); see the module for one step.

    Call it through ``loop_function()``, which compiles it."""
    obs, out = scratch.obs, scratch.out
    q_true, qdot, x_true, scratch_m = scratch.q_true, scratch.qdot, scratch.x_true, scratch.outside
    tau_servo, tau_acting = scratch.tau_servo, scratch.tau_acting
    for index in range(rows.shape[0]):
        b = rows[index]
        if progress.status[b] != RUNNING:
            continue
        k = progress.k_next[b]
        k_end = min(k1, plant.steps[b])
        if k >= k_end:
            continue
        model = plant.model[b]
        d = data.address
        physics = plant.physics[b]
        period = plant.period[b]
        obs.period[0] = period
        n = plant.qpos_adr.shape[0]
        m = plant.task_axes.shape[0]
        fig = progress.figures[b]
        slot = record.slot[b]
        g = path.of[b]
        tail_from = (3 * plant.steps[b]) // 4
        for i in range(m):  # constant over the run
            steady = steady_bound(bounds.rho0[b, i], bounds.rho_inf[b, i], bounds.decay[b, i])
            obs.steady_upper[i] = steady
            obs.steady_lower[i] = bounds.lower_factor[b, i] * steady
        set_state(model, d, plant.state[b], plant.state_spec)
        while k < k_end:
            if ev.held[b] + progress.event_room > ev.records.shape[1]:
                break  # pause: the engine drains the events and calls again
            t = k * period
            r = k - k0
            # 1. the plant at t
            if physics:
                mj_step1(model, d)
                for j in range(n):
                    q_true[j] = data.qpos[plant.qpos_adr[j]]
                    qdot[j] = data.qvel[plant.dof_adr[j]]
            else:
                for j in range(n):
                    data.qpos[plant.qpos_adr[j]] = plant.q_ideal[b, j]
                    q_true[j] = plant.q_ideal[b, j]
                mj_kinematics(model, d)
            for i in range(m):
                x_true[i] = data.site_xpos[plant.site, plant.task_axes[i]]
            # 2. what the controller measures
            _measure(sensing, b, k, k0, x_true, q_true, obs.x, obs.q)
            # 3. bounds and errors (the steady bounds are the run's, set above)
            for i in range(m):
                up, log_rate = bound_and_rate(t, bounds.rho0[b, i], bounds.rho_inf[b, i], bounds.decay[b, i])
                obs.upper[i] = up
                obs.lower[i] = bounds.lower_factor[b, i] * up
                obs.log_rate[i] = log_rate
                obs.x_d[i] = path.x_d[g, r, i]
                obs.xdot_d[i] = path.xdot_d[g, r, i]
                obs.e[i] = obs.x_d[i] - obs.x[i]
                obs.e_true[i] = obs.x_d[i] - x_true[i]
            # 4. the law (a law that gives no feedforward part leaves it NaN)
            for j in range(n):
                out.u_feedforward[j] = math.nan
            if controller_step(par, st, b, k, t, obs, work, out, ev) != 0:
                progress.status[b] = STOPPED
                break
            bad = -1
            for j in range(n):
                if not math.isfinite(out.u[j]):
                    bad = j
                    break
            if bad >= 0:
                emit(ev, b, NON_FINITE_COMMAND, k, bad, out.u[bad], 0.0)
                progress.status[b] = STOPPED
                break
            if not physics:
                for j in range(n):
                    qdot[j] = out.u[j]
            # 5. record, V, running figures
            v = controller_lyapunov(par, st, b, obs, out, progress.phi_true[b])
            if slot >= 0:
                _record_row(record.rows[slot, r], record.offsets, t, obs, qdot, out, v, q_true, x_true)
            _update_figures(fig, progress.figure_offsets, k, tail_from, obs, out, v)
            # 6. bound events on the true error
            if _apply_bound_events(ev, progress, b, k, obs, scratch_m):
                progress.status[b] = STOPPED
                k += 1  # the step is recorded; u is not applied
                break
            # 7. the plant over the control period
            if physics:
                for j in range(n):
                    data.ctrl[plant.actuator[j]] = plant.ctrl_per_u[b, j] * out.u[j]
                    tau_acting[j] = 0.0
                substeps = plant.substeps[b]
                h = plant.timestep[b]
                for sub in range(substeps):
                    if sub > 0:
                        mj_step1(model, d)
                    for v_ in range(data.qvel.shape[0]):
                        data.qvel_start[v_] = data.qvel[v_]
                    mj_step2(model, d)
                    if sub == 0:
                        for j in range(n):
                            tau_servo[j] = plant.gear[b, j] * data.actuator_force[plant.actuator[j]]
                    _acting_force(model, d, data, plant, h, 1.0 / substeps, tau_acting)
                _update_force_figures(fig, progress.figure_offsets, tau_servo, tau_acting)
                if slot >= 0:
                    row = record.rows[slot, r]
                    _put(row, record.offsets.tau_servo, tau_servo)
                    _put(row, record.offsets.tau_acting, tau_acting)
                if _unstable(data):
                    emit(ev, b, UNSTABLE, k, 0, 0.0, 0.0)
                    progress.status[b] = STOPPED
                    k += 1
                    break
            else:
                for j in range(n):
                    plant.q_ideal[b, j] = plant.q_ideal[b, j] + period * out.u[j]
            k += 1
        progress.k_next[b] = k
        if progress.status[b] == RUNNING and k >= plant.steps[b]:
            progress.status[b] = COMPLETED
        get_state(model, d, plant.state[b], plant.state_spec)


_COMPILED: dict[str, object] = {}


def loop_function() -> Any:
    """``run_rows`` compiled (once per process; loaded from the cache when it can be).

    It is compiled on first use, after the controllers of other packages are registered:
    their steps are compiled into it, so their source files are part of its cache key
    (``compile_cache.compiled_cache_dir``), and an edit of theirs takes effect too."""
    if "run_rows" not in _COMPILED:
        cache_dir = compiled_cache_dir(controller_files())
        _COMPILED["run_rows"] = njit(run_rows, cache_dir=cache_dir)
        _COMPILED["cache_dir"] = cache_dir
    return _COMPILED["run_rows"]


class LoopReady(NamedTuple):
    """How the loop was made ready for a batch's argument types: ``seconds`` it took,
    ``compiled`` True if numba compiled it (False: loaded from the cache, or already in the
    process, or run as Python under ``NUMBA_DISABLE_JIT``)."""

    seconds: float
    compiled: bool


#: Seconds a load from the cache may take before ``ready_loop`` says that it is compiling after all.
LATE_NOTICE = 3.0


#: ``compiling(expected)``: a context manager entered while the loop compiles (``ready_loop``).
Compiling = Callable[[bool], contextlib.AbstractContextManager]


def ready_loop(args: tuple, compiling: Optional[Compiling] = None) -> LoopReady:
    """Compile ``run_rows`` for the types of ``args`` (its arguments), or load it from the
    cache, before the first block, so that the run's own time does not include it.

    ``compiling``: a callable ``compiling(expected)`` returning a context manager, entered
    while the loop is compiled: at once (``expected=True``) when this cache has never held
    the loop for these types (a marker file beside numba's, written after each compilation),
    or after ``LATE_NOTICE`` s of a load that turns out to compile (``expected=False``).

    Of two processes that would compile it at once (two runs on an empty cache, a sweep's or the
    tests' workers), one compiles and the other waits on its ``compile_lock``, inside
    ``compiling(True)``, and then loads it from the cache."""
    function = loop_function()
    compile_for = getattr(function, "compile", None)
    if compile_for is None:  # NUMBA_DISABLE_JIT: the plain Python function
        return LoopReady(0.0, False)
    signature = tuple(numba.typeof(a) for a in args)
    if signature in function.overloads:
        return LoopReady(0.0, False)
    waiting = None if compiling is None else functools.partial(compiling, True)
    with compile_lock(function.stats.cache_path, f"run_rows {signature}", waiting):
        marker = _marker(signature)
        misses = function.stats.cache_misses.get(signature, 0)
        start = time.perf_counter()
        expected = marker is not None and not marker.exists()
        with _notice(compiling, expected):
            compile_for(signature)
        compiled = function.stats.cache_misses.get(signature, 0) > misses
        if compiled and marker is not None:
            with contextlib.suppress(OSError):
                marker.write_text(str(signature))
    return LoopReady(time.perf_counter() - start, compiled)


def compiled_for(args: tuple) -> Callable[..., None]:
    """``run_rows`` as compiled for the types of ``args`` (after ``ready_loop(args)``), to be
    called with arguments of exactly those types: numba's compiled entry point itself, without
    the dispatcher, which works out the types of every argument at every call (for the
    loop's tuples of arrays, about 1 ms a call: 1 µs per control step of a block of 1000).
    Under ``NUMBA_DISABLE_JIT`` the plain Python function."""
    function = loop_function()
    overloads = getattr(function, "overloads", None)
    if overloads is None:
        return function
    return overloads[tuple(numba.typeof(a) for a in args)].entry_point


def _marker(signature: tuple) -> Optional[Path]:
    cache_dir = str(_COMPILED.get("cache_dir") or "")
    if not cache_dir:
        return None
    # numba keys its cache by the source file's path too: a new install path compiles afresh
    digest = hashlib.sha256(f"{__file__}\n{signature}".encode()).hexdigest()[:16]
    return Path(cache_dir) / f"run_rows-{digest}.compiled"


@contextlib.contextmanager
def _notice(compiling: Optional[Compiling], expected: bool) -> Iterator[None]:
    """Enter ``compiling(True)`` now if expected, else ``compiling(False)`` after ``LATE_NOTICE`` s."""
    if compiling is None:
        yield
        return
    if expected:
        with compiling(True):
            yield
        return
    done = threading.Event()
    entered: list[contextlib.AbstractContextManager] = []

    def late() -> None:
        if not done.wait(LATE_NOTICE):
            manager = compiling(False)
            manager.__enter__()
            entered.append(manager)

    watcher = threading.Thread(target=late, name="ppc-mujoco compile notice", daemon=True)
    watcher.start()
    try:
        yield
    finally:
        done.set()
        watcher.join()
        for manager in entered:
            manager.__exit__(None, None, None)
