"""Rerun recordings: the paper's figures at a glance.

Everything is logged in columns (``rr.send_columns``) on the ``time`` timeline
(simulation time, integer nanoseconds so that stamps match the MCAP's), in blocks while
the run goes on; unchanging data is static. ``blueprint()`` lays out the views:

* the 3D arm (its MuJoCo geoms, moving) with the desired and travelled paths;
* Figs. 1-2: each error component with its ±Δ bound lines;
* Fig. 3: the x-y path against the desired one (top view);
* Fig. 4: φ̂ against the true lengths; Fig. 5: u; the servo force τ; and κ, V, the events.

The arm's pose is recomputed from the logged ``q_true`` with ``mj_kinematics``, so an ``.rrd``
rebuilt from an MCAP recording is the same as the one written during the run.
"""

from __future__ import annotations

import os
from pathlib import Path

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ..engines import Event, RunContext, RunResult, StepLog
from .mcap import time_ns

__all__ = ["RerunSink", "blueprint", "APP_ID", "TIMELINE"]

APP_ID = "ppc_mujoco"
TIMELINE = "time"

WORLD = "/world"
ARM = "/world/arm"
DESIRED_PATH = "/world/desired_path"
TRAVELLED_PATH = "/world/travelled_path"
END_EFFECTOR = "/world/end_effector"
TARGET = "/world/target"
ERROR = "/error"  # /error/e1, /error/e1/bounds, ...
PHI_HAT = "/phi_hat/estimate"
PHI_TRUE = "/phi_hat/true"
COMMAND = "/u"
TAU = "/tau"
KAPPA = "/kappa"
LYAPUNOV = "/lyapunov"
EVENTS = "/events"

RED = (220, 40, 40)
BLUE = (40, 110, 220)
ORANGE = (240, 150, 30)
GREEN = (40, 170, 90)
GREY = (120, 120, 120)
SERIES = [BLUE, ORANGE, GREEN, (150, 80, 200), (200, 60, 140)]


def error_path(i: int) -> str:
    return f"{ERROR}/e{i + 1}"


def blueprint(n_task: int) -> rrb.Blueprint:
    """The saved layout: arm and x-y path on the left, the paper's plots to the right."""
    top = rrb.EyeControls3D(position=(0.45, 0.45, 0.45), look_target=(0.45, 0.45, 0.0), eye_up=(0.0, 1.0, 0.0))
    arm = rrb.Spatial3DView(
        origin=WORLD, name="Arm, desired and travelled paths (3D)",
        eye_controls=rrb.EyeControls3D(position=(0.3, -0.55, 0.75), look_target=(0.35, 0.3, 0.0), eye_up=(0.0, 0.0, 1.0)),
    )
    xy = rrb.Spatial3DView(
        origin=WORLD, name="Fig. 3: x-y path, desired (red) vs travelled (blue), top view",
        contents=[DESIRED_PATH, TRAVELLED_PATH, END_EFFECTOR, TARGET], eye_controls=top,
    )
    errors = [
        rrb.TimeSeriesView(origin=error_path(i), name=f"Figs. 1-2: e{i + 1} [m] (blue) within ±Δ{i + 1} (red)",
                           plot_legend=rrb.PlotLegend(visible=False))
        for i in range(n_task)
    ]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(arm, xy, row_shares=[3, 2]),
            rrb.Vertical(*errors, rrb.TimeSeriesView(origin=PHI_HAT.rsplit("/", 1)[0], name="Fig. 4: φ̂ [m] vs true lengths (grey)",
                                                   plot_legend=rrb.PlotLegend(corner=rrb.Corner2D.RightBottom))),
            rrb.Vertical(
                rrb.TimeSeriesView(origin=COMMAND, name="Fig. 5: u [rad/s]"),
                rrb.TimeSeriesView(origin=TAU, name="Servo force tau [N m]"),
                rrb.TimeSeriesView(origin=KAPPA, name="Barrier gain kappa [1/s]"),
                rrb.TimeSeriesView(origin=LYAPUNOV, name="V (eq. 14)"),
                rrb.TextLogView(origin=EVENTS, name="Events"),
                row_shares=[3, 3, 3, 3, 1],
            ),
            column_shares=[4, 3, 3],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed"),
    )


def _xyzw(wxyz: np.ndarray) -> np.ndarray:
    return np.asarray(wxyz)[..., [1, 2, 3, 0]]


def _quat_rotate(wxyz: np.ndarray, v: np.ndarray) -> np.ndarray:
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, np.asarray(v, float), np.asarray(wxyz, float))
    return out


class RerunSink:
    """Writes a run to an ``.rrd`` file with its blueprint, block by block; under
    ``path + '.partial'`` until the run ends, then renamed."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.tmp = self.path.with_name(self.path.name + ".partial")

    # -- set-up ---------------------------------------------------------------
    def begin(self, ctx: RunContext) -> None:
        s = ctx.scenario
        self.ctx = ctx
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.rec = rr.RecordingStream(APP_ID, recording_id=f"{s.name}-{s.digest[:16]}-{s.engine}", send_properties=False)
        self.rec.save(self.tmp, default_blueprint=blueprint(len(s.task_axes)))
        self.rec.send_recording_name(f"{s.name} ({s.engine})")
        model = ctx.arm.model
        self.model = model
        self.data = mujoco.MjData(model)
        self.bodies = [b for b in range(1, model.nbody) if np.any(model.geom_bodyid == b)]
        self._log_static_geometry()
        self._log_static_series()
        self._xyz_tail = []  # travelled path, accumulated per block

    def _body_path(self, b: int) -> str:
        name = mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}"
        return f"{ARM}/{name}"

    def _log_static_geometry(self) -> None:
        model, rec = self.model, self.rec
        rec.log(WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for g in range(model.ngeom):
            b = int(model.geom_bodyid[g])
            gname = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}"
            parent = f"{WORLD}/static" if b == 0 else self._body_path(b)
            path = f"{parent}/{gname}"
            size = model.geom_size[g]
            pos, quat = model.geom_pos[g], model.geom_quat[g]
            color = tuple(int(255 * c) for c in model.geom_rgba[g][:3])
            gtype = int(model.geom_type[g])
            if gtype == int(mujoco.mjtGeom.mjGEOM_CAPSULE):
                half = float(size[1])
                start = pos + _quat_rotate(quat, [0.0, 0.0, -half])
                arch = rr.Capsules3D(lengths=[2 * half], radii=[float(size[0])], translations=[start],
                                     quaternions=[_xyzw(quat)], colors=[color], fill_mode="solid")
            elif gtype == int(mujoco.mjtGeom.mjGEOM_CYLINDER):
                arch = rr.Cylinders3D(lengths=[2 * float(size[1])], radii=[float(size[0])], centers=[pos],
                                      quaternions=[_xyzw(quat)], colors=[color], fill_mode="solid")
            elif gtype == int(mujoco.mjtGeom.mjGEOM_SPHERE):
                arch = rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], centers=[pos], colors=[color], fill_mode="solid")
            elif gtype in (int(mujoco.mjtGeom.mjGEOM_BOX), int(mujoco.mjtGeom.mjGEOM_ELLIPSOID)):
                cls = rr.Boxes3D if gtype == int(mujoco.mjtGeom.mjGEOM_BOX) else rr.Ellipsoids3D
                arch = cls(half_sizes=[size], centers=[pos], quaternions=[_xyzw(quat)], colors=[color], fill_mode="solid")
            else:
                continue  # planes, meshes, height fields: not drawn
            rec.log(path, arch, static=True)

    def _log_static_series(self) -> None:
        ctx, rec = self.ctx, self.rec
        s = ctx.scenario
        span = np.array([0.0, ctx.t[-1] if len(ctx.t) else s.duration])
        idx = [rr.TimeColumn(TIMELINE, duration=time_ns(span).astype("timedelta64[ns]"))]
        bounds = s.performance
        # A constant bound is two points per line; a time-varying one is logged per step (write).
        self._bounds_per_step = bounds.time_varying
        for i, d in enumerate(s.delta):
            rec.log(error_path(i), rr.SeriesLines(colors=[BLUE], names=[f"e{i + 1}"], widths=[1.5]), static=True)
            rec.log(f"{error_path(i)}/bounds", rr.SeriesLines(colors=[RED, RED], names=[f"+Δ{i + 1}", f"−Δ{i + 1}"], widths=[1.0, 1.0]), static=True)
            if not self._bounds_per_step:
                low = d * bounds.lower[i]
                rec.send_columns(f"{error_path(i)}/bounds", indexes=idx, columns=rr.Scalars.columns(scalars=np.array([[d, -low], [d, -low]])))
        p = len(ctx.phi_true)
        if p:
            names = ctx.param_names
            rec.log(PHI_HAT, rr.SeriesLines(colors=SERIES[:p], names=[f"{n} estimate" for n in names]), static=True)
            rec.log(PHI_TRUE, rr.SeriesLines(colors=[GREY] * p, names=[f"{n} true" for n in names], widths=[1.0] * p), static=True)
            rec.send_columns(PHI_TRUE, indexes=idx, columns=rr.Scalars.columns(scalars=np.tile(ctx.phi_true, (2, 1))))
        n, m = len(s.joints), len(s.task_axes)
        rec.log(COMMAND, rr.SeriesLines(colors=SERIES[:n], names=[f"u{j + 1}" for j in range(n)]), static=True)
        rec.log(TAU, rr.SeriesLines(colors=SERIES[:n], names=[f"τ{j + 1}" for j in range(n)]), static=True)
        rec.log(KAPPA, rr.SeriesLines(colors=SERIES[:m], names=[f"κ{j + 1}" for j in range(m)]), static=True)
        rec.log(LYAPUNOV, rr.SeriesLines(colors=[GREEN], names=["V"]), static=True)
        # The desired path is known before the run.
        xyz = self._full_position(self.ctx.x_d)
        rec.log(DESIRED_PATH, rr.LineStrips3D([xyz], colors=[RED], radii=[0.0015]), static=True)

    def _full_position(self, x_task: np.ndarray) -> np.ndarray:
        """Task coordinates ``(N, m)`` to 3D points at the site's other coordinates at q0."""
        data = self.data
        data.qpos[self.ctx.arm.qpos_adr] = self.ctx.scenario.q0
        mujoco.mj_kinematics(self.model, data)
        base = data.site_xpos[self.ctx.arm.site_id].copy()
        out = np.tile(base, (len(x_task), 1))
        out[:, self.ctx.arm.task_axes] = x_task
        return out

    # -- per block ----------------------------------------------------------------
    def write(self, log: StepLog, start: int, stop: int) -> None:
        rec = self.rec
        nrow = stop - start
        idx = [rr.TimeColumn(TIMELINE, duration=time_ns(log.t[start:stop]).astype("timedelta64[ns]"))]
        # Poses from the logged true q (q is what the controller measured): one
        # mujoco.batch call for the block, a row per step.
        pos, quat, site = self._poses(log.q_true[start:stop])
        for j, b in enumerate(self.bodies):
            rec.send_columns(self._body_path(b), indexes=idx,
                             columns=rr.Transform3D.columns(translation=pos[:, j], quaternion=_xyzw(quat[:, j])))
        rec.send_columns(END_EFFECTOR, indexes=idx, columns=rr.Points3D.columns(positions=site, radii=np.full(nrow, 0.008), colors=np.tile(BLUE, (nrow, 1))))
        target = self._full_position(log.x_d[start:stop])
        rec.send_columns(TARGET, indexes=idx, columns=rr.Points3D.columns(positions=target, radii=np.full(nrow, 0.006), colors=np.tile(RED, (nrow, 1))))
        self._xyz_tail.append(site)
        e = log.e[start:stop]
        for i in range(e.shape[1]):
            rec.send_columns(error_path(i), indexes=idx, columns=rr.Scalars.columns(scalars=e[:, i]))
            if self._bounds_per_step:
                upper = log.delta[start:stop, i]
                lower = upper * self.ctx.scenario.performance.lower[i]
                rec.send_columns(f"{error_path(i)}/bounds", indexes=idx,
                                 columns=rr.Scalars.columns(scalars=np.stack([upper, -lower], axis=1)))
        if log.phi_hat.shape[1]:
            rec.send_columns(PHI_HAT, indexes=idx, columns=rr.Scalars.columns(scalars=log.phi_hat[start:stop]))
        rec.send_columns(COMMAND, indexes=idx, columns=rr.Scalars.columns(scalars=log.u[start:stop]))
        tau = log.tau[start:stop]
        if self.ctx.scenario.engine == "mujoco":  # the kinematic engine has no servo force
            rec.send_columns(TAU, indexes=idx, columns=rr.Scalars.columns(scalars=tau))
        rec.send_columns(KAPPA, indexes=idx, columns=rr.Scalars.columns(scalars=log.kappa[start:stop]))
        rec.send_columns(LYAPUNOV, indexes=idx, columns=rr.Scalars.columns(scalars=log.lyapunov[start:stop]))

    def _poses(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Body positions ``(R, nb, 3)``, quaternions ``(R, nb, 4)`` and the site ``(R, 3)``
        at each row of ``q`` ``(R, n)``, as ``mj_kinematics`` gives them."""
        from mujoco.batch import Batch

        rows = len(q)
        if getattr(self, "_kin", None) is None or self._kin.nsim < rows:
            self._kin = Batch(self.model, max(rows, 1), nthread=1)
            for name in ("xpos", "xquat", "site_xpos"):  # outputs are filled from the next call on
                self._kin.bind(name)
        b, arm = self._kin, self.ctx.arm
        qpos = b.bind("qpos")
        qpos[:rows] = self.model.qpos0
        qpos[:rows, arm.qpos_adr] = q
        ids = None if rows == b.nsim else np.arange(rows)
        b.forward(ids, stage=int(mujoco.mjtStage.mjSTAGE_POS))
        body = self.bodies
        return (b.bind("xpos")[:rows][:, body].copy(), b.bind("xquat")[:rows][:, body].copy(),
                b.bind("site_xpos")[:rows, arm.site_id].copy())

    def event(self, ev: Event) -> None:
        level = rr.TextLogLevel.WARN if ev.kind in ("bound_crossed", "run_stopped", "singular_jacobian", "non_finite") else rr.TextLogLevel.INFO
        self.rec.set_time(TIMELINE, duration=np.timedelta64(int(time_ns(ev.t)), "ns"))
        self.rec.log(EVENTS, rr.TextLog(f"[{ev.kind}] {ev.message}", level=level))

    def end(self, result: RunResult) -> None:
        if self._xyz_tail:
            xyz = np.concatenate(self._xyz_tail)
            self.rec.log(TRAVELLED_PATH, rr.LineStrips3D([xyz], colors=[BLUE], radii=[0.0015]), static=True)
        self.rec.flush()
        self.rec.disconnect()
        os.replace(self.tmp, self.path)
