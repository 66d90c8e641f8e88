"""The desired paths (``ppc_mujoco.spec.trajectories``): exact derivatives, eq. 27, and the registry."""

import numpy as np
import pytest

from ppc_mujoco.errors import RegistryError
from ppc_mujoco.spec import trajectories as T
from ppc_mujoco.spec.trajectories import (
    Circle,
    Circle3D,
    PaperCircle,
    Point,
    get_trajectory_class,
    register_trajectory,
    registered_trajectories,
)


@pytest.mark.parametrize("traj", [
    PaperCircle(), PaperCircle(radius=0.2, rate=3.0, omega=2.0), Circle(phase=0.3), Point(position=(0.1, 0.2)),
    Circle3D(center=(0.66, 0.2, 0.3), normal=(0.3, 0.2, 1.0)),
])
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


@pytest.mark.parametrize("traj", [PaperCircle(), Circle(), Point(position=(0.1, 0.2, 0.3)), Circle3D(center=(0.66, 0.2, 0.3))],
                         ids=lambda t: t.name)
def test_scalar_and_vector_time_agree(traj):
    xs, vs = traj.evaluate(np.array([0.3, 0.9]))
    assert xs.shape == vs.shape == (2, traj.dim)
    for i, t in enumerate([0.3, 0.9]):
        x, v = traj.evaluate(t)
        assert x.shape == v.shape == (traj.dim,)
        np.testing.assert_array_equal(xs[i], x)
        np.testing.assert_array_equal(vs[i], v)


def test_unknown_trajectory_lists_registered():
    with pytest.raises(RegistryError, match="paper_circle"):
        get_trajectory_class("spiral")
    assert issubclass(RegistryError, KeyError)  # callers catching KeyError still do


def test_a_trajectory_name_already_taken_is_refused():
    before = dict(T._REGISTRY)

    class Impostor(Circle):
        name = "paper_circle"

    try:
        with pytest.raises(RegistryError, match="trajectory name 'paper_circle' is already taken"):
            register_trajectory(Impostor)
        assert before == T._REGISTRY and get_trajectory_class("paper_circle") is PaperCircle
        # registering the same class again is not a clash
        assert register_trajectory(PaperCircle) is PaperCircle
        assert before == T._REGISTRY and "circle3d" in registered_trajectories()
    finally:  # never leave the impostor registered
        T._REGISTRY.clear()
        T._REGISTRY.update(before)
