"""What the controller measures (the scenario's ``sensing:`` block): a deterministic,
seeded model of the camera that measures ``x`` and of the joint encoders that measure ``q``.
This module holds the block's schema and its numbers (``SensingSpec``); the engine's loop
applies it (``ppc_mujoco.simulation.loop``, noise drawn by ``ppc_mujoco.simulation.sensing``), and the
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
one on does not change the others' draws), drawn in blocks by NumPy (not by compiled
code), so the measurements depend on the seed alone. The same seed gives the same
measurements.

MuJoCo has its own sensor ``delay`` and ``interval`` (history buffers, MuJoCo ≥ 3.3) and
actuator ``delay``. The command latency uses the actuator's (``physics.command_delay``);
the camera is modelled here because it must act on the kinematic engine too, counts in
control steps, and carries noise and dropouts, which MuJoCo does not add.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..errors import ScenarioError

__all__ = ["CameraFile", "EncoderFile", "SensingFile", "SensingSpec", "resolve_sensing"]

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
