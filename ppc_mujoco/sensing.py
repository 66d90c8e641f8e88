"""What the controller measures (the scenario's ``sensing:`` block): a deterministic,
seeded model of the camera that measures ``x`` and of the joint encoders that measure ``q``.

The engine reads the true site position and joint angles at control step ``k`` and
passes them through ``Camera.measure(k, x_true)`` and ``Encoder.measure(k, q_true)``; the
controller sees only what comes out (``e = x_d − x_measured``).

Camera, in control steps of period T (all off by default):

* ``sample_period`` [s] (a whole multiple of T, ``s = sample_period / T`` steps): the
  camera takes a sample at steps ``k = 0, s, 2s, ...``; between deliveries the last
  delivered sample is held (zero-order hold);
* ``noise`` [m]: each sample is ``x_true + N(0, noise²)`` per axis;
* ``latency`` [s] or ``latency_steps`` (``d`` steps, a whole multiple of T): the sample
  taken at step ``j`` is delivered at step ``j + d``; before the first delivery the
  measurement is the sample taken at ``k = 0`` (the arm was at rest at ``x(0)`` before
  the run), so with no noise ``x_measured[k] = x_true[max(k − d, 0)]`` exactly;
* ``dropout`` [-]: probability that a sample (other than the first) is lost; a lost
  sample is never delivered and the previous measurement is held.

Encoder: ``q_measured = q_true + N(0, noise²)`` every control step (no latency).

Randomness comes from ``numpy.random.Generator`` streams spawned from the scenario's
``seed`` (one for camera noise, one for dropouts, one for encoder noise, so that turning
one on does not change the others' draws). The same seed gives the same measurements;
``reset()`` starts the streams again. ``measure`` accepts a leading batch axis:
``x_true (..., m)``; with ``seed`` a sequence of B ints each batch row ``b`` has its own
streams and equals a single run with ``seed[b]``.

MuJoCo has its own sensor ``delay`` and ``interval`` (history buffers, MuJoCo ≥ 3.3) and
actuator ``delay``. The command latency uses the actuator's (``physics.command_delay``);
the camera is modelled here because it must act on the kinematic engine too, counts in
control steps, and carries noise and dropouts, which MuJoCo does not add.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Optional, Sequence, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from .errors import ScenarioError

__all__ = ["CameraFile", "EncoderFile", "SensingFile", "SensingSpec", "Camera", "Encoder", "Measurement", "resolve_sensing"]

PerAxis = Union[float, list[float]]


def _vec(v) -> list[float]:
    return [float(x) for x in v] if isinstance(v, list) else [float(v)]


class _Strict(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class CameraFile(_Strict):
    noise: PerAxis = Field(0.0, description="standard deviation of each sample, per task axis [m]")
    latency: Optional[float] = Field(None, ge=0, description="delivery delay [s], a multiple of control_period")
    latency_steps: Optional[int] = Field(None, ge=0, description="delivery delay in control steps")
    sample_period: Optional[float] = Field(None, gt=0, description="time between samples [s], a multiple of control_period")
    dropout: float = Field(0.0, ge=0, lt=1, description="probability that a sample is lost (the last one is held)")

    @model_validator(mode="after")
    def _check(self):
        if self.latency is not None and self.latency_steps is not None:
            raise ValueError("give latency [s] or latency_steps, not both")
        for v in _vec(self.noise):
            if v < 0:
                raise ValueError(f"noise must be >= 0, got {v}")
        return self


class EncoderFile(_Strict):
    noise: PerAxis = Field(0.0, description="standard deviation per joint [rad]")

    @model_validator(mode="after")
    def _check(self):
        for v in _vec(self.noise):
            if v < 0:
                raise ValueError(f"noise must be >= 0, got {v}")
        return self


class SensingFile(_Strict):
    """The ``sensing:`` block of a scenario."""

    seed: int = Field(0, ge=0, description="seed of the measurement noise and dropouts")
    camera: CameraFile = CameraFile()
    encoder: EncoderFile = EncoderFile()


@dataclass(frozen=True)
class SensingSpec:
    """The measurement model in numbers.

    Attributes:
      seed: stream seed.
      x_noise: ``(m,)`` camera noise std [m]; ``q_noise``: ``(n,)`` encoder noise std [rad].
      latency_steps: ``d`` [control steps]; sample_steps: ``s`` [control steps] (1: every step).
      dropout: probability of losing a sample.
    """

    seed: int
    x_noise: np.ndarray
    q_noise: np.ndarray
    latency_steps: int = 0
    sample_steps: int = 1
    dropout: float = 0.0

    @property
    def camera_ideal(self) -> bool:
        return not np.any(self.x_noise) and self.latency_steps == 0 and self.sample_steps == 1 and self.dropout == 0

    @property
    def ideal(self) -> bool:
        """True when the controller sees the true ``x`` and ``q``."""
        return self.camera_ideal and not np.any(self.q_noise)

    def metadata(self) -> dict:
        return {
            "seed": self.seed, "camera_noise": self.x_noise.tolist(), "latency_steps": self.latency_steps,
            "sample_steps": self.sample_steps, "dropout": self.dropout, "encoder_noise": self.q_noise.tolist(),
        }

    def camera(self, seed: Union[int, Sequence[int], None] = None) -> "Camera":
        return Camera(self, seed=self.seed if seed is None else seed)

    def encoder(self, seed: Union[int, Sequence[int], None] = None) -> "Encoder":
        return Encoder(self, seed=self.seed if seed is None else seed)


def _whole_steps(value: float, period: float, src, key) -> int:
    steps = value / period
    if abs(steps - round(steps)) > 1e-6:
        raise ScenarioError(f"{value:g} s is not a whole multiple of control_period ({period:g} s)", path=src, key=key)
    return int(round(steps))


def _per(v, size: int, src, key) -> np.ndarray:
    vals = _vec(v)
    if len(vals) == 1:
        vals = vals * size
    if len(vals) != size:
        raise ScenarioError(f"{len(vals)} values for {size} (give one, or one each)", path=src, key=key)
    return np.asarray(vals, dtype=float)


def resolve_sensing(f: SensingFile, *, control_period: float, m: int, n: int, src: Optional[str] = None) -> SensingSpec:
    """Check the block against the scenario (sizes, multiples of T) and turn it into numbers."""
    cam = f.camera
    if cam.latency_steps is not None:
        d = cam.latency_steps
    elif cam.latency is not None:
        d = _whole_steps(cam.latency, control_period, src, "sensing.camera.latency")
    else:
        d = 0
    s = 1
    if cam.sample_period is not None:
        s = _whole_steps(cam.sample_period, control_period, src, "sensing.camera.sample_period")
        if s < 1:
            raise ScenarioError(f"must be at least control_period ({control_period:g} s)", path=src, key="sensing.camera.sample_period")
    return SensingSpec(
        seed=f.seed,
        x_noise=_per(cam.noise, m, src, "sensing.camera.noise"),
        q_noise=_per(f.encoder.noise, n, src, "sensing.encoder.noise"),
        latency_steps=d,
        sample_steps=s,
        dropout=cam.dropout,
    )


class _Streams:
    """One generator per batch row (a sequence of seeds) or one for all (an int)."""

    def __init__(self, seed, which: int):
        self.seed = seed
        self.which = which
        self.reset()

    def reset(self) -> None:
        seeds = [self.seed] if np.isscalar(self.seed) else list(self.seed)
        self.per_row = not np.isscalar(self.seed)
        self.gens = [np.random.default_rng(np.random.SeedSequence(int(s)).spawn(3)[self.which]) for s in seeds]

    def normal(self, shape) -> np.ndarray:
        if not self.per_row:
            return self.gens[0].standard_normal(shape)
        return np.stack([g.standard_normal(shape[1:]) for g in self.gens]) if shape[0] == len(self.gens) else self._bad(shape)

    def uniform(self, shape) -> np.ndarray:
        if not self.per_row:
            return self.gens[0].random(shape)
        return np.stack([g.random(shape[1:]) for g in self.gens]) if shape[0] == len(self.gens) else self._bad(shape)

    def _bad(self, shape):
        raise ValueError(f"leading batch axis must be {len(self.gens)} (one row per seed), got shape {shape}")


_NOISE, _DROPOUT, _ENCODER = 0, 1, 2


class Camera:
    """The camera measuring ``x``: noise, latency, a slower sample rate, dropouts.

    Call ``measure(k, x_true)`` once per control step, ``k = 0, 1, 2, ...`` in order.
    """

    def __init__(self, spec: SensingSpec, *, seed: Union[int, Sequence[int]] = 0):
        self.spec = spec
        self._noise = _Streams(seed, _NOISE)
        self._drop = _Streams(seed, _DROPOUT)
        self.reset()

    def reset(self) -> None:
        self._noise.reset()
        self._drop.reset()
        self._pending: deque = deque()
        self._held: Optional[np.ndarray] = None
        self._next = 0

    def measure(self, k: int, x_true: np.ndarray) -> np.ndarray:
        """The measured position ``(..., m)`` [m] at control step ``k`` from the true one."""
        if k != self._next:
            raise ValueError(f"measure must be called at k = 0, 1, 2, ... in order: expected {self._next}, got {k}")
        self._next += 1
        spec = self.spec
        x_true = np.asarray(x_true, dtype=float)
        if k % spec.sample_steps == 0:
            sample = x_true + spec.x_noise * self._noise.normal(x_true.shape)
            lost = (self._drop.uniform(x_true.shape[:-1]) < spec.dropout) if k > 0 else np.zeros(x_true.shape[:-1], bool)
            self._pending.append((k, sample, lost))
            if self._held is None:  # before any delivery: the sample of the arm at rest at x(0)
                self._held = sample
        while self._pending and self._pending[0][0] + spec.latency_steps <= k:
            _, sample, lost = self._pending.popleft()
            self._held = np.where(np.asarray(lost)[..., None], self._held, sample)
        return self._held.copy()


class Encoder:
    """Joint encoders measuring ``q``: ``q_true + N(0, noise²)`` every step."""

    def __init__(self, spec: SensingSpec, *, seed: Union[int, Sequence[int]] = 0):
        self.spec = spec
        self._noise = _Streams(seed, _ENCODER)

    def reset(self) -> None:
        self._noise.reset()

    def measure(self, k: int, q_true: np.ndarray) -> np.ndarray:
        """Measured joint angles ``(..., n)`` [rad] at control step ``k``."""
        q_true = np.asarray(q_true, dtype=float)
        return q_true + self.spec.q_noise * self._noise.normal(q_true.shape)


class Measurement:
    """Camera and encoders together, for an engine: ``measure(k, q_true, x_true) -> (q, x)``.

    ``spec = None`` (no ``sensing:`` block, or one that changes nothing) is the identity.
    """

    def __init__(self, spec: Optional[SensingSpec], *, seed: Union[int, Sequence[int], None] = None):
        self.spec = spec
        self.camera = spec.camera(seed) if spec is not None else None
        self.encoder = spec.encoder(seed) if spec is not None else None

    def reset(self) -> None:
        if self.spec is not None:
            self.camera.reset()
            self.encoder.reset()

    def measure(self, k: int, q_true: np.ndarray, x_true: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(q, x)`` as the controller sees them at step ``k`` (copies of the inputs when ideal)."""
        if self.spec is None:
            return q_true, x_true
        return self.encoder.measure(k, q_true), self.camera.measure(k, x_true)
