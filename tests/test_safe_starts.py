"""Safe starts (issue 21): a start 3 mrad from a joint limit with the joint-limit null
space stays finite and inside its bounds (the gradient bounded to the distance to the limit
per control period), and ``validate`` warns of it; a trajectory out of the arm's reach is
named before the run."""

import numpy as np
import pytest

from ppc_mujoco.cli import main
from ppc_mujoco.maths.redundancy import joint_limit_gradient, limit_step_bound
from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.spec.scenario import load_scenario

from .conftest import ROOT, SCENARIOS


def near_limit(tmp_path, **replace):
    """The redundant three-link arm started with its elbow 3 mrad above its lower limit 0."""
    text = (SCENARIOS / "three_link_redundant.yaml").read_text()
    text = text.replace("q0: [-0.17, 1.2, 1.06]", "q0: [0.6, 0.003, 1.06]")
    text = text.replace("center: [0.45, 0.45]", "center: start").replace("duration: 20.0", "duration: 2.0")
    text = text.replace("../models/three_link.xml", str(ROOT / "models" / "three_link.xml"))
    for old, new in replace.items():
        text = text.replace(old, new)
    path = tmp_path / "near_limit.yaml"
    path.write_text(text)
    return path


def test_the_bound_caps_the_gradient_at_the_distance_to_the_limit_per_period():
    z = -0.5 * joint_limit_gradient(0.003, 0.0, 2.4)
    assert z > 100.0  # the bare gradient: about 170 rad/s at 3 mrad
    assert limit_step_bound(z, 0.003, 0.0, 2.4, 1e-3) == pytest.approx(3.0)
    assert limit_step_bound(-5.0, 1.2, 0.0, 2.4, 1e-3) == -5.0  # mid-range: untouched
    assert limit_step_bound(7.0, 0.0, -np.inf, np.inf, 1e-3) == 7.0  # no limits


@pytest.mark.parametrize("engine", ["mujoco", "kinematic"])
def test_a_start_3_mrad_from_a_limit_stays_finite_and_inside_its_bounds(tmp_path, engine):
    """Was: u = 2.2e4 rad/s on the first step, the bounds left x76 (x29 kinematic), phi_hat 1e5 m."""
    result = simulate(load_scenario(near_limit(tmp_path)).with_engine(engine))
    u = result.log.column("u")
    assert result.success and np.all(np.isfinite(u)), result.message
    assert np.abs(u).max() < 100.0, np.abs(u).max(axis=0)  # rad/s: 40 at the escape
    assert result.metrics.held.all(), result.metrics.max_ratio
    assert np.abs(result.log.column("phi_hat")).max() < 1.0


def test_validate_warns_of_a_start_near_a_limit_and_of_a_trajectory_out_of_reach(tmp_path, capsys):
    assert main(["validate", str(near_limit(tmp_path))]) == 0
    out = capsys.readouterr().out
    assert "warning: q0[1] = 0.003 ('elbow') starts 3 mrad from its lower limit 0" in out
    far = near_limit(tmp_path, **{"radius: 0.1": "radius: 2.0"})
    assert main(["validate", str(far)]) == 0
    out = capsys.readouterr().out
    assert "warning: the trajectory leaves the arm's reach" in out and "the arm reaches at most 1 m" in out


def test_the_kinematic_engine_says_it_does_not_enforce_joint_limits(tmp_path, capsys):
    assert main(["validate", str(near_limit(tmp_path)), "--engine", "kinematic"]) == 0
    out = capsys.readouterr().out
    assert "warning: the kinematic engine does not enforce joint limits: 'shoulder', 'elbow', 'wrist'" in out
    assert main(["validate", str(near_limit(tmp_path))]) == 0
    assert "does not enforce" not in capsys.readouterr().out
