import numpy as np
import pytest

from ppc_mujoco.trajectories import Circle, PaperCircle, Point, get_trajectory_class


@pytest.mark.parametrize("traj", [PaperCircle(), PaperCircle(radius=0.2, rate=3.0, omega=2.0), Circle(phase=0.3), Point(position=(0.1, 0.2))])
def test_derivative_against_finite_differences(traj):
    t = np.linspace(0.0, 5.0, 101)
    h = 1e-6
    x_plus, _ = traj.evaluate(t + h)
    x_minus, _ = traj.evaluate(t - h)
    _, xdot = traj.evaluate(t)
    np.testing.assert_allclose(xdot, (x_plus - x_minus) / (2 * h), atol=1e-8)


def test_paper_path_eq_27():
    traj = PaperCircle()
    x, xdot = traj.evaluate(0.0)
    np.testing.assert_allclose(x, [0.45, 0.45])
    np.testing.assert_allclose(xdot, [0.1, 0.0])  # d/dt 0.1 (1 - e^-t) at 0, along cos(0)
    t = 1.7
    x, _ = traj.evaluate(t)
    r = 0.1 * (1 - np.exp(-t))
    np.testing.assert_allclose(x, [0.45 + r * np.cos(np.pi * t), 0.45 + r * np.sin(np.pi * t)])


def test_scalar_and_vector_time_agree():
    traj = PaperCircle()
    xs, vs = traj.evaluate(np.array([0.3, 0.9]))
    for i, t in enumerate([0.3, 0.9]):
        x, v = traj.evaluate(t)
        np.testing.assert_array_equal(xs[i], x)
        np.testing.assert_array_equal(vs[i], v)


def test_unknown_trajectory_lists_registered():
    with pytest.raises(KeyError, match="paper_circle"):
        get_trajectory_class("spiral")
