"""Statistics of many runs."""

from __future__ import annotations

import math
from collections.abc import Sequence

__all__ = ["wilson_interval", "exact_mcnemar", "holm"]

Z95 = 1.959963984540054


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of the proportion ``k / n`` (95 % by default); ``(0, 1)`` for ``n = 0``."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def exact_mcnemar(b: int, c: int) -> float:
    """Two-sided exact McNemar p-value of paired binary outcomes from the discordant pairs
    ``b`` (only the first broke) and ``c`` (only the second): the binomial test of
    ``b`` of ``b + c`` against 1/2 (1 with no discordant pair). The sign test of paired
    differences is the same test (``b`` higher, ``c`` lower)."""
    n = b + c
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(min(b, c) + 1)) / 2**n
    return min(1.0, 2.0 * tail)


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values (family-wise error control for a set of tests), in
    the order given: the i-th smallest p times ``m − i``, made monotone, capped at 1."""
    m = len(pvalues)
    order = sorted(range(m), key=lambda i: pvalues[i])
    out = [0.0] * m
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * pvalues[i]))
        out[i] = running
    return out
