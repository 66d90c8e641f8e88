"""Replaying a recording: re-run the scenario it carries (``check``), or rebuild its
Rerun file from the recorded steps (``view``).

A recording holds its scenario file and MJCF as attachments; ``scenario_from_recording``
writes both into a directory, points the scenario's ``model`` at the copy and loads it
with the current code (the engine is the one recorded in the metadata, since
``ppc-mujoco run --engine`` may have overridden the file's).
"""

from __future__ import annotations

import dataclasses
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np
import yaml

from ..engines import BLOCK, STEP_FIELDS, RunResult, StepLog, prepare, simulate
from ..errors import PpcError, RecordingError
from ..scenario import Scenario, load_scenario, loads_scenario
from .compare import Comparison, Tolerances, compare_recordings
from .mcap import RESULT_METADATA_NAME, McapSink, Recording, read_recording

__all__ = ["scenario_from_recording", "rerun_recording", "check_recording", "CheckResult", "write_rrd", "at_times"]


def scenario_from_recording(rec: Recording, workdir: Path) -> Scenario:
    """The recorded scenario, loaded by the current code, its model the attached MJCF
    (written into ``workdir``). Raises ``RecordingError`` if it no longer loads."""
    scen_name, scen_bytes = rec.attachment("scenario")
    model_name, model_bytes = rec.attachment("model")
    workdir = Path(workdir)
    (workdir / model_name).write_bytes(model_bytes)
    scen_path = workdir / scen_name
    try:
        text = scen_bytes.decode("utf-8")
        data = yaml.safe_load(text)
    except (UnicodeDecodeError, yaml.YAMLError) as exc:
        raise RecordingError(f"{rec.path}: the attached scenario {scen_name} cannot be parsed: {' '.join(str(exc).split())}") from None
    if not isinstance(data, dict):
        raise RecordingError(f"{rec.path}: the attached scenario {scen_name} is not a mapping of keys")
    data["model"] = model_name
    try:
        scenario = loads_scenario(yaml.safe_dump(data, sort_keys=False), path=scen_path)
        scenario = dataclasses.replace(scenario, source_text=text)  # the re-run attaches the same text
        engine = rec.info.get("engine")
        if engine and engine != scenario.engine:
            scenario = scenario.with_engine(engine)
    except PpcError as exc:
        msg = str(exc).replace(str(scen_path), f"{scen_name} (attached)")
        raise RecordingError(f"{rec.path}: the recorded scenario does not load with this code: {msg}") from None
    return scenario


def rerun_recording(scenario: Scenario, out: Path) -> Recording:
    """Simulate ``scenario`` into the MCAP file ``out`` and read it back."""
    simulate(scenario, sinks=[McapSink(out)])
    return read_recording(out)


def at_times(rec: Recording, stamps: np.ndarray) -> Recording:
    """The steps of ``rec`` logged at ``stamps`` [ns] (e.g. those a damaged recording
    kept), the events up to the last of them, and no final result."""
    keep = np.isin(rec.step_times, stamps)
    t_end = float(rec.steps["t"][keep][-1]) if keep.any() and "t" in rec.steps else -np.inf
    return dataclasses.replace(
        rec,
        steps={k: v[keep] for k, v in rec.steps.items()},
        step_times=rec.step_times[keep],
        events=tuple(e for e in rec.events if e.t <= t_end),
        metadata={k: v for k, v in rec.metadata.items() if k != RESULT_METADATA_NAME},
    )


@dataclass(frozen=True)
class CheckResult:
    """``recording`` (the reference), ``rerun`` (what the code produces now), their
    ``comparison``, and the scenario used (``source``: the attachment or ``--against``)."""

    recording: Recording
    rerun: Recording
    comparison: Comparison
    source: str


def check_recording(path: str | Path, *, against: Optional[str | Path] = None,
                    tolerances: Tolerances = Tolerances()) -> CheckResult:
    """Re-run the recording's scenario (or ``against``, a scenario file) with the current
    code and compare. A damaged recording is compared on the steps it still holds
    (``recording.damage`` says so; the caller decides what that means)."""
    rec = read_recording(path)
    with tempfile.TemporaryDirectory(prefix="ppc-check-") as tmp:
        tmp = Path(tmp)
        if against is not None:
            scenario = load_scenario(against)
            engine = rec.info.get("engine")
            if engine and engine != scenario.engine:
                scenario = scenario.with_engine(engine)
            source = f"{against} ({scenario.engine} engine)"
        else:
            scenario = scenario_from_recording(rec, tmp)
            source = f"the recorded scenario {rec.info.get('scenario_attachment')} ({scenario.engine} engine)"
        new = rerun_recording(scenario, tmp / "rerun.mcap")
    new = dataclasses.replace(new, path=Path("re-run"))
    reference = rec
    if rec.damage:  # compare what is left
        new = at_times(new, rec.step_times)
        reference = at_times(rec, rec.step_times)
    cmp = compare_recordings(reference, new, tolerances, reference_name=str(path), candidate_name=f"a re-run of {source}")
    return CheckResult(rec, new, cmp, source)


def step_log(rec: Recording, scenario: Scenario) -> StepLog:
    """The recorded steps as a ``StepLog`` (widths checked against the scenario)."""
    n, m = len(scenario.joints), len(scenario.task_axes)
    p = rec.steps["phi_hat"].shape[1] if "phi_hat" in rec.steps and rec.steps["phi_hat"].ndim == 2 else 0
    log = StepLog(rec.n_steps, n, m, p)
    for name in STEP_FIELDS:
        if name not in rec.steps:
            raise RecordingError(f"{rec.path}: {name} is not in the step messages")
        col = getattr(log, name)
        if rec.steps[name].shape[1:] != col.shape[1:]:
            raise RecordingError(f"{rec.path}: step field {name} has width {rec.steps[name].shape[1:]}, the scenario needs {col.shape[1:]}")
        col[:] = rec.steps[name]
    log.count = rec.n_steps
    return log


def write_rrd(rec: Recording, out: Path) -> Path:
    """Rebuild the Rerun file of a recording with the sink ``run`` uses (same blueprint,
    same blocks, events at the same points), from the recorded steps."""
    from .rerun import RerunSink

    with tempfile.TemporaryDirectory(prefix="ppc-view-") as tmp:
        scenario = scenario_from_recording(rec, Path(tmp))
        try:
            ctx = prepare(scenario)
        except PpcError as exc:
            raise RecordingError(f"{rec.path}: the recorded scenario cannot be prepared with this code: {exc}") from None
        log = step_log(rec, scenario)
        sink = RerunSink(out)
        sink.begin(ctx)
        events = list(rec.events)
        n = log.count
        for start in range(0, n, BLOCK):
            stop = min(start + BLOCK, n)
            t_last = log.t[stop - 1]
            while events and (events[0].t <= t_last or stop == n):
                sink.event(events.pop(0))
            sink.write(log, start, stop)
        for ev in events:
            sink.event(ev)
        status = rec.result.get("status", "interrupted")
        sink.end(RunResult(ctx, log, list(rec.events), status, rec.result.get("message", rec.damage or ""), 0.0))
    return Path(out)
