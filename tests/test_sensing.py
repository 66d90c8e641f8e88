"""The measurement model (``sensing:``): seeded noise, latency, held samples, dropouts,
encoder noise. It is implemented once, in the compiled loop, so every property is checked
on real runs: the measured ``x`` / ``q`` the controller saw against the true ``x_true`` /
``q_true`` logged beside them, under both engines."""

import numpy as np
import pytest

from ppc_mujoco.errors import ScenarioError
from ppc_mujoco.simulation.engine import Batch, simulate
from ppc_mujoco.simulation.prepare import prepare
from ppc_mujoco.spec.variants import variant

from .conftest import SCENARIOS

PAPER = SCENARIOS / "paper.yaml"
T = 1e-3  # control period of the paper scenario [s]
ENGINES = ["mujoco", "kinematic"]


def short(duration=1.0, **overrides):
    return variant(PAPER, {"duration": duration, **overrides})


def measured(duration=1.0, engine="kinematic", **sensing):
    """A short run with ``sensing.<key>: value`` overrides; ``(x, x_true, result)``."""
    r = simulate(short(duration, engine=engine, **{f"sensing.{k}": v for k, v in sensing.items()}))
    assert r.log.count == round(duration / T)
    return r.log.column("x"), r.log.column("x_true"), r


# --- noise -------------------------------------------------------------------

@pytest.mark.parametrize("engine", ENGINES)
def test_noise_with_a_seed_is_reproducible_and_another_seed_differs(engine):
    noise = [1e-3, 2e-3]
    a, a_true, _ = measured(2.0, engine, seed=7, **{"camera.noise": noise})
    b, b_true, _ = measured(2.0, engine, seed=7, **{"camera.noise": noise})
    c, _, _ = measured(2.0, engine, seed=8, **{"camera.noise": noise})
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a_true, b_true)
    assert np.all(a != c)
    # the noise has the requested standard deviation per axis
    np.testing.assert_allclose((a - a_true).std(axis=0), noise, rtol=0.15)
    # and no bias
    assert np.all(np.abs((a - a_true).mean(axis=0)) < 4 * np.array(noise) / np.sqrt(len(a)))


def test_batch_rows_with_their_own_seeds_equal_single_runs():
    # A batch of two runs with their own seeds (as a sweep runs them) measures exactly what
    # each one measures alone.
    over = {"sensing.camera.noise": 1e-3, "sensing.camera.dropout": 0.2, "sensing.camera.sample_period": 2 * T,
            "sensing.camera.latency": 3 * T, "sensing.encoder.noise": 1e-4}
    scenarios = [short(0.5, **over, **{"sensing.seed": seed}) for seed in (4, 5)]
    together = Batch([prepare(s) for s in scenarios], threads=2, recorded=[0, 1]).run(keep_log=[0, 1])
    for s, r in zip(scenarios, together):
        alone = simulate(s)
        for f in ("x", "q", "x_true", "u", "e_true"):
            np.testing.assert_array_equal(r.log.column(f), alone.log.column(f), err_msg=f)
    assert np.any(together[0].log.column("x") != together[1].log.column("x"))


# --- latency and held samples ------------------------------------------------

@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("d", [0, 1, 5, 17])
def test_latency_of_d_steps_shifts_the_measurement_by_exactly_d_steps(engine, d):
    x, x_true, r = measured(0.3, engine, **{"camera.latency": d * T})
    # x[k] = x_true[max(k - d, 0)]: before the first delivery, the arm at rest at x(0)
    k = np.arange(len(x))
    np.testing.assert_array_equal(x, x_true[np.maximum(k - d, 0)])
    if d:
        assert r.scenario.sensing.latency_steps == d
        assert np.any(x != x_true)  # the run moved: the shift means something
    else:
        assert r.scenario.sensing is None  # an ideal camera: the controller sees the truth


def test_latency_in_steps_equals_latency_in_seconds():
    a, _, _ = measured(0.3, **{"camera.latency": 4 * T})
    b, _, _ = measured(0.3, **{"camera.latency_steps": 4})
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("s,d", [(4, 0), (10, 3), (7, 7)])
def test_held_camera_sample_is_constant_between_samples(engine, s, d):
    x, x_true, r = measured(0.3, engine, **{"camera.sample_period": s * T, "camera.latency_steps": d})
    assert r.scenario.sensing.sample_steps == s
    for k in range(len(x)):
        j = max(k - d, 0) // s * s  # latest sample delivered by step k
        np.testing.assert_array_equal(x[k], x_true[j])
    changes = np.flatnonzero(np.any(np.diff(x, axis=0) != 0, axis=1)) + 1
    assert len(changes) > 10
    assert np.all((changes - d) % s == 0)


def test_run_camera_sample_held_between_samples():
    x, x_true, _ = measured(1.0, "mujoco", **{"camera.sample_period": 0.01})
    blocks = x.reshape(-1, 10, 2)
    assert np.all(blocks == blocks[:, :1])
    np.testing.assert_array_equal(blocks[:, 0], x_true[::10])


# --- dropouts ----------------------------------------------------------------

@pytest.mark.parametrize("engine", ENGINES)
def test_dropout_holds_the_previous_value(engine):
    x, x_true, _ = measured(4.0, engine, seed=3, **{"camera.dropout": 0.3})
    fresh = np.all(x == x_true, axis=1)
    assert fresh[0]
    assert 0.25 < 1 - fresh[1:].mean() < 0.35
    lost = np.flatnonzero(~fresh)
    assert len(lost)
    for k in lost:
        np.testing.assert_array_equal(x[k], x[k - 1])
    # a lost sample is never delivered late: x is the truth at the last step whose sample arrived
    last = np.maximum.accumulate(np.where(fresh, np.arange(len(x)), 0))
    np.testing.assert_array_equal(x, x_true[last])


def test_dropouts_do_not_change_the_noise_draws_of_the_other_streams():
    # Three streams spawned from the seed: turning dropouts on leaves the encoder's draws alone.
    q_noise = [1e-4, 2e-4]
    a = simulate(short(0.5, **{"sensing.seed": 9, "sensing.encoder.noise": q_noise}))
    b = simulate(short(0.5, **{"sensing.seed": 9, "sensing.encoder.noise": q_noise, "sensing.camera.dropout": 0.5}))
    noise_a = a.log.column("q") - a.log.column("q_true")
    noise_b = b.log.column("q") - b.log.column("q_true")
    np.testing.assert_allclose(noise_a, noise_b, rtol=0, atol=1e-15)


# --- encoder -----------------------------------------------------------------

@pytest.mark.parametrize("engine", ENGINES)
def test_encoder_noise(engine):
    r = simulate(short(2.0, engine=engine, **{"sensing.seed": 1, "sensing.encoder.noise": [1e-4, 0.0]}))
    q, q_true = r.log.column("q"), r.log.column("q_true")
    np.testing.assert_array_equal(q[:, 1], q_true[:, 1])
    assert (q - q_true)[:, 0].std() == pytest.approx(1e-4, rel=0.1)
    # the encoder has no effect on the camera
    np.testing.assert_array_equal(r.log.column("x"), r.log.column("x_true"))


# --- inside a run ------------------------------------------------------------

@pytest.fixture(scope="module")
def noisy_runs():
    sc = short(**{"sensing.seed": 11, "sensing.camera.noise": 5e-4, "sensing.encoder.noise": 1e-4})
    other = short(**{"sensing.seed": 12, "sensing.camera.noise": 5e-4, "sensing.encoder.noise": 1e-4})
    return simulate(sc), simulate(sc), simulate(other)


def test_run_with_seeded_noise_is_reproducible(noisy_runs):
    a, b, c = noisy_runs
    for f in ("x", "q", "u", "e_true"):
        np.testing.assert_array_equal(a.log.column(f), b.log.column(f))
    assert np.any(a.log.column("x") != c.log.column("x"))
    # the controller saw x_d - x_measured; the plant's error is logged beside it
    log = a.log
    np.testing.assert_array_equal(log.column("e"), log.column("x_d") - log.column("x"))
    np.testing.assert_array_equal(log.column("e_true"), log.column("x_d") - log.column("x_true"))
    assert 3e-4 < np.std(log.column("x") - log.column("x_true")) < 7e-4


@pytest.mark.parametrize("key,value,message", [
    ("sensing.camera.latency", 0.0025, "sensing.camera.latency: 0.0025 s is not a whole multiple of control_period"),
    ("sensing.camera.sample_period", 0.0015, "sensing.camera.sample_period:"),
    ("sensing.camera.noise", [1e-3, 1e-3, 1e-3], "sensing.camera.noise: 3 values for 2"),
    ("sensing.camera.dropout", 1.5, "sensing.camera.dropout:"),
    ("sensing.camera.blur", 1, "sensing.camera.blur: unknown key"),
    ("sensing.encoder.noise", -1.0, "sensing.encoder:"),
])
def test_bad_sensing_is_reported_with_file_and_key(key, value, message):
    with pytest.raises(ScenarioError) as exc:
        short(**{key: value})
    # the problem is the override's, not the base file's (variant blames it)
    assert str(exc.value).startswith(f"{PAPER}, overrides: ") and f"(the override {key!r}" in str(exc.value)
    assert message in str(exc.value)
