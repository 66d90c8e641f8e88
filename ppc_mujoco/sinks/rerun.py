"""Rerun recordings: the paper's figures at a glance.

Everything is logged in columns (``rr.send_columns``) on the ``time`` timeline
(simulation time, integer nanoseconds so that stamps match the MCAP's), in blocks while
the run goes on; unchanging data is static. ``blueprint()`` lays out the views (it, the
entity paths, the cameras' framing and the axes' ranges are in ``sinks.rerun_layout``):

* the 3D arm (its MuJoCo geoms, moving) with the desired and travelled paths;
* Figs. 1-2: each error component with its ±Δ bound lines;
* Fig. 3: the x-y path against the desired one (top view);
* Fig. 4: φ̂ against the true lengths; Fig. 5: u; the force that acts at the joints τ (``tau_acting``); and κ, V, the events.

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
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Optional

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ..simulation.engine import BLOCK
from ..simulation.poses import PoseSampler
from ..simulation.prepare import RunSetup
from ..simulation.results import Event, RunResult
from .files import Earlier, commit, remove, temporary_path, write_error, writing
from .mcap_codec import time_ns
from .rerun_layout import (
    ARM,
    BLUE,
    COMMAND,
    DESIRED_PATH,
    END_EFFECTOR,
    EVENTS,
    GREEN,
    GREY,
    KAPPA,
    LYAPUNOV,
    LYAPUNOV_UNIT,
    PHI_HAT,
    PHI_TRUE,
    RED,
    SERIES,
    TARGET,
    TAU,
    TRAVELLED_PATH,
    WORLD,
    AxisRange,
    Camera,
    ViewSettings,
    blueprint,
    clip_note,
    error_path,
    framing,
    full_position,
    full_range,
    labelled,
    robust_range,
    view_settings,
)

__all__ = ["RerunSink", "blueprint", "view_settings", "ViewSettings", "Camera", "AxisRange", "framing", "robust_range", "full_range",
           "APP_ID", "TIMELINE", "STEP_TIMELINE"]

APP_ID = "ppc_mujoco"
TIMELINE = "time"
#: The control step k beside the time (a sequence timeline: k = t / control period).
STEP_TIMELINE = "step"

#: Points at most in the desired and in the travelled path's line strip (the paper run has
#: 20,000 steps and 2,000 poses: both drawn in full).
PATH_POINTS = 20_000


def _xyzw(wxyz: np.ndarray) -> np.ndarray:
    return np.asarray(wxyz)[..., [1, 2, 3, 0]]


def _quat_rotate(wxyz: np.ndarray, v: np.ndarray) -> np.ndarray:
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, np.asarray(v, float), np.asarray(wxyz, float))
    return out


def _extremes(columns: np.ndarray) -> np.ndarray:
    """``(2, m)``: the least and the greatest value of each column of ``(N, m)`` (what
    ``min(axis=0)`` and ``max(axis=0)`` give), reduced along the rows of the transposed copy:
    NumPy reduces down the columns of a narrow array one element at a time, 25 times slower."""
    rows = np.ascontiguousarray(columns.T)
    return np.stack([rows.min(axis=1), rows.max(axis=1)])


def _visual_only(model: mujoco.MjModel, g: int) -> bool:
    return int(model.geom_contype[g]) == 0 and int(model.geom_conaffinity[g]) == 0


def visible_mesh(model: mujoco.MjModel, g: int) -> bool:
    """A mesh geom drawn as MuJoCo's viewer draws it by default (groups 0-2, not
    transparent); when the model has purely visual meshes (no contacts), its collision
    meshes are not drawn over them."""
    rgba = model.mat_rgba[model.geom_matid[g]] if int(model.geom_matid[g]) >= 0 else model.geom_rgba[g]
    if int(model.geom_group[g]) > 2 or not float(rgba[3]) > 0.0:
        return False
    meshes = np.flatnonzero((model.geom_type == int(mujoco.mjtGeom.mjGEOM_MESH)) & (model.geom_group <= 2))
    return _visual_only(model, g) or not any(_visual_only(model, int(h)) for h in meshes)


def mesh_of(model: mujoco.MjModel, g: int) -> rr.Mesh3D:
    """The compiled mesh of geom ``g`` (its vertices and faces as MuJoCo compiled them),
    placed in its body's frame (the geom's position and orientation applied), with vertex
    normals averaged over the faces and the geom's (or its material's) colour."""
    mid = int(model.geom_dataid[g])
    v0, nv = int(model.mesh_vertadr[mid]), int(model.mesh_vertnum[mid])
    f0, nf = int(model.mesh_faceadr[mid]), int(model.mesh_facenum[mid])
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, model.geom_quat[g])
    verts = model.mesh_vert[v0:v0 + nv].astype(float) @ rot.reshape(3, 3).T + model.geom_pos[g]
    faces = model.mesh_face[f0:f0 + nf].astype(np.uint32)
    tri = verts[faces]
    face_n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normals = np.zeros_like(verts)
    for k in range(3):
        np.add.at(normals, faces[:, k], face_n)
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    rgba = model.mat_rgba[model.geom_matid[g]] if int(model.geom_matid[g]) >= 0 else model.geom_rgba[g]
    color = tuple(int(round(255 * float(c))) for c in rgba[:3])
    return rr.Mesh3D(vertex_positions=verts, triangle_indices=faces, vertex_normals=normals, albedo_factor=color)


def ending(status: str, message: str, counts: Mapping[str, int]) -> tuple[str, str]:
    """``(status, text)`` of the events table's closing line: how the run ended and what happened."""
    what = ", ".join(f"{n} {kind}" for kind, n in counts.items()) if counts else "no events: every bound held, no fault"
    return status, f"{message} ({what})"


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

    def __init__(self, path: Optional[str | Path], *, rows_per_send: Optional[int] = None, pose_period: float = 0.01,
                 live: Sequence[str] = ()):
        """``path``: the ``.rrd`` file (None: none, only ``live``); ``live``: gRPC URLs of
        viewers (``rerun+http://HOST:PORT/proxy``) that are streamed the run as it goes, in
        blocks of ``rows_per_send`` steps (default 10,000 for a file alone, ``BLOCK`` = 1,000
        when a viewer watches); ``pose_period`` [s]: the arm, the end effector and the target
        are drawn at this period (every control step if it is longer), the plotted signals at
        every step."""
        self.path = Path(path) if path is not None else None
        self.tmp: Optional[Path] = None  # the unfinished file, from begin to commit or abort
        self.live = tuple(live)
        self.rows_per_send = rows_per_send or (BLOCK if self.live else 10_000)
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
        if self.path is not None:
            self.tmp = temporary_path(self.path)
            with writing(self.path):
                self._pipe = _PipeToFile(self.tmp)
        self.rec = rr.RecordingStream(APP_ID, recording_id=f"{s.name}-{s.digest[:16]}-{s.engine}", send_properties=False)
        model = ctx.arm.model
        self.model = model
        self.data = mujoco.MjData(model)
        self.settings = view_settings(ctx)
        sinks: list = [rr.FileSink(self._pipe.target)] if self._pipe is not None else []
        sinks += [rr.GrpcSink(url) for url in self.live]
        self.rec.set_sinks(*sinks, default_blueprint=self.blueprint())
        if self._pipe is not None:
            self._pipe.release()  # Rerun holds the pipe from here on
        self.rec.send_recording_name(f"{s.name} ({s.engine})")
        self.bodies = [b for b in range(1, model.nbody) if np.any(model.geom_bodyid == b)]
        start = mujoco.MjData(model)  # the joints not controlled are drawn where the run has them: at the start state
        ctx.arm.reset(start, ctx.arm.start_q0())
        self.poses = PoseSampler(model, ctx.arm.qpos_adr, self.bodies, ctx.arm.site_id, start.qpos,
                                 mocap_start=(start.mocap_pos, start.mocap_quat))
        self._log_static_geometry()
        self._log_static_series()
        self._travelled = ThinnedPath()
        # For the y ranges set when the run ends: u's extremes per block, τ sampled (at most
        # about 200,000 rows kept, whatever the run's length).
        self._u_extremes: list[np.ndarray] = []
        self._tau_samples: list[np.ndarray] = []
        self._kappa_samples: list[np.ndarray] = []
        self._e_extremes: list[np.ndarray] = []
        self._tau_stride = max(1, s.n_steps // (s.record_every * 200_000))  # of the recorded rows

    def blueprint(self) -> rrb.Blueprint:
        """This run's layout (``blueprint()`` with its settings)."""
        c = self.ctx.controller
        title = f"{c.lyapunov_title} [{getattr(c, 'lyapunov_unit', LYAPUNOV_UNIT)}]"
        return blueprint(len(self.ctx.scenario.task_axes), title, self.settings)

    def _check(self) -> None:
        """A write refused so far is a ``WriteError``."""
        if self._pipe is not None and self._pipe.error is not None:
            raise write_error(self.path or "", self._pipe.error)

    def _body_path(self, b: int) -> str:
        name = mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}"
        return f"{ARM}/{rr.escape_entity_path_part(name)}"  # a name with spaces or slashes is one part

    def _log_static_geometry(self) -> None:
        model, rec = self.model, self.rec
        rec.log(WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for g in range(model.ngeom):
            b = int(model.geom_bodyid[g])
            gname = rr.escape_entity_path_part(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}")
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
            elif gtype == int(mujoco.mjtGeom.mjGEOM_MESH) and int(model.geom_dataid[g]) >= 0:
                if not visible_mesh(model, g):
                    continue
                arch = mesh_of(model, g)
            else:
                continue  # planes, height fields: not drawn
            rec.log(path, arch, static=True)

    def _log_static_series(self) -> None:
        ctx, rec = self.ctx, self.rec
        s = ctx.scenario
        span = np.array([0.0, (s.n_steps - 1) * s.control_period if s.n_steps else s.duration])
        idx = [rr.TimeColumn(TIMELINE, duration=time_ns(span).astype("timedelta64[ns]")),
               rr.TimeColumn(STEP_TIMELINE, sequence=[0, max(s.n_steps - 1, 0)])]
        bounds = s.bounds
        # A constant bound is two points per line; a time-varying one is logged per step (write).
        self._bounds_per_step = bounds.time_varying
        measured = self.settings.true_and_measured
        for i, d in enumerate(bounds.rho0):
            rec.log(error_path(i), rr.SeriesLines(colors=[BLUE], names=[f"e{i + 1} true" if measured else f"e{i + 1}"],
                                                  widths=[1.5]), static=True)
            if measured:
                rec.log(f"{error_path(i)}/measured", rr.SeriesLines(colors=[GREY], names=[f"e{i + 1} measured"], widths=[0.8]),
                        static=True)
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
        rec.log(TAU, rr.SeriesLines(colors=SERIES[:n], names=[f"τ{j + 1} acting" for j in range(n)]), static=True)
        rec.log(KAPPA, rr.SeriesLines(colors=SERIES[:m], names=[f"κ{j + 1}" for j in range(m)]), static=True)
        rec.log(LYAPUNOV, rr.SeriesLines(colors=[GREEN], names=["V"]), static=True)
        # The desired path is known before the run: every control step, or PATH_POINTS of them.
        t = np.arange(0, s.n_steps, max(1, -(-s.n_steps // PATH_POINTS))) * s.control_period
        xyz = self._full_position(s.trajectory.evaluate(t)[0].reshape(len(t), -1))
        rec.log(DESIRED_PATH, rr.LineStrips3D([xyz], colors=[RED], radii=[0.0015]), static=True)
        rec.log(END_EFFECTOR, rr.Points3D.from_fields(radii=[0.008], colors=[BLUE]), static=True)
        rec.log(TARGET, rr.Points3D.from_fields(radii=[0.006], colors=[RED]), static=True)

    def _full_position(self, x_task: np.ndarray) -> np.ndarray:
        return full_position(self.ctx, self.data, x_task)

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
        s = self.ctx.scenario
        steps = (self._sent_rows + np.arange(rows)) * s.record_every
        idx = [rr.TimeColumn(TIMELINE, duration=time_ns(block["t"]).astype("timedelta64[ns]")),
               rr.TimeColumn(STEP_TIMELINE, sequence=steps)]
        # The arm is drawn every pose_period, posed from the logged true q (q is what the
        # controller measured): drawing it at every step of 1 ms would cost the viewer's file
        # half its size and the sink most of its time, for motion the eye cannot tell apart.
        every = max(1, int(round(self.pose_period / (s.control_period * s.record_every))))
        drawn = np.flatnonzero((np.arange(self._sent_rows, self._sent_rows + rows) % every) == 0)
        self._sent_rows += rows
        if drawn.size:
            at = [rr.TimeColumn(TIMELINE, duration=time_ns(block["t"][drawn]).astype("timedelta64[ns]")),
                  rr.TimeColumn(STEP_TIMELINE, sequence=steps[drawn])]
            pos, quat, site = self.poses(block["q_true"][drawn])
            for j, b in enumerate(self.bodies):
                rec.send_columns(self._body_path(b), indexes=at,
                                 columns=rr.Transform3D.columns(translation=pos[:, j], quaternion=_xyzw(quat[:, j])))
            rec.send_columns(END_EFFECTOR, indexes=at, columns=rr.Points3D.columns(positions=site))
            rec.send_columns(TARGET, indexes=at, columns=rr.Points3D.columns(positions=self._full_position(block["x_d"][drawn])))
            self._travelled.add(site)
        # The bounds are judged on the true error: it is the line drawn against them; what the
        # controller measured is drawn beside it when the scenario measures through sensing.
        e_true, e = block["e_true"], block["e"]
        if rows:
            lower = block["delta"] * self.ctx.scenario.bounds.lower
            shown = [e_true, block["delta"], -lower] + ([e] if self.settings.true_and_measured else [])
            each = np.stack([_extremes(a) for a in shown])
            self._e_extremes.append(np.stack([each[:, 0].min(axis=0), each[:, 1].max(axis=0)]))
        for i in range(e.shape[1]):
            rec.send_columns(error_path(i), indexes=idx, columns=rr.Scalars.columns(scalars=e_true[:, i]))
            if self.settings.true_and_measured:
                rec.send_columns(f"{error_path(i)}/measured", indexes=idx, columns=rr.Scalars.columns(scalars=e[:, i]))
            if self._bounds_per_step:
                upper = block["delta"][:, i]
                lower = upper * self.ctx.scenario.bounds.lower[i]
                rec.send_columns(f"{error_path(i)}/bounds", indexes=idx,
                                 columns=rr.Scalars.columns(scalars=np.stack([upper, -lower], axis=1)))
        if block["phi_hat"].shape[1]:
            rec.send_columns(PHI_HAT, indexes=idx, columns=rr.Scalars.columns(scalars=block["phi_hat"]))
        rec.send_columns(COMMAND, indexes=idx, columns=rr.Scalars.columns(scalars=block["u"]))
        self._u_extremes.append(_extremes(block["u"]) if rows else np.zeros((2, 0)))
        tau = block["tau_acting"]
        if self.settings.tau:  # the kinematic engine has no servo force
            rec.send_columns(TAU, indexes=idx, columns=rr.Scalars.columns(scalars=tau))
            self._tau_samples.append(tau[:: self._tau_stride].copy())  # a copy: a view would keep the whole send
        rec.send_columns(KAPPA, indexes=idx, columns=rr.Scalars.columns(scalars=block["kappa"]))
        self._kappa_samples.append(block["kappa"][:: self._tau_stride].copy())
        rec.send_columns(LYAPUNOV, indexes=idx, columns=rr.Scalars.columns(scalars=block["lyapunov"]))
        # Wait until Rerun has written the send: what it holds is then one send, not a backlog
        # that grows while its encoder is slower than the loop (its channels are unbounded).
        rec.flush()
        self._check()

    def event(self, ev: Event) -> None:
        warn = ev.kind in ("bound_crossed", "run_stopped", "singular_jacobian", "non_finite")
        level = rr.TextLogLevel.WARN if warn else rr.TextLogLevel.INFO
        self.rec.set_time(TIMELINE, duration=time_ns(np.asarray([ev.t])).astype("timedelta64[ns]")[0])
        self.rec.set_time(STEP_TIMELINE, sequence=int(round(ev.t / self.ctx.scenario.control_period)))
        self.rec.log(EVENTS, rr.TextLog(f"[{ev.kind}] {ev.message}", level=level))

    def end(self, result: Optional[RunResult] = None) -> None:
        """Send the steps kept, the travelled path, the run's outcome (the closing line of the
        events table) and the layout with the run's y ranges; flush and close the file
        (``commit`` then moves it onto ``path``)."""
        self._close(ending(result.status, result.message, result.event_counts) if result is not None else None)

    def _closing_line(self, status: str, text: str) -> None:
        """The run's outcome as the last line of the events table (so that it is never empty)."""
        t = (self._sent_rows - 1) * self.ctx.scenario.control_period if self._sent_rows else 0.0
        self.rec.set_time(TIMELINE, duration=time_ns(np.asarray([t])).astype("timedelta64[ns]")[0])
        self.rec.set_time(STEP_TIMELINE, sequence=int(round(t / self.ctx.scenario.control_period)))
        level = rr.TextLogLevel.INFO if status == "completed" else rr.TextLogLevel.WARN
        self.rec.log(EVENTS, rr.TextLog(f"[run_{status}] {text}", level=level))

    def _right_rows(self) -> int:
        """Panels in the right column: u, τ (with a servo), κ, V."""
        return 4 if self.settings.tau else 3

    def final_ranges(self) -> dict[str, AxisRange]:
        """y ranges from the whole run: each error with its bounds and u show every sample; τ and κ are clipped to their bulk
        (99 % and 99.5 % of the samples), so that a start-up spike (the servo's first step
        ``kv (u - qdot)`` from rest, the barrier's first reaction) does not decide the scale;
        their titles then say so and give the extremes."""
        out = {}
        if self._e_extremes:  # each error with its bounds: every sample shown
            ext = np.concatenate(self._e_extremes)
            for i in range(ext.shape[1]):
                r = full_range(ext[:, i], pad=0.08)
                if r is not None:
                    out[f"e{i + 1}"] = labelled(r, rows=ext.shape[1] + 1)  # the errors and φ̂
        if self._u_extremes:
            u = full_range(np.concatenate(self._u_extremes, axis=1))
            if u is not None:
                out["u"] = labelled(u, rows=self._right_rows())
        for key, samples, keep in (("kappa", self._kappa_samples, 0.995), ("tau", self._tau_samples, 0.99)):
            if samples:
                values = np.concatenate(samples)
                r = robust_range(values, keep=keep)
                if r is not None:  # widened for its labels: say "clipped" only if it still clips
                    out[key] = clip_note(labelled(r, rows=self._right_rows()), values)
        return out

    def _close(self, closing: Optional[tuple[str, str]]) -> None:
        self._send_kept()
        if closing is not None:
            self._closing_line(*closing)
        xyz = self._travelled.points()
        if len(xyz):
            self.rec.log(TRAVELLED_PATH, rr.LineStrips3D([xyz], colors=[BLUE], radii=[0.0015]), static=True)
        self.settings = replace(self.settings, ranges=self.final_ranges())
        self.rec.send_blueprint(self.blueprint(), make_active=True, make_default=True)
        self.rec.flush()
        self.rec.disconnect()
        pipe = self._pipe
        if pipe is not None:
            pipe.join()
            self._pipe = None
            if pipe.error is not None:
                raise write_error(self.path or "", pipe.error)

    def keep_earlier(self) -> Optional[Earlier]:
        """Before ``commit``: ``path`` checked and the file there kept aside (``sinks.files.Earlier``)."""
        return Earlier(self.path) if self.path is not None else None

    def commit(self) -> None:
        """Move the finished file onto ``path`` (an earlier file there is replaced whole)."""
        if self.path is not None and self.tmp is not None:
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

    def finish(self, closing: Optional[tuple[str, str]] = None) -> None:
        """``end`` with the outcome ``closing = (status, text)``, then ``commit`` (for a sink
        driven by hand, as ``replay.write_rrd`` does); on failure the unfinished file is removed."""
        try:
            self._close(closing)
            self.commit()
        except BaseException:
            self.abort()
            raise
