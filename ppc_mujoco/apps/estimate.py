"""The work a run or a sweep asks for, estimated from its file before anything runs: control
steps, physics steps, runs and the bytes its outputs will take, against stated limits and
the free space of the output folder (``check``). Over a limit the command is refused in one
line that says what it would take; ``--allow-large`` confirms it.

The limits: ``RUN_STEPS`` control steps for one run (10^9, about 500 GB of recordings at
every step) and ``RUN_PHYSICS`` physics steps (10^10); ``SWEEP_STEPS`` control steps and
``SWEEP_PHYSICS`` physics steps over all the runs of a sweep (10^11, 10^12); ``RUNS`` runs
in a sweep (10^9). The recordings take about ``MCAP_BYTES`` and ``RRD_BYTES`` per
recorded step and per (joint + task axis) (measured on the paper's two-link arm: 5.0 MB and
4.4 MB for 20,000 steps); a sweep's rows about ``ROW_BYTES`` each (CSV and Parquet).
"""

from __future__ import annotations

import math
import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from ..errors import ScenarioError
from ..simulation.prepare import ResolvedScenario
from ..spec.scenario import Scenario, control_steps

__all__ = ["Work", "of_run", "of_sweep_runs", "mean_steps", "check", "RUN_STEPS", "RUN_PHYSICS", "SWEEP_STEPS",
           "SWEEP_PHYSICS", "RUNS", "ALLOW"]

RUN_STEPS = 10**9
RUN_PHYSICS = 10**10
SWEEP_STEPS = 10**11
SWEEP_PHYSICS = 10**12
RUNS = 10**9
MCAP_BYTES = 64  # per recorded step and per joint or task axis
RRD_BYTES = 56
ROW_BYTES = 1200  # per sweep row: the CSV line and its Parquet share
#: The option that confirms work over the limits.
ALLOW = "--allow-large"


@dataclass(frozen=True)
class Work:
    """What a command would do: ``runs``, ``steps`` (control steps over all runs),
    ``physics`` (physics steps), ``output`` [bytes] into ``folder``; ``limit`` the control
    and physics steps allowed (``RUN_*`` or ``SWEEP_*``); ``key`` the key that sets the size."""

    runs: int
    steps: float
    physics: float
    output: float
    folder: Path
    limit: tuple[int, int]
    key: str

    def describe(self) -> str:
        runs = f"{_count(self.runs)} runs, " if self.runs != 1 else ""
        return (f"{runs}{_count(self.steps)} control steps ({_count(self.physics)} physics steps), "
                f"about {_bytes(self.output)} of output")


def _count(x: float) -> str:
    return f"{x:,.0f}" if x < 1e7 else f"{x:.3g}"


def _bytes(n: float) -> str:
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.1f} {unit}"
    return f"{n:.0f} bytes"


def _steps_of(s: Scenario | ResolvedScenario) -> tuple[float, float]:
    """(control steps, physics steps per control step); of a scenario whose timing comes from
    the model (not resolved yet), the control period is taken as given, else as MuJoCo's
    default 0.002 s."""
    timestep = s.timestep if s.timestep is not None else (s.control_period or 0.002)
    period = s.control_period if s.control_period is not None else timestep
    return control_steps(s.duration, period), max(1.0, round(period / timestep))


def of_run(s: ResolvedScenario, folder: Path, *, mcap: bool, rrd: bool) -> Work:
    steps, substeps = _steps_of(s)
    recorded = math.ceil(steps / max(1, s.record_every))
    width = len(s.joints) + len(s.task_axes)
    per_step = width * ((MCAP_BYTES if mcap else 0) + (RRD_BYTES if rrd else 0))
    return Work(1, steps, steps * substeps, recorded * per_step, folder, (RUN_STEPS, RUN_PHYSICS),
                "duration" if steps > RUN_STEPS or substeps == 1 else "timestep")


def mean_steps(sample: Sequence[Scenario]) -> tuple[float, float]:
    """The mean control steps and physics steps of the runs ``sample`` (those a sweep checks
    before it starts stand for all its runs)."""
    each = [_steps_of(s) for s in sample] or [(0.0, 1.0)]
    return sum(k for k, _ in each) / len(each), sum(k * m for k, m in each) / len(each)


def of_sweep_runs(n_runs: int, n: int, run_steps: tuple[float, float], folder: Path) -> Work:
    """A sweep of ``n_runs`` runs (``n`` at each grid point) of ``run_steps`` (``mean_steps``) each."""
    steps, physics = run_steps
    return Work(n_runs, n_runs * steps, n_runs * physics, n_runs * ROW_BYTES, folder, (SWEEP_STEPS, SWEEP_PHYSICS),
                "n" if n * n >= n_runs else "vary")


def free_space(folder: Path) -> Optional[int]:
    """Bytes free on the filesystem of ``folder`` (or of its nearest existing parent); None
    when unknown, or for a filesystem of no size (``/proc``, ``/sys``: nothing can be written
    there, which the write itself says in its own words)."""
    for p in (folder, *folder.resolve().parents):
        if p.is_dir():
            try:
                usage = shutil.disk_usage(p)
            except OSError:
                return None
            return usage.free if usage.total > 0 else None
    return None


def check(work: Work, path: object, *, allow: bool) -> None:
    """Raise ``ScenarioError`` (one line naming ``path`` and the key) if ``work`` is over its
    limits or the free space of its folder, unless ``allow``."""
    if allow:
        return
    free = free_space(work.folder)
    over = []
    if work.runs > RUNS:
        over.append(f"more than the {_count(RUNS)} runs a sweep may have")
    what = "a run" if work.runs == 1 else "a sweep"
    if work.steps > work.limit[0]:
        over.append(f"more than the {work.limit[0]:.0e} control steps {what} may take")
    elif work.physics > work.limit[1]:
        over.append(f"more than the {work.limit[1]:.0e} physics steps {what} may take")
    if free is not None and work.output > free:
        over.append(f"more than the {_bytes(free)} free in {work.folder}")
    if over:
        raise ScenarioError(f"this asks for {work.describe()}: {'; '.join(over)} (give {ALLOW} to run it anyway)",
                            path=str(path), key=work.key)
