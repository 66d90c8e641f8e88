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

What the sink holds is bounded whatever the duration: the steps of one send
(``rows_per_send``; each send is flushed before the next, so Rerun's encoder never builds a
backlog), and the two paths drawn as line strips of at most ``PATH_POINTS`` points each (the
desired path sampled evenly over the run; the travelled one thinned by halves as it grows).
Rerun's file writer keeps an entry per chunk for the file's footer (one chunk per entity per
send: about 13 per 10,000 recorded steps), which grows with what is recorded
(``benchmarks/memory.py``).
"""

from __future__ import annotations

import contextlib
import os
import threading
from pathlib import Path
from typing import Optional

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ..run.poses import PoseSampler
from ..run.prepare import RunSetup
from ..run.results import Event, RunResult
from .files import commit, remove, temporary_path, write_error, writing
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

#: Points at most in the desired and in the travelled path's line strip (the paper run has
#: 20,000 steps and 2,000 poses: both drawn in full).
PATH_POINTS = 20_000


def error_path(i: int) -> str:
    return f"{ERROR}/e{i + 1}"


def blueprint(n_task: int, lyapunov_title: str = "V (eq. 14)") -> rrb.Blueprint:
    """The saved layout: arm and x-y path on the left, the paper's plots to the right;
    ``lyapunov_title`` names the controller's own V (``Controller.lyapunov_title``)."""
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
                rrb.TimeSeriesView(origin=LYAPUNOV, name=lyapunov_title),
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


class ThinnedPath:
    """Points appended as they come, every ``stride``-th kept, the stride doubled (and every
    other point dropped) whenever more than ``2 * cap`` are kept: at most ``2 * cap`` points,
    evenly spaced, whatever the length of the run."""

    def __init__(self, cap: int = PATH_POINTS):
        self.cap = cap
        self.stride = 1
        self._seen = 0
        self._parts: list[np.ndarray] = []
        self._kept = 0

    def add(self, points: np.ndarray) -> None:
        """``points (N, 3)``, the next ones along the path."""
        index = np.arange(self._seen, self._seen + len(points))
        self._seen += len(points)
        part = points[index % self.stride == 0]
        self._parts.append(part)
        self._kept += len(part)
        if self._kept > 2 * self.cap:
            kept = np.concatenate(self._parts)[::2]
            self.stride *= 2
            self._parts, self._kept = [kept], len(kept)

    def points(self) -> np.ndarray:
        return np.concatenate(self._parts) if self._parts else np.zeros((0, 3))


class _PipeToFile:
    """Rerun writes the ``.rrd`` stream into a pipe, and a thread of ours copies it into the file.

    Rerun's own file writer, when the system refuses a write (disk full, file too large), logs
    the cause to stderr, stops, and from then on blocks every ``flush``: the copy makes the
    refusal an ``OSError`` of ours, with its cause, while Rerun keeps writing into the pipe
    (drained and dropped once the file has failed), so the run can end cleanly."""

    def __init__(self, tmp: Path):
        self.error: Optional[OSError] = None
        self._file = open(tmp, "wb")
        self._read, self._write = os.pipe()
        self._thread = threading.Thread(target=self._copy, name="ppc-mujoco rrd writer", daemon=True)
        self._thread.start()

    @property
    def target(self) -> str:
        """The path Rerun is given to write to: the pipe."""
        return f"/dev/fd/{self._write}"

    def release(self) -> None:
        """Close our end of the pipe once Rerun has opened its own (then its ``disconnect`` ends the copy)."""
        if self._write >= 0:
            os.close(self._write)
            self._write = -1

    def _copy(self) -> None:
        while True:
            data = os.read(self._read, 1 << 20)
            if not data:
                break
            if self.error is None:
                try:
                    self._file.write(data)
                except OSError as exc:
                    self.error = exc
        try:
            self._file.close()
        except OSError as exc:
            self.error = self.error or exc
        os.close(self._read)

    def join(self) -> None:
        """Wait for the copy to end (Rerun disconnected)."""
        self.release()
        self._thread.join()


class RerunSink:
    """Writes a run to an ``.rrd`` file with its blueprint, block by block, under a temporary
    name of its own beside ``path`` (``sinks.files.temporary_path``); ``end`` finishes it,
    ``commit`` moves it onto ``path``, ``abort`` removes it. A write the system refuses is
    raised as a ``WriteError`` naming ``path`` and the cause (by the send after it or the
    ``end``; see ``_PipeToFile``)."""

    def __init__(self, path: str | Path, *, rows_per_send: int = 10_000, pose_period: float = 0.01):
        """``rows_per_send``: steps sent to Rerun at a time (the file holds them from then on);
        ``pose_period`` [s]: the arm, the end effector and the target are drawn at this period
        (every recorded step if it is longer), the plotted signals at every recorded step."""
        self.path = Path(path)
        self.tmp: Optional[Path] = None
        self.rows_per_send = rows_per_send
        self.pose_period = pose_period
        self._kept: list[dict[str, np.ndarray]] = []
        self._kept_rows = 0
        self._sent_rows = 0
        self.rec: rr.RecordingStream
        self._pipe: Optional[_PipeToFile] = None  # while Rerun writes

    # -- set-up ---------------------------------------------------------------
    def begin(self, ctx: RunSetup) -> None:
        s = ctx.scenario
        self.ctx = ctx
        self.tmp = temporary_path(self.path)
        with writing(self.path):
            self._pipe = _PipeToFile(self.tmp)
        self.rec = rr.RecordingStream(APP_ID, recording_id=f"{s.name}-{s.digest[:16]}-{s.engine}", send_properties=False)
        self.rec.save(self._pipe.target, default_blueprint=blueprint(len(s.task_axes), ctx.controller.lyapunov_title))
        self._pipe.release()  # Rerun holds the pipe from here on
        self.rec.send_recording_name(f"{s.name} ({s.engine})")
        model = ctx.arm.model
        self.model = model
        self.data = mujoco.MjData(model)
        self.bodies = [b for b in range(1, model.nbody) if np.any(model.geom_bodyid == b)]
        self.poses = PoseSampler(model, ctx.arm.qpos_adr, self.bodies, ctx.arm.site_id)
        self._log_static_geometry()
        self._log_static_series()
        self._travelled = ThinnedPath()

    def _check(self) -> None:
        """A write refused so far is a ``WriteError``."""
        if self._pipe is not None and self._pipe.error is not None:
            raise write_error(self.path, self._pipe.error)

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
            arch: rr.AsComponents
            if gtype == int(mujoco.mjtGeom.mjGEOM_CAPSULE):
                half = float(size[1])
                start = pos + _quat_rotate(quat, np.array([0.0, 0.0, -half]))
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
        span = np.array([0.0, (s.n_steps - 1) * s.control_period if s.n_steps else s.duration])
        idx = [rr.TimeColumn(TIMELINE, duration=time_ns(span).astype("timedelta64[ns]"))]
        bounds = s.bounds
        # A constant bound is two points per line; a time-varying one is logged per step (write).
        self._bounds_per_step = bounds.time_varying
        for i, d in enumerate(bounds.rho0):
            rec.log(error_path(i), rr.SeriesLines(colors=[BLUE], names=[f"e{i + 1}"], widths=[1.5]), static=True)
            rec.log(f"{error_path(i)}/bounds",
                    rr.SeriesLines(colors=[RED, RED], names=[f"+Δ{i + 1}", f"−Δ{i + 1}"], widths=[1.0, 1.0]), static=True)
            if not self._bounds_per_step:
                low = d * bounds.lower[i]
                rec.send_columns(f"{error_path(i)}/bounds", indexes=idx,
                                 columns=rr.Scalars.columns(scalars=np.array([[d, -low], [d, -low]])))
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
        # The desired path is known before the run: every control step, or PATH_POINTS of them.
        t = np.arange(0, s.n_steps, max(1, -(-s.n_steps // PATH_POINTS))) * s.control_period
        xyz = self._full_position(s.trajectory.evaluate(t)[0].reshape(len(t), -1))
        rec.log(DESIRED_PATH, rr.LineStrips3D([xyz], colors=[RED], radii=[0.0015]), static=True)
        rec.log(END_EFFECTOR, rr.Points3D.from_fields(radii=[0.008], colors=[BLUE]), static=True)
        rec.log(TARGET, rr.Points3D.from_fields(radii=[0.006], colors=[RED]), static=True)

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
    def write(self, block: dict[str, np.ndarray]) -> None:
        """Keep ``block``; send what is kept once it holds ``rows_per_send`` steps (a call of
        Rerun's ``send_columns`` costs about 0.1 ms whatever its length)."""
        self._kept.append(block)
        self._kept_rows += len(block["t"])
        if self._kept_rows >= self.rows_per_send:
            self._send_kept()

    def _send_kept(self) -> None:
        if not self._kept:
            return
        block = {k: np.concatenate([b[k] for b in self._kept]) for k in self._kept[0]}
        self._kept, self._kept_rows = [], 0
        self._send(block)

    def _send(self, block: dict[str, np.ndarray]) -> None:
        rec = self.rec
        rows = len(block["t"])
        idx = [rr.TimeColumn(TIMELINE, duration=time_ns(block["t"]).astype("timedelta64[ns]"))]
        # The arm is drawn every pose_period, posed from the logged true q (q is what the
        # controller measured): drawing it at every step of 1 ms would cost the viewer's file
        # half its size and the sink most of its time, for motion the eye cannot tell apart.
        s = self.ctx.scenario
        every = max(1, int(round(self.pose_period / (s.control_period * s.record_every))))
        drawn = np.flatnonzero((np.arange(self._sent_rows, self._sent_rows + rows) % every) == 0)
        self._sent_rows += rows
        if drawn.size:
            at = [rr.TimeColumn(TIMELINE, duration=time_ns(block["t"][drawn]).astype("timedelta64[ns]"))]
            pos, quat, site = self.poses(block["q_true"][drawn])
            for j, b in enumerate(self.bodies):
                rec.send_columns(self._body_path(b), indexes=at,
                                 columns=rr.Transform3D.columns(translation=pos[:, j], quaternion=_xyzw(quat[:, j])))
            rec.send_columns(END_EFFECTOR, indexes=at, columns=rr.Points3D.columns(positions=site))
            rec.send_columns(TARGET, indexes=at, columns=rr.Points3D.columns(positions=self._full_position(block["x_d"][drawn])))
            self._travelled.add(site)
        e = block["e"]
        for i in range(e.shape[1]):
            rec.send_columns(error_path(i), indexes=idx, columns=rr.Scalars.columns(scalars=e[:, i]))
            if self._bounds_per_step:
                upper = block["delta"][:, i]
                lower = upper * self.ctx.scenario.bounds.lower[i]
                rec.send_columns(f"{error_path(i)}/bounds", indexes=idx,
                                 columns=rr.Scalars.columns(scalars=np.stack([upper, -lower], axis=1)))
        if block["phi_hat"].shape[1]:
            rec.send_columns(PHI_HAT, indexes=idx, columns=rr.Scalars.columns(scalars=block["phi_hat"]))
        rec.send_columns(COMMAND, indexes=idx, columns=rr.Scalars.columns(scalars=block["u"]))
        tau = block["tau"]
        if self.ctx.scenario.engine == "mujoco":  # the kinematic engine has no servo force
            rec.send_columns(TAU, indexes=idx, columns=rr.Scalars.columns(scalars=tau))
        rec.send_columns(KAPPA, indexes=idx, columns=rr.Scalars.columns(scalars=block["kappa"]))
        rec.send_columns(LYAPUNOV, indexes=idx, columns=rr.Scalars.columns(scalars=block["lyapunov"]))
        # Wait until Rerun has written the send: what it holds is then one send, not a backlog
        # that grows while its encoder is slower than the loop (its channels are unbounded).
        rec.flush()
        self._check()

    def event(self, ev: Event) -> None:
        warn = ev.kind in ("bound_crossed", "run_stopped", "singular_jacobian", "non_finite")
        level = rr.TextLogLevel.WARN if warn else rr.TextLogLevel.INFO
        self.rec.set_time(TIMELINE, duration=time_ns(np.asarray([ev.t])).astype("timedelta64[ns]")[0])
        self.rec.log(EVENTS, rr.TextLog(f"[{ev.kind}] {ev.message}", level=level))

    def end(self, result: Optional[RunResult] = None) -> None:
        """Send the steps kept, log the travelled path, flush and close the file."""
        self._send_kept()
        xyz = self._travelled.points()
        if len(xyz):
            self.rec.log(TRAVELLED_PATH, rr.LineStrips3D([xyz], colors=[BLUE], radii=[0.0015]), static=True)
        self.rec.flush()
        self.rec.disconnect()
        pipe = self._pipe
        assert pipe is not None
        pipe.join()
        self._pipe = None
        if pipe.error is not None:
            raise write_error(self.path, pipe.error)

    def commit(self) -> None:
        """Move the finished file onto ``path`` (an earlier file there is replaced whole)."""
        assert self.tmp is not None
        commit(self.tmp, self.path)
        self.tmp = None

    def abort(self) -> None:
        """Stop Rerun's writer and remove the unfinished file."""
        if self._pipe is not None:
            with contextlib.suppress(Exception):
                self.rec.disconnect()
            with contextlib.suppress(Exception):
                self._pipe.join()
            self._pipe = None
        remove(self.tmp)
        self.tmp = None

    def finish(self) -> None:
        """``end`` and ``commit`` (for a sink driven by hand, as ``replay.write_rrd`` does); on
        failure the unfinished file is removed."""
        try:
            self.end()
            self.commit()
        except BaseException:
            self.abort()
            raise
