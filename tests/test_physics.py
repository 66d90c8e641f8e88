"""Servo and plant overrides (``physics:``): each one changes the compiled model as
specified (read back from MjModel) and changes the run in the expected direction."""

import numpy as np
import pytest

from ppc_mujoco.arm.model import load_arm
from ppc_mujoco.errors import ScenarioError
from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.simulation.prepare import prepare
from ppc_mujoco.spec.variants import variant

from .conftest import SCENARIOS

PAPER = SCENARIOS / "paper.yaml"
DURATION = 2.0


def short(**overrides):
    return variant(PAPER, {"duration": DURATION, **overrides})


def model_of(**physics):
    return load_arm(short(**{f"physics.{k}": v for k, v in physics.items()})).model


def test_overrides_read_back_from_the_compiled_model():
    base = load_arm(short()).model
    m = model_of(kv=[300.0, 90.0])
    np.testing.assert_array_equal(m.actuator_gainprm[:, 0], [300, 90])
    np.testing.assert_array_equal(m.actuator_biasprm[:, 2], [-300, -90])
    m = model_of(kv=50.0)
    np.testing.assert_array_equal(m.actuator_gainprm[:, 0], [50, 50])
    m = model_of(forcerange=[-2.0, 3.0])
    np.testing.assert_array_equal(m.actuator_forcerange, [[-2, 3], [-2, 3]])
    assert m.actuator_forcelimited.all() and not base.actuator_forcelimited.any()
    m = model_of(ctrlrange=[[-1.0, 1.0], [-0.5, 0.5]])
    np.testing.assert_array_equal(m.actuator_ctrlrange, [[-1, 1], [-0.5, 0.5]])
    assert m.actuator_ctrllimited.all()
    m = model_of(damping=[0.5, 0.25], frictionloss=0.1)
    np.testing.assert_array_equal(m.dof_damping, [0.5, 0.25])
    np.testing.assert_array_equal(m.dof_frictionloss, [0.1, 0.1])
    m = model_of(masses={"link1": 2.4, "link2": 0.3})
    np.testing.assert_allclose(m.body_mass[1:], [2.4, 0.3])
    # the inertia keeps its shape and scales with the mass
    np.testing.assert_allclose(m.body_inertia[1], 2 * base.body_inertia[1], rtol=1e-12)
    m = model_of(command_delay=0.003)
    np.testing.assert_array_equal(m.actuator_delay, [0.003, 0.003])
    np.testing.assert_array_equal(m.actuator_history[:, 0], [3, 3])
    # nothing else moved: same sizes, same link lengths
    assert (m.nbody, m.njnt, m.nu) == (base.nbody, base.njnt, base.nu)
    np.testing.assert_array_equal(m.body_pos, base.body_pos)


@pytest.mark.parametrize("physics,key,message", [
    ({"kv": [1.0, 2.0, 3.0]}, "physics.kv", "3 values for 2 joints"),
    ({"kv": -1.0}, "physics.kv", "must be positive"),
    ({"forcerange": [3.0, -3.0]}, "physics.forcerange", "lo < hi"),
    ({"masses": {"link9": 1.0}}, "physics.masses.link9", "no body 'link9'"),
    ({"command_delay": 0.0005}, "physics.command_delay", "not a whole multiple of timestep"),
    ({"stiffness": 1.0}, "physics.stiffness", "unknown key"),
])
def test_bad_physics_is_reported_with_file_and_key(physics, key, message):
    with pytest.raises(ScenarioError) as exc:
        prepare(short(**{f"physics.{k}": v for k, v in physics.items()}))
    text = str(exc.value)
    # a value the scenario schema refuses is the override's (variant blames it); a name the model
    # lacks is found when the model is compiled (prepare), against the scenario
    assert text.startswith((f"{PAPER}: {key}", f"{PAPER}, overrides: {key}")) and message in text, text


@pytest.fixture(scope="module")
def ideal():
    return simulate(short(engine="kinematic")).log.column("e")


def gap(ideal, **physics):
    r = simulate(short(**{f"physics.{k}": v for k, v in physics.items()}))
    assert r.success
    return np.abs(r.log.column("e") - ideal).max(), r


@pytest.fixture(scope="module")
def nominal_gap(ideal):
    return gap(ideal)[0]


@pytest.mark.parametrize("physics", [
    {"kv": [100.0, 30.0]},
    {"damping": [20.0, 10.0]},
    {"frictionloss": [5.0, 2.0]},
    {"masses": {"link1": 24.0, "link2": 12.0}},
    {"command_delay": 0.005},
    {"ctrlrange": [-0.3, 0.3]},
    {"forcerange": [-1.0, 1.0]},
])
def test_each_override_moves_the_run_away_from_the_ideal_one(ideal, nominal_gap, physics):
    g, _ = gap(ideal, **physics)
    assert g > 3 * nominal_gap, (g, nominal_gap)


def test_softer_servo_gives_a_larger_gap(ideal):
    gaps = [gap(ideal, kv=[2000.0 * s, 600.0 * s])[0] for s in (1.0, 0.2, 0.05)]
    assert gaps[0] < gaps[1] < gaps[2], gaps


def test_torque_limit_is_never_exceeded_in_the_logged_tau(ideal):
    free = simulate(short()).log.column("tau_servo")
    limit = 0.5 * np.abs(free).max()
    _, r = gap(ideal, forcerange=[-limit, limit])
    tau = r.log.column("tau_servo")
    assert np.all(np.isfinite(tau))
    assert np.abs(tau).max() <= limit
    assert np.isclose(np.abs(tau).max(), limit)  # the limit was reached: the test means something


def test_tau_is_the_velocity_servo_force_and_the_command_delay_is_exact():
    d = 3
    r = simulate(short(**{"physics.command_delay": d * 1e-3}))
    log = r.log
    kv = np.array([2000.0, 600.0])
    u, qdot, tau = log.column("u"), log.column("qdot"), log.column("tau_servo")
    # the servo applies the command of d steps before: tau = kv (u[k-d] - qdot[k])
    np.testing.assert_allclose(tau[d:], kv * (u[:-d] - qdot[d:]), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(tau[:d], kv * (0.0 - qdot[:d]), atol=1e-9)  # nothing commanded before t = 0
    # the kinematic engine has no servo force
    assert (simulate(short(engine="kinematic", duration=0.1)).log.column("tau_servo") == 0).all()
