"""Details of the Rerun view that must match the data: view titles (figure numbers, V's unit,
which colour is which joint), legends kept off the data, and the joints the controller does
not drive drawn where the run has them (checked on screenshots of the web viewer too:
``python -m tests.rerun_web RUN.rrd OUT.png``)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import rerun.blueprint as rrb

from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.simulation.prepare import prepare
from ppc_mujoco.sinks.rerun import LYAPUNOV_UNIT, RerunSink, ViewSettings, _extremes, blueprint

from .test_your_arm import ARM, scenario


@pytest.fixture
def arm_dir(tmp_path):
    (tmp_path / "arm.xml").write_text(ARM)
    return tmp_path


def _views(container) -> dict:
    out = {}
    for item in getattr(container, "contents", []) or []:
        if hasattr(item, "contents") and not hasattr(item, "origin"):
            out.update(_views(item))
        elif getattr(item, "name", None):
            out[item.name] = item
    return out


def _legend(view):
    return (view.properties or {}).get("PlotLegend")


def test_titles_and_legends_match_the_data():
    views = _views(blueprint(3, f"V (eq. 14) [{LYAPUNOV_UNIT}]", ViewSettings(joints=3, controller="ppc")).root_container)
    names = list(views)
    # the paper's Figs. 1-2 are e1 and e2; a third task axis is not one of them
    assert "Figs. 1-2: e1 [m] (blue) within its bounds (red)" in names
    assert "e3 [m] (blue) within its bounds (red)" in names and not any(n.startswith("Figs. 1-2: e3") for n in names)
    # V with its unit; u and tau fill their views, so no legend there: the colours are in the title
    assert "V (eq. 14) [m²/s] of ppc" in names
    u = views["Fig. 5: u [rad/s], u1 blue, u2 orange, u3 green"]
    tau = views["Joint force tau_acting [N m]"]  # coloured as u, the view above it (its title has no room left)
    v = views["V (eq. 14) [m²/s] of ppc"]
    for view in (u, tau, v):
        assert _legend(view) is not None and not _legend(view).visible.as_arrow_array()[0].as_py()
    # kappa's spikes are at the start (left): its legend is on the right
    kappa = views["Barrier gain kappa [1/s]"]
    assert _legend(kappa).corner.as_arrow_array()[0].as_py() == rrb.Corner2D.RightTop.value


def test_joints_the_controller_does_not_drive_are_drawn_at_the_start_state(arm_dir, tmp_path):
    """The target's slide joints are not controlled: the keyframe has them at (0.05, -0.02),
    not at the model's reference qpos0 (0, 0); the arm is drawn with them there."""
    s = scenario(arm_dir, duration=0.1)
    sink = RerunSink(tmp_path / "byo.rrd")
    simulate(s, sinks=[sink])
    m = prepare(s).arm.model
    target = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "target")
    pos, _, _ = sink.poses(np.array([[0.3, 1.6]]))
    np.testing.assert_allclose(pos[0, sink.bodies.index(target)], [0.4 + 0.05, 0.3 - 0.02, 0.1], atol=1e-12)


@pytest.mark.parametrize("shape", [(10_000, 2), (7, 3), (1, 1), (1000, 6)])
def test_column_extremes_are_numpys_min_and_max_down_the_columns(shape):
    """The y ranges' extremes per send (``rerun._extremes``, reduced along the transposed
    copy) are ``min(axis=0)`` and ``max(axis=0)`` to the bit, NaN and infinities included."""
    a = np.random.default_rng(3).normal(size=shape)
    if shape[0] > 5:
        a[3, 0], a[4, -1], a[5, -1] = np.nan, np.inf, -np.inf
    got = _extremes(a[:, ::1])
    want = np.stack([a.min(axis=0), a.max(axis=0)])
    assert got.tobytes() == want.tobytes()
