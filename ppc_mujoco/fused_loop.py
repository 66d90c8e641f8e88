"""The engines' loop for a controller with a fused law (``ppc_mujoco.fused``): the same
stepping order, events and log as the general loop in ``engines.simulate``, with the
controller maths, the reads from MuJoCo and the log rows in plain Python floats, so that
a control step costs a few microseconds on top of MuJoCo's own.

Semantics kept from the general loop, step by step: ``mj_step1`` → read ``q``, ``q̇``,
site ``x`` → law → (fault: ``|det Ĵ| <= min_det`` or non-finite ``u``: event, stop before
the row) → row → bound events (``on_violation: stop`` stops after the row) →
``data.ctrl`` → ``mj_step2`` and ``substeps − 1`` ``mj_step`` → unstable physics check.
Rows are kept in a flat list and copied into the ``StepLog`` columns every ``block``
steps (and on any exit, an interrupt included).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from .fused import SCALAR, TwoLinkLaw, step as fused_step

__all__ = ["run_fused", "ROW_WIDTH"]

#: Values per buffered row: t q1 q2 qd1 qd2 x1 x2 xd1 xd2 vd1 vd2 e1 e2 k1 k2 u1 u2 p1 p2 V tau1 tau2.
ROW_WIDTH = 22


def _commit(buf: list, log, delta: np.ndarray) -> None:
    """Copy buffered rows into the log's columns and empty the buffer."""
    if not buf:
        return
    if len(buf) % ROW_WIDTH == ROW_WIDTH - 2:
        # Interrupted after the row was buffered but before the servo force was known
        # (a signal inside mj_step2): that step's force is 0, as in the general loop.
        buf.extend((0.0, 0.0))
    a = np.array(buf, dtype=float).reshape(-1, ROW_WIDTH)
    k0, k1 = log.count, log.count + len(a)
    log.t[k0:k1] = a[:, 0]
    log.q[k0:k1] = a[:, 1:3]
    log.qdot[k0:k1] = a[:, 3:5]
    log.x[k0:k1] = a[:, 5:7]
    log.x_d[k0:k1] = a[:, 7:9]
    log.xdot_d[k0:k1] = a[:, 9:11]
    log.e[k0:k1] = a[:, 11:13]
    log.delta[k0:k1] = delta
    log.kappa[k0:k1] = a[:, 13:15]
    log.u[k0:k1] = a[:, 15:17]
    log.phi_hat[k0:k1] = a[:, 17:19]
    log.lyapunov[k0:k1] = a[:, 19]
    log.tau[k0:k1] = a[:, 20:22]
    # The fused loop runs only without a sensing model: the controller saw the truth.
    log.q_true[k0:k1] = a[:, 1:3]
    log.x_true[k0:k1] = a[:, 5:7]
    log.e_true[k0:k1] = a[:, 11:13]
    log.count = k1
    buf.clear()


def run_fused(ctx, data: mujoco.MjData, log, law: TwoLinkLaw, emit, flush, block: int) -> tuple[str, str]:
    """Run every control step of ``ctx`` on ``data`` with ``law``; return ``(status, message)``.

    ``emit(Event)`` records an event, ``flush(count)`` hands rows to the sinks. The
    controller object ends in the state the loop reached (``set_state``).
    """
    from .engines import Event, bound_events, stop_message  # engines imports this module lazily

    scenario, arm = ctx.scenario, ctx.arm
    model = arm.model
    physics = scenario.engine == "mujoco"
    extra = scenario.substeps - 1
    T = scenario.control_period
    d1, d2 = (float(v) for v in scenario.delta)
    delta = scenario.delta
    a0, a1 = (int(i) for i in arm.qpos_adr)
    v0, v1 = (int(i) for i in arm.dof_adr)
    c0, c1 = (int(i) for i in arm.actuator_ids)
    force = data.actuator_force
    ax0, ax1 = (int(i) for i in arm.task_axes)
    qpos, qvel, ctrl = data.qpos, data.qvel, data.ctrl
    site = data.site_xpos[arm.site_id]
    badqacc = data.warning[mujoco.mjtWarning.mjWARN_BADQACC]
    step1, step2, mstep, kinematics = mujoco.mj_step1, mujoco.mj_step2, mujoco.mj_step, mujoco.mj_kinematics
    ts = ctx.t.tolist()
    XD1, XD2 = ctx.x_d[:, 0].tolist(), ctx.x_d[:, 1].tolist()
    VD1, VD2 = ctx.xdot_d[:, 0].tolist(), ctx.xdot_d[:, 1].tolist()
    t1, t2 = (float(v) for v in ctx.phi_true) if len(ctx.phi_true) == 2 else (None, None)
    p1, p2 = (float(v) for v in ctx.controller.phi_hat0)
    u_p1, u_p2, kap1, kap2 = p1, p2, 0.0, 0.0
    q1i, q2i = (float(v) for v in scenario.q0)
    min_det = law.min_det
    isfinite = math.isfinite
    stop_on_violation = scenario.on_violation == "stop"
    out1 = out2 = False
    status, message = "completed", f"ran {len(ts)} steps"
    buf: list[float] = []
    extend = buf.extend
    done = 0  # rows committed or buffered
    try:
        for k in range(len(ts)):
            t = ts[k]
            if physics:
                step1(model, data)
                qq = qpos.tolist()
                q1, q2 = qq[a0], qq[a1]
                vv = qvel.tolist()
            else:
                qpos[a0] = q1i
                qpos[a1] = q2i
                kinematics(model, data)
                q1, q2 = q1i, q2i
            xs = site.tolist()
            x1, x2 = xs[ax0], xs[ax1]
            xd1, xd2, vd1, vd2 = XD1[k], XD2[k], VD1[k], VD2[k]
            u1, u2, k1, k2, n1, n2, det, v = fused_step(SCALAR, law, q1, q2, x1, x2, xd1, xd2, vd1, vd2, p1, p2, t1, t2)
            if not abs(det) > min_det:
                message = f"estimated Jacobian singular at t = {t:.4f} s: |det Ĵ| = {abs(det):.3g} <= min_det {min_det:g}"
                emit(Event(t, "singular_jacobian", message))
                status = "stopped"
                break
            if not (isfinite(u1) and isfinite(u2)):
                emit(Event(t, "non_finite", f"non-finite command u = {[u1, u2]} at t = {t:.4f} s"))
                status, message = "stopped", f"non-finite command at t = {t:.4f} s"
                break
            e1, e2 = xd1 - x1, xd2 - x2
            if physics:
                extend((t, q1, q2, vv[v0], vv[v1], x1, x2, xd1, xd2, vd1, vd2, e1, e2, k1, k2, u1, u2, p1, p2,
                        math.nan if v is None else v))
            else:
                extend((t, q1, q2, u1, u2, x1, x2, xd1, xd2, vd1, vd2, e1, e2, k1, k2, u1, u2, p1, p2,
                        math.nan if v is None else v))
            done = k + 1
            u_p1, u_p2, kap1, kap2 = p1, p2, k1, k2
            p1, p2 = n1, n2

            o1, o2 = abs(e1) >= d1, abs(e2) >= d2
            if o1 != out1 or o2 != out2:
                for ev in bound_events(t, (e1, e2), (d1, d2), (o1, o2), (out1, out2)):
                    emit(ev)
                out1, out2 = o1, o2
                if (o1 or o2) and stop_on_violation:
                    extend((0.0, 0.0))  # u was not applied: no servo force
                    status, message = "stopped", stop_message(t)
                    emit(Event(t, "run_stopped", message))
                    break

            if physics:
                ctrl[c0] = u1
                ctrl[c1] = u2
                step2(model, data)
                extend((float(force[c0]), float(force[c1])))
                for _ in range(extra):
                    mstep(model, data)
                if badqacc.number:
                    status, message = "stopped", f"MuJoCo reported unstable physics after t = {t:.4f} s"
                    emit(Event(t, "non_finite", message))
                    break
            else:
                extend((0.0, 0.0))
                q1i = q1i + T * u1
                q2i = q2i + T * u2
            if done - log.count >= block:
                _commit(buf, log, delta)
                flush(log.count)
    finally:
        _commit(buf, log, delta)
        ctx.controller.set_state(np.array([p1, p2]), np.array([u_p1, u_p2]), np.array([kap1, kap2]))
    return status, message
