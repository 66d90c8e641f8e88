"""The measurement model's random draws: per run, three ``numpy.random.Generator`` streams
spawned from the scenario's ``sensing.seed`` (camera noise, dropouts, encoder noise, so
that turning one on does not change the others' draws), drawn with NumPy a block at a
time for the steps where the loop uses them (a camera sample every ``sample`` steps; a
dropout for each sample after the first; encoder noise every step). The compiled loop only
scales and applies them, so the measurements depend on the seed alone, not on the compiler.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Optional

import numpy as np

from ..spec.sensing import SensingSpec

__all__ = ["SensingStreams"]

_CAMERA, _DROPOUT, _ENCODER = 0, 1, 2


class SensingStreams:
    """The generators of the runs of a batch (None for a run without sensing)."""

    def __init__(self, specs: Sequence[Optional[SensingSpec]]):
        self.specs = list(specs)
        self.gens = [None if s is None else [np.random.default_rng(g) for g in np.random.SeedSequence(s.seed).spawn(3)]
                     for s in self.specs]

    def draw(self, k0: int, block: int, camera: np.ndarray, dropout: np.ndarray, encoder: np.ndarray) -> None:
        """Fill the rows of ``camera (B, block, m)``, ``dropout (B, block)`` and
        ``encoder (B, block, n)`` for the steps ``k0 .. k0 + block - 1``."""
        k = np.arange(k0, k0 + block)
        for b, (spec, gens) in enumerate(zip(self.specs, self.gens)):
            if spec is None or gens is None:
                continue
            taken = np.flatnonzero(k % spec.sample_steps == 0)
            camera[b, taken] = gens[_CAMERA].standard_normal((len(taken), camera.shape[2]))
            later = taken[k[taken] > 0]
            dropout[b, later] = gens[_DROPOUT].random(len(later))
            encoder[b] = gens[_ENCODER].standard_normal((block, encoder.shape[2]))
