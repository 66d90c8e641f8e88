"""Many runs stepped together: ``mujoco.batch.Batch`` for the physics, the fused law of
``ppc_mujoco.fused`` over a batch axis for the controller (the same function a single
run calls on floats), per-run figures accumulated as it goes.

Each control step, for the runs still going (``B`` of them in flight):
read ``q``, site ``x`` (current, as after ``mj_step1``) → law on ``(B,)`` arrays → faults
(``|det Ĵ| <= min_det``, non-finite ``u``: the run stops before the step is counted) →
figures → bound crossings (``on_violation: stop`` stops after the step) → ``ctrl`` →
``Batch.step(nstep=substeps, stage=mjSTAGE_VEL)`` → unstable physics stops the run.
MuJoCo's batch is bit-identical to one ``MjData`` per run, and the law is the same code
on floats and arrays, so each run reproduces ``engines.simulate`` of its scenario bit for
bit. Memory is that of the runs in flight (no per-step log is kept), plus the desired
path: ``(steps, m)`` when every run shares it, ``(B, steps, m)`` when they differ.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import mujoco
import numpy as np
from mujoco.batch import Batch

from .engines import prepare
from .model import load_arm
from .fused import ARRAY, TwoLinkLaw, step as fused_step
from .scenario import Scenario

__all__ = ["RunFigures", "run_batch", "group_key", "figures_from_result"]

_STAGE_VEL = int(mujoco.mjtStage.mjSTAGE_VEL)
_BADQACC = int(mujoco.mjtWarning.mjWARN_BADQACC)


@dataclass
class RunFigures:
    """What a sweep keeps of one run (the row of its table).

    Attributes:
      status: ``completed`` or ``stopped``; ``reason`` says why a run stopped.
      steps: control steps counted (rows a single run would log).
      max_abs_e, rms_e: ``(m,)`` [m]; first_crossing: ``(m,)`` [s], NaN if never.
      phi_final: ``(p,)`` the estimate in use at the last step [m]; phi_true ``(p,)``.
      peak_u: ``(n,)`` largest ``|u_j|`` [rad/s].
    """

    status: str
    reason: str
    steps: int
    delta: np.ndarray
    max_abs_e: np.ndarray
    rms_e: np.ndarray
    first_crossing: np.ndarray
    phi_final: np.ndarray
    phi_true: np.ndarray
    peak_u: np.ndarray


def figures_from_result(result) -> RunFigures:
    """The same figures from a single run's log (``engines.RunResult``), computed in the
    same order of operations as the batch (running max, sequential sum of squares)."""
    log = result.log
    e, u = log.column("e"), log.column("u")
    delta = result.scenario.delta
    n = log.count
    hits = np.abs(e) >= delta
    first = np.array([log.t[np.flatnonzero(hits[:, i])[0]] if hits[:, i].any() else np.nan for i in range(e.shape[1])])
    sumsq = np.cumsum(e * e, axis=0)[-1] if n else np.zeros(len(delta))
    reason = "" if result.status == "completed" else (result.events[-1].kind if result.events else result.status)
    return RunFigures(
        status=result.status, reason=reason, steps=n, delta=delta,
        max_abs_e=np.abs(e).max(axis=0) if n else np.zeros(len(delta)),
        rms_e=np.sqrt(sumsq / n) if n else np.zeros(len(delta)),
        first_crossing=first,
        phi_final=log.column("phi_hat")[-1] if n else result.context.controller.phi_hat0,
        phi_true=result.context.phi_true,
        peak_u=np.abs(u).max(axis=0) if n else np.zeros(u.shape[1]),
    )


def group_key(s: Scenario) -> tuple:
    """Runs with equal keys can share one ``Batch`` (model structure, timing, law form)."""
    p = s.controller_params
    return (
        str(s.model_path), s.joints, s.actuators, s.site, s.task_axes, s.timestep, s.control_period,
        s.n_steps, s.engine, s.controller_name, getattr(p, "kinematics", None),
        getattr(p, "phi_bounds", None) is not None,
        s.physics.model_copy(update={"kv": None}).model_dump_json(),  # kv may differ within a batch
        s.sensing is None,
    )


def _stack_law(laws: Sequence[TwoLinkLaw]) -> TwoLinkLaw:
    first = laws[0]
    kw = {"barrier": first.barrier}
    for name in ("k1", "k2", "d1", "d2", "g1", "g2", "kappa_max", "period", "min_det", "lo1", "lo2", "hi1", "hi2"):
        vals = [getattr(l, name) for l in laws]
        kw[name] = None if vals[0] is None else np.array(vals, dtype=float)
    return TwoLinkLaw(**kw)


def run_batch(
    scenarios: Sequence[Scenario],
    *,
    threads: int = 0,
    progress: Optional[Callable[[int], None]] = None,
    every: int = 200,
) -> list[RunFigures]:
    """Run ``scenarios`` (equal ``group_key``, ``mujoco`` engine, a fused law) together.

    ``progress(control_steps)`` is called every ``every`` control steps with the steps
    advanced since the last call (control steps × runs in flight).
    """
    B = len(scenarios)
    s0 = scenarios[0]
    if any(group_key(s) != group_key(s0) for s in scenarios):
        raise ValueError("run_batch needs scenarios that share model, timing and law (group_key)")
    if s0.engine != "mujoco":
        raise ValueError(f"a batch steps the mujoco engine, not {s0.engine!r}")
    laws, q0, phi0, kv_gain, kv_bias, on_stop = [], [], [], [], [], []
    shared_path = all(s.trajectory == s0.trajectory for s in scenarios)
    xd_runs, vd_runs = [], []
    ctx0 = None
    for s in scenarios:
        # one compiled arm for all (same model, joints, site: group_key); checks the start
        if ctx0 is None:
            ctx = prepare(s)
        else:
            ctx = prepare(s, arm=ctx0.arm, desired=(ctx0.x_d, ctx0.xdot_d) if shared_path else None)
        law = ctx.controller.fused_law()
        if law is None:
            raise ValueError(f"controller {s.controller_name!r} on these kinematics has no fused law to batch")
        laws.append(law)
        q0.append(s.q0)
        phi0.append(ctx.controller.phi_hat0)
        if ctx0 is None:
            ctx0 = ctx
            act = ctx.arm.actuator_ids
            base = (load_arm(dataclasses.replace(s, physics=s.physics.model_copy(update={"kv": None}))).model
                    if s.kv is not None else ctx.arm.model)
            gain0, bias0 = base.actuator_gainprm[act, 0].copy(), base.actuator_biasprm[act, 2].copy()
        # as load_arm sets them for a run of its own
        kv_gain.append(np.asarray(s.kv, float) if s.kv is not None else gain0)
        kv_bias.append(-np.asarray(s.kv, float) if s.kv is not None else bias0)
        on_stop.append(s.on_violation == "stop")
        if ctx is not ctx0 and not shared_path:
            xd_runs.append(ctx.x_d)
            vd_runs.append(ctx.xdot_d)
    arm = ctx0.arm
    model = arm.model
    law = _stack_law(laws)
    n_steps = len(ctx0.t)
    ts = ctx0.t
    if shared_path:
        XD, VD = ctx0.x_d, ctx0.xdot_d  # (N, 2)
    else:
        XD = np.stack([ctx0.x_d] + xd_runs, axis=1)  # (N, B, 2)
        VD = np.stack([ctx0.xdot_d] + vd_runs, axis=1)
        del xd_runs, vd_runs

    batch = Batch(model, B, nthread=threads)
    act = arm.actuator_ids
    kv_gain, kv_bias = np.array(kv_gain), np.array(kv_bias)
    if not (np.all(kv_gain == model.actuator_gainprm[act, 0]) and np.all(kv_bias == model.actuator_biasprm[act, 2])):
        gain = batch.expand("actuator_gainprm")
        bias = batch.expand("actuator_biasprm")
        gain[:, act, 0] = kv_gain
        bias[:, act, 2] = kv_bias
    qpos, ctrl = batch.bind("qpos"), batch.bind("ctrl")
    site_xpos = batch.bind("site_xpos")
    warning = batch.warning
    a0, a1 = (int(i) for i in arm.qpos_adr)
    c0, c1 = (int(i) for i in arm.actuator_ids)
    site = int(arm.site_id)
    ax0, ax1 = (int(i) for i in arm.task_axes)
    q0 = np.array(q0)
    qpos[:, a0] = q0[:, 0]
    qpos[:, a1] = q0[:, 1]
    batch.forward(stage=_STAGE_VEL)
    substeps = s0.substeps

    d = np.stack([law.d1, law.d2], axis=1)  # (B, 2)
    on_stop = np.array(on_stop)
    phi0 = np.array(phi0)
    p1, p2 = phi0[:, 0].copy(), phi0[:, 1].copy()
    last_p = phi0.copy()
    active = np.ones(B, bool)
    steps = np.zeros(B, np.int64)
    max_e = np.zeros((B, 2))
    sumsq = np.zeros((B, 2))
    peak_u = np.zeros((B, 2))
    first = np.full((B, 2), np.nan)
    status = np.array(["completed"] * B, dtype=object)
    reason = np.array([""] * B, dtype=object)
    ids = None
    reported = 0
    with np.errstate(all="ignore"):
        for k in range(n_steps):
            q1, q2 = qpos[:, a0], qpos[:, a1]
            x1, x2 = site_xpos[:, site, ax0], site_xpos[:, site, ax1]
            if shared_path:
                xd1, xd2 = XD[k, 0], XD[k, 1]
                vd1, vd2 = VD[k, 0], VD[k, 1]
            else:
                xd1, xd2 = XD[k, :, 0], XD[k, :, 1]
                vd1, vd2 = VD[k, :, 0], VD[k, :, 1]
            u1, u2, _, _, n1, n2, det, _ = fused_step(ARRAY, law, q1, q2, x1, x2, xd1, xd2, vd1, vd2, p1, p2)
            singular = ~(np.abs(det) > law.min_det)
            bad_u = ~(np.isfinite(u1) & np.isfinite(u2))
            fault = active & (singular | bad_u)
            if fault.any():
                status[fault] = "stopped"
                reason[fault & singular] = "singular_jacobian"
                reason[fault & ~singular] = "non_finite"
            live = active & ~fault
            e = np.stack([xd1 - x1, xd2 - x2], axis=1)  # (B, 2)
            u = np.stack([u1, u2], axis=1)
            lv = live[:, None]
            abs_e = np.abs(e)
            steps += live
            np.copyto(max_e, np.maximum(max_e, abs_e), where=lv)
            np.copyto(sumsq, sumsq + e * e, where=lv)
            np.copyto(peak_u, np.maximum(peak_u, np.abs(u)), where=lv)
            last_p[live, 0] = p1[live]
            last_p[live, 1] = p2[live]
            out = abs_e >= d
            np.copyto(first, ts[k], where=lv & out & np.isnan(first))
            stop = live & on_stop & out.any(axis=1)
            if stop.any():
                status[stop] = "stopped"
                reason[stop] = "run_stopped"
            p1 = np.where(live, n1, p1)
            p2 = np.where(live, n2, p2)
            now = live & ~stop
            if not now.any():
                active = now
                break
            ctrl[:, c0] = np.where(now, u1, 0.0)
            ctrl[:, c1] = np.where(now, u2, 0.0)
            if not np.array_equal(now, active) or ids is None and not now.all():
                ids = None if now.all() else np.flatnonzero(now)
            active = now
            batch.step(ids, nstep=substeps, stage=_STAGE_VEL)
            unstable = active & (warning[:, _BADQACC, 1] > 0)
            if unstable.any():
                status[unstable] = "stopped"
                reason[unstable] = "non_finite"
                active = active & ~unstable
                ids = np.flatnonzero(active)
                if not active.any():
                    break
            if progress is not None and (k + 1) % every == 0:
                progress((k + 1 - reported) * B)
                reported = k + 1
    if progress is not None:
        progress((n_steps - reported) * B)

    out = []
    for i in range(B):
        n = int(steps[i])
        out.append(RunFigures(
            status=str(status[i]), reason=str(reason[i]), steps=n, delta=d[i].copy(),
            max_abs_e=max_e[i].copy(), rms_e=np.sqrt(sumsq[i] / n) if n else np.zeros(2),
            first_crossing=first[i].copy(), phi_final=last_p[i].copy(), phi_true=ctx0.phi_true.copy(),
            peak_u=peak_u[i].copy(),
        ))
    return out
