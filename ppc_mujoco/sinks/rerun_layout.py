"""The Rerun view's layout: the entity paths and colours the sink logs under, the blueprint
(``blueprint()``: which view shows what, where), the cameras framed on a run's arm and path
(``framing``, ``view_settings``) and the y ranges of the time-series views (``robust_range``,
``full_range``, ``labelled``). ``sinks.rerun`` logs the data and imports these from here.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Optional

import mujoco
import numpy as np
import rerun.blueprint as rrb
from rerun.blueprint.components import TextLogColumn

from ..simulation.prepare import RunSetup

__all__ = ["blueprint", "view_settings", "ViewSettings", "Camera", "AxisRange", "framing", "robust_range", "full_range",
           "labelled", "clip_note", "colour_key", "error_path", "LYAPUNOV_UNIT"]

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
TAU = "/tau"  # the force that acts at the joint over a step (tau_acting)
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



@dataclass(frozen=True)
class Camera:
    """Where a 3D view looks from: ``position``, ``look_target``, ``eye_up`` (world frame, m)."""

    position: tuple[float, float, float]
    look_target: tuple[float, float, float]
    eye_up: tuple[float, float, float]

    def controls(self) -> rrb.EyeControls3D:
        return rrb.EyeControls3D(position=self.position, look_target=self.look_target, eye_up=self.eye_up)


@dataclass(frozen=True)
class AxisRange:
    """A time-series view's y range and, when it clips the data, a note for the title."""

    low: float
    high: float
    note: str = ""


@dataclass(frozen=True)
class ViewSettings:
    """What the blueprint needs to know of a run beyond its sizes (all optional: without them
    the views fall back to the viewer's own choices).

    Attributes:
      arm_camera, path_camera: framed on the model's extent and the desired path (``framing``).
      path_3d: the path view is 3D (three task axes) rather than a top view of the task plane.
      plane: for a top view, the task axes' names, e.g. ``"x-y"``.
      tau: draw the joint-force view, ``tau_acting`` (False under the kinematic engine, which has no servo).
      true_and_measured: the error views draw both (the scenario measures through ``sensing``).
      ranges: y ranges by view (``"u"``, ``"tau"``) once the data are known.
      controller: the controller's name, for the title of its V.
      joints: the number of joints (the colour key of u and τ).
    """

    arm_camera: Optional[Camera] = None
    path_camera: Optional[Camera] = None
    path_3d: bool = False
    plane: str = "x-y"
    tau: bool = True
    true_and_measured: bool = False
    ranges: Mapping[str, AxisRange] = field(default_factory=dict)
    controller: str = ""
    joints: int = 2


#: The colours of ``SERIES`` in words, for the titles that name them.
SERIES_NAMES = ("blue", "orange", "green", "purple", "pink")
#: V's unit: every shipped law's V is a gain [1/s] times a squared length [m²] (eq. 14:
#: ``(k Δ²/π) tan(π e²/(2Δ²))``; ``½ eᵀκe``; ``k β² ε²/8``) plus ``½ φ̃ᵀΓ⁻¹φ̃`` in the same
#: unit; a controller class may say otherwise with a ``lyapunov_unit`` attribute.
LYAPUNOV_UNIT = "m²/s"


def colour_key(symbol: str, n: int) -> str:
    """``'u1 blue, u2 orange'``: which line is which, where a legend would hide the data."""
    return ", ".join(f"{symbol}{j + 1} {SERIES_NAMES[j % len(SERIES_NAMES)]}" for j in range(n))


def blueprint(n_task: int, lyapunov_title: str = "V (eq. 14)", settings: ViewSettings = ViewSettings()) -> rrb.Blueprint:
    """The saved layout: the arm, the path and the events on the left, the paper's error plots
    and the estimates in the middle, u, τ, κ and V to the right. ``lyapunov_title`` names the
    controller's own V (``Controller.lyapunov_title``)."""
    st = settings
    arm = rrb.Spatial3DView(origin=WORLD, name="Arm, desired and travelled paths (3D)",
                            eye_controls=st.arm_camera.controls() if st.arm_camera else None)
    path_name = ("Fig. 3 in 3D: desired path (red) vs travelled (blue)" if st.path_3d
                 else f"Fig. 3: {st.plane} path, desired (red) vs travelled (blue), top view")
    path = rrb.Spatial3DView(origin=WORLD, name=path_name, contents=[DESIRED_PATH, TRAVELLED_PATH, END_EFFECTOR, TARGET],
                             eye_controls=st.path_camera.controls() if st.path_camera else None)
    what = "true (blue) and measured (grey)" if st.true_and_measured else "(blue)"

    def error_view(i: int) -> rrb.TimeSeriesView:
        r = st.ranges.get(f"e{i + 1}")
        figure = "Figs. 1-2: " if i < 2 else ""  # the paper's arm has two task axes
        return rrb.TimeSeriesView(origin=error_path(i), name=f"{figure}e{i + 1} [m] {what} within its bounds (red)",
                                  plot_legend=rrb.PlotLegend(visible=st.true_and_measured, corner=rrb.Corner2D.RightBottom),
                                  axis_y=rrb.ScalarAxis(range=(r.low, r.high)) if r is not None else None)

    errors = [error_view(i) for i in range(n_task)]
    events = rrb.TextLogView(
        origin=EVENTS, name="Events (bound crossings, faults, stops)",
        columns=rrb.TextLogColumns(text_log_columns=[TextLogColumn("LogLevel"), TextLogColumn("Body"),
                                                     TextLogColumn("EntityPath", visible=False)]),
    )

    def series(origin: str, name: str, key: str, legend: Optional[rrb.PlotLegend] = None) -> rrb.TimeSeriesView:
        r = st.ranges.get(key)
        return rrb.TimeSeriesView(origin=origin, name=name + (f" ({r.note})" if r is not None and r.note else ""),
                                  axis_y=rrb.ScalarAxis(range=(r.low, r.high)) if r is not None else None,
                                  plot_legend=legend)

    # u and τ fill their views (no corner is free): their legend is the colours in the title;
    # κ's spikes are at the start, so its legend goes to the right; V is one line.
    hidden = rrb.PlotLegend(visible=False)
    right = [series(COMMAND, f"Fig. 5: u [rad/s], {colour_key('u', st.joints)}", "u", hidden)]
    if st.tau:
        right.append(series(TAU, "Joint force tau_acting [N m]", "tau", hidden))  # coloured as u, just above (no room)
    right += [series(KAPPA, "Barrier gain kappa [1/s]", "kappa", rrb.PlotLegend(corner=rrb.Corner2D.RightTop)),
              rrb.TimeSeriesView(origin=LYAPUNOV, name=f"{lyapunov_title} of {st.controller}" if st.controller else lyapunov_title,
                                 plot_legend=hidden)]
    middle = [*errors, rrb.TimeSeriesView(origin=PHI_HAT.rsplit("/", 1)[0], name="Fig. 4: φ̂ [m] vs true lengths (grey)",
                                          plot_legend=rrb.PlotLegend(corner=rrb.Corner2D.RightBottom))]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(arm, path, events, row_shares=[5, 4, 3]),
            rrb.Vertical(*middle),
            rrb.Vertical(*right),
            column_shares=[4, 3, 3],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed"),
    )


# -- framing ------------------------------------------------------------------------------

#: Distance of a camera from what it frames, in radii of its bounding sphere (the viewer's
#: field of view is about 60 degrees; a little room around).
FRAME_DISTANCE = 1.9


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    n = float(np.linalg.norm(v))
    return v / n if n > 0 else v


def _sphere(points: np.ndarray, floor: float = 0.02) -> tuple[np.ndarray, float]:
    """Centre and radius of the bounding box of ``points (N, 3)`` (radius at least ``floor``)."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    return 0.5 * (lo + hi), max(0.5 * float(np.linalg.norm(hi - lo)), floor)


def _camera(center: np.ndarray, radius: float, direction, up) -> Camera:
    eye = center + FRAME_DISTANCE * radius * _unit(direction)
    return Camera(tuple(float(v) for v in eye), tuple(float(v) for v in center), tuple(float(v) for v in _unit(up)))  # type: ignore[arg-type]


def geom_points(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """Corners of the drawn geoms' bounding boxes (MuJoCo's ``geom_aabb``, in each geom's
    frame) at the pose in ``data``, planes (unbounded) left out: ``(8 G, 3)`` [m]."""
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    pts = []
    for g in range(model.ngeom):
        if int(model.geom_type[g]) == int(mujoco.mjtGeom.mjGEOM_PLANE):
            continue
        center, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
        local = center + signs * half  # (8, 3) in the geom's frame
        pts.append(data.geom_xpos[g] + local @ data.geom_xmat[g].reshape(3, 3).T)
    return np.concatenate(pts) if pts else np.zeros((1, 3))


def framing(arm_points: np.ndarray, path: np.ndarray, task_axes: Sequence[int]) -> tuple[Camera, Camera, bool]:
    """Cameras for the arm view (framing the arm at q0 and the desired path, from the front,
    above) and for the path view (framing the desired path: from above the task plane when
    there are two task axes, obliquely onto the path's plane when there are three);
    returns ``(arm camera, path camera, path view is 3D)``. Points ``(N, 3)`` [m]."""
    up = np.array([0.0, 0.0, 1.0])
    center, radius = _sphere(np.concatenate([arm_points, path]))
    arm_cam = _camera(center, radius, (-0.15, -1.0, 0.85), up)
    p_center, p_radius = _sphere(path)
    axes = list(task_axes)
    if len(axes) == 2:
        normal_axis = ({0, 1, 2} - set(axes)).pop()
        n, a0, a1 = np.eye(3)[normal_axis], np.eye(3)[axes[0]], np.eye(3)[axes[1]]
        # look along -s n with a1 up and a0 to the right: s such that (-s n) x a1 points along a0
        s = 1.0 if float(np.dot(np.cross(-n, a1), a0)) > 0 else -1.0
        return arm_cam, _camera(p_center, p_radius, s * n, a1), False
    # three task axes (or one): onto the plane that fits the path best, tilted a little, from above
    spread = path - p_center
    if len(path) >= 3 and float(np.abs(spread).max()) > 0:
        _, _, vt = np.linalg.svd(spread, full_matrices=False)
        n, along = vt[-1], vt[0]
    else:
        n, along = up, np.array([1.0, 0.0, 0.0])
    if float(np.dot(n, up)) < 0:
        n = -n
    direction = _unit(n + 0.4 * _unit(np.cross(n, along)))
    return arm_cam, _camera(p_center, p_radius, direction, up), True


def robust_range(values: np.ndarray, *, keep: float = 0.99, pad: float = 0.1) -> Optional[AxisRange]:
    """A y range for ``values (N, k)`` that the bulk of the data decides: the central ``keep``
    fraction of all samples, padded by ``pad`` of its span; its note says what is off scale.
    None without finite data."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return None
    q = (1.0 - keep) / 2
    lo, hi = (float(x) for x in np.quantile(v, [q, 1.0 - q]))
    span = hi - lo if hi > lo else max(abs(hi), 1e-9)
    low, high = lo - pad * span, hi + pad * span
    vmin, vmax = float(v.min()), float(v.max())
    if vmin >= low and vmax <= high:
        return AxisRange(min(low, vmin), max(high, vmax))
    return clip_note(AxisRange(low, high), v)


def clip_note(r: AxisRange, values: np.ndarray) -> AxisRange:
    """``r`` with a note giving the extremes of ``values`` if it leaves any off scale, else none."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0 or (float(v.min()) >= r.low and float(v.max()) <= r.high):
        return replace(r, note="")
    return replace(r, note=f"clipped; extremes {float(v.min()):.3g}, {float(v.max()):.3g}")


#: The viewer labels a y axis at multiples of a power of ten only, and only where labels are
#: at least about 24 px apart (measured on its screenshots); a column of the layout is about
#: 760 px high in a 900 px window.
LABEL_SPACING_PX, COLUMN_PX = 24.0, 760.0


def labelled(r: AxisRange, rows: int = 4) -> AxisRange:
    """``r`` widened, if need be, so that the viewer labels at least two values on it in a
    panel of a column of ``rows`` panels: at four rows a range of -6 to 6 would show the
    single label 0 (it becomes -6 to 10.96, labelled 0 and 10), 0.92 to 1.84 only 1 (it
    becomes 0.92 to 2.06)."""
    fraction = LABEL_SPACING_PX * max(rows, 1) / COLUMN_PX
    for _ in range(3):
        span = r.high - r.low
        if not span > 0:
            return r
        step = 10.0 ** math.ceil(math.log10(fraction * span))
        first, last = math.ceil(r.low / step - 1e-9), math.floor(r.high / step + 1e-9)
        if last - first + 1 >= 2:
            return r
        below, above = (first - 1) * step, (last + 1) * step
        # a little past the new label: the viewer does not draw a label on the very edge
        if r.low - below <= above - r.high:
            r = replace(r, low=below - 0.06 * (r.high - below))
        else:
            r = replace(r, high=above + 0.06 * (above - r.low))
    return r


def full_range(values: np.ndarray, *, pad: float = 0.1) -> Optional[AxisRange]:
    """A y range that shows every sample of ``values``, padded by ``pad`` of the span."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return None
    lo, hi = float(v.min()), float(v.max())
    span = hi - lo if hi > lo else max(abs(hi), 1e-9)
    return AxisRange(lo - pad * span, hi + pad * span)


def full_position(setup: RunSetup, data: mujoco.MjData, x_task: np.ndarray) -> np.ndarray:
    """Task coordinates ``(N, m)`` to 3D points ``(N, 3)``, the site's other coordinates as at q0."""
    data.qpos[setup.arm.qpos_adr] = setup.scenario.q0
    mujoco.mj_kinematics(setup.arm.model, data)
    base = data.site_xpos[setup.arm.site_id].copy()
    out = np.tile(base, (len(x_task), 1))
    out[:, setup.arm.task_axes] = x_task
    return out


def view_settings(setup: RunSetup) -> ViewSettings:
    """A run's view settings before its first step: cameras framed on its arm at q0 and its
    desired path, the kind of path view, which views apply (τ, true and measured error)."""
    s, model = setup.scenario, setup.arm.model
    data = mujoco.MjData(model)
    t = np.linspace(0.0, s.duration, 2001)
    path = full_position(setup, data, s.trajectory.evaluate(t)[0].reshape(len(t), -1))  # leaves data at q0
    axes = [int(a) for a in setup.arm.task_axes]
    arm_cam, path_cam, path_3d = framing(geom_points(model, data), path, axes)
    return ViewSettings(arm_camera=arm_cam, path_camera=path_cam, path_3d=path_3d, plane="-".join("xyz"[a] for a in axes),
                        tau=s.engine == "mujoco", true_and_measured=s.sensing is not None, controller=setup.controller.name,
                        joints=len(s.joints))
