"""Statistics of many runs."""

from __future__ import annotations

import math
from collections.abc import Sequence

__all__ = ["wilson_interval", "exact_mcnemar", "holm", "kaplan_meier"]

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


def kaplan_meier(times: Sequence[float], events: Sequence[bool], at: Sequence[float],
                 z: float = Z95) -> list[tuple[float, float, float]]:
    """Kaplan–Meier survival ``S(t)`` at each time of ``at``, with a 95 % interval (Greenwood's
    variance on the log(−log S) scale), from ``times`` (of the event, or of the censoring) and
    ``events`` (True: the event happened at that time; False: censored there, still alive).
    An event and a censoring at the same time: the event first. ``(S, lower, upper)`` per time;
    an interval at S = 1 or S = 0 is the point itself."""
    pairs = sorted(zip(times, events), key=lambda p: (p[0], not p[1]))
    at_risk = len(pairs)
    s, greenwood = 1.0, 0.0
    steps: list[tuple[float, float, float]] = []  # (time, S after it, Greenwood sum)
    i = 0
    while i < len(pairs):
        t = pairs[i][0]
        died = sum(1 for tt, e in pairs[i:] if tt == t and e)
        left = sum(1 for tt, _ in pairs[i:] if tt == t)
        if died:
            s *= 1.0 - died / at_risk
            greenwood += died / (at_risk * (at_risk - died)) if at_risk > died else math.inf
            steps.append((t, s, greenwood))
        at_risk -= left
        i += left
    out = []
    for t in at:
        s_t, g_t = 1.0, 0.0
        for time, s_i, g_i in steps:
            if time > t:
                break
            s_t, g_t = s_i, g_i
        if s_t in (0.0, 1.0) or math.isinf(g_t):
            out.append((s_t, s_t, s_t))
            continue
        half = z * math.sqrt(g_t) / abs(math.log(s_t))
        lo, hi = s_t ** math.exp(half), s_t ** math.exp(-half)
        out.append((s_t, lo, hi))
    return out
