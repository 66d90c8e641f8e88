"""The measurement model (``sensing:``): seeded noise, latency, held samples, dropouts,
on its own and inside real runs."""

import numpy as np
import pytest

from ppc_mujoco.engines import simulate
from ppc_mujoco.errors import ScenarioError
from ppc_mujoco.sensing import Camera, Encoder, SensingSpec
from ppc_mujoco.variants import variant

from .conftest import SCENARIOS

PAPER = SCENARIOS / "paper.yaml"


def spec(**kw):
    base = dict(seed=0, x_noise=np.zeros(2), q_noise=np.zeros(2))
    base.update(kw)
    return SensingSpec(**base)


def signal(n=300):
    t = np.arange(n) * 1e-3
    return np.stack([np.sin(7 * t), np.cos(3 * t)], axis=-1)


def run_camera(cam, xs):
    cam.reset()
    return np.array([cam.measure(k, x) for k, x in enumerate(xs)])


def test_noise_with_a_seed_is_reproducible_and_another_seed_differs():
    xs = signal()
    s = spec(x_noise=np.array([1e-3, 2e-3]))
    a = run_camera(Camera(s, seed=7), xs)
    b = run_camera(Camera(s, seed=7), xs)
    c = run_camera(Camera(s, seed=8), xs)
    np.testing.assert_array_equal(a, b)
    assert np.all(a != c)
    # reset() restarts the streams
    cam = Camera(s, seed=7)
    run_camera(cam, xs)
    np.testing.assert_array_equal(run_camera(cam, xs), a)
    # the noise has the requested standard deviation per axis
    np.testing.assert_allclose((a - xs).std(axis=0), [1e-3, 2e-3], rtol=0.15)


@pytest.mark.parametrize("d", [0, 1, 5, 17])
def test_latency_of_d_steps_shifts_the_measurement_by_exactly_d_steps(d):
    xs = signal()
    meas = run_camera(Camera(spec(latency_steps=d)), xs)
    np.testing.assert_array_equal(meas[d:], xs[: len(xs) - d])
    np.testing.assert_array_equal(meas[:d], np.repeat(xs[:1], d, axis=0))  # at rest before t = 0


@pytest.mark.parametrize("s,d", [(4, 0), (10, 3), (7, 7)])
def test_held_camera_sample_is_constant_between_samples(s, d):
    xs = signal()
    meas = run_camera(Camera(spec(sample_steps=s, latency_steps=d)), xs)
    for k in range(len(xs)):
        j = max(k - d, 0) // s * s  # latest sample delivered by step k
        np.testing.assert_array_equal(meas[k], xs[j])
    changes = np.flatnonzero(np.any(np.diff(meas, axis=0) != 0, axis=1)) + 1
    assert np.all((changes - d) % s == 0)


def test_dropout_holds_the_previous_value():
    xs = signal(4000)
    meas = run_camera(Camera(spec(dropout=0.3), seed=3), xs)
    fresh = np.all(meas == xs, axis=1)
    assert fresh[0]
    assert 0.25 < 1 - fresh.mean() < 0.35
    for k in np.flatnonzero(~fresh):
        np.testing.assert_array_equal(meas[k], meas[k - 1])


def test_batch_rows_with_their_own_seeds_equal_single_runs():
    xs = signal(100)
    s = spec(x_noise=np.array([1e-3, 1e-3]), dropout=0.2, sample_steps=2, latency_steps=3)
    batch = run_camera(Camera(s, seed=[4, 5]), np.stack([xs, xs + 1], axis=1))  # (N, B=2, m)
    np.testing.assert_array_equal(batch[:, 0], run_camera(Camera(s, seed=4), xs))
    np.testing.assert_array_equal(batch[:, 1], run_camera(Camera(s, seed=5), xs + 1))


def test_encoder_noise():
    e = Encoder(spec(q_noise=np.array([1e-4, 0.0])), seed=1)
    q = np.array([[0.1, 0.2]] * 2000)
    meas = np.array([e.measure(k, qk) for k, qk in enumerate(q)])
    assert np.all(meas[:, 1] == 0.2)
    assert meas[:, 0].std() == pytest.approx(1e-4, rel=0.1)


# --- inside a run -----------------------------------------------------------

def short(**overrides):
    return variant(PAPER, {"duration": 1.0, **overrides})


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


@pytest.mark.parametrize("engine", ["mujoco", "kinematic"])
def test_run_latency_shifts_measured_x_by_d_steps(engine):
    d = 4
    r = simulate(short(**{"sensing.camera.latency": d * 1e-3, "engine": engine}))
    x, x_true = r.log.column("x"), r.log.column("x_true")
    np.testing.assert_array_equal(x[d:], x_true[:-d])
    assert r.scenario.sensing.latency_steps == d


def test_run_camera_sample_held_between_samples():
    r = simulate(short(**{"sensing.camera.sample_period": 0.01}))
    x, x_true = r.log.column("x"), r.log.column("x_true")
    blocks = x.reshape(-1, 10, 2)
    assert np.all(blocks == blocks[:, :1])
    np.testing.assert_array_equal(blocks[:, 0], x_true[::10])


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
    assert str(exc.value).startswith(f"{PAPER}: ")
    assert message in str(exc.value)
