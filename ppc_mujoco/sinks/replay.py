"""Replaying a recording: re-run the scenario it carries (``check``), or rebuild its
Rerun file from the recorded steps (``view``).

A recording holds its scenario file and MJCF as attachments (and the model's other files,
attached or by hash: ``model_files``); ``scenario_from_recording`` writes them into a
directory, points the scenario's ``model`` at the copy and loads it
with the current code (the engine is the one recorded in the metadata, since
``ppc-mujoco run --engine`` may have overridden the file's).
"""

from __future__ import annotations

import dataclasses
import json
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np
import yaml

from ..arm.assets import relocate, sha256, write_tree
from ..errors import ModelError, PpcError, RecordingError
from ..reals import MAX_COUNT
from ..simulation.engine import BLOCK, simulate
from ..simulation.loop import Compiling
from ..simulation.prepare import RunSetup, prepare
from ..simulation.record import STEP_FIELDS, layout
from ..spec import shipped
from ..spec.scenario import Scenario, load_scenario, loads_scenario
from .compare import Comparison, Tolerances, compare_recordings
from .files import PARTIAL
from .mcap import CONTRACT_VERSION, MODEL_FILE_PREFIX, RESULT_METADATA_NAME, McapSink, Recording, read_recording

__all__ = ["scenario_from_recording", "recorded_model_files", "recorded_decimation", "steps_reached", "rerun_recording", "check_recording",
           "CheckResult", "write_rrd", "at_times", "interrupted", "verify_reference"]


def scenario_from_recording(rec: Recording, workdir: Path) -> Scenario:
    """The recorded scenario, loaded by the current code, its model the attached MJCF
    (written into ``workdir``). Raises ``RecordingError`` if it no longer loads."""
    scen_name, scen_bytes = rec.attachment("scenario")
    model_name, model_bytes = rec.attachment("model")
    workdir = Path(workdir)
    try:
        files = {model_name: model_bytes, **recorded_model_files(rec)}
        write_tree(workdir, relocate(files, _recorded_root(rec), workdir))
    except ModelError as exc:
        raise RecordingError(f"{rec.path}: {exc}") from None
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
        scenario = recorded_decimation(rec, scenario)
    except PpcError as exc:
        msg = str(exc).replace(str(scen_path), f"{scen_name} (attached)")
        raise RecordingError(f"{rec.path}: the recorded scenario does not load with this code: {msg}") from None
    return scenario


#: What a run's result record says its status is.
STATUSES = ("completed", "stopped", "interrupted")


def verify_reference(rec: Recording) -> None:
    """Raise ``RecordingError`` unless ``rec`` can be a reference for ``check``: made under
    this contract version (``CONTRACT_VERSION``; another's recordings are re-recorded), its
    result record (if it has one) a known status, whole numbers of steps and events and a
    number for every figure."""
    version = rec.info.get("contract_version")
    if version != CONTRACT_VERSION:
        if isinstance(version, str) and version.isdigit() and int(version) < int(CONTRACT_VERSION):
            why = f"made under MCAP contract version {version}; this ppc-mujoco writes {CONTRACT_VERSION}: re-record it"
        else:
            why = (f"MCAP contract version {version!r:.20}, which this ppc-mujoco does not know (it writes "
                   f"{CONTRACT_VERSION}): check it with the ppc-mujoco that wrote it, or re-record it")
        raise RecordingError(f"{rec.path}: {why}")
    result = rec.result
    if not result:
        return
    status = result.get("status")
    if status not in STATUSES:
        raise RecordingError(f"{rec.path}: result status is {status!r:.40}, expected one of {', '.join(STATUSES)}")
    for key in ("steps", "events"):
        text = result.get(key, "")
        if not (text.isascii() and text.isdigit()) or int(text) > MAX_COUNT:
            raise RecordingError(f"{rec.path}: result {key} is {text!r:.40}, expected a whole number from 0 to 2^53")
    for key, text in result.items():
        if key.startswith("metric."):
            try:
                float(text)
            except ValueError:
                raise RecordingError(f"{rec.path}: result {key} is {text!r:.40}, expected a number") from None
def _recorded_root(rec: Recording) -> str:
    """Where the model's files were read when it was recorded ("" if not said)."""
    try:
        root = json.loads(rec.info.get("model_files") or "{}").get("root", "")
    except (ValueError, AttributeError):
        return ""
    return root if isinstance(root, str) else ""


def recorded_model_files(rec: Recording) -> dict[str, bytes]:
    """The model's other files (path -> bytes) that ``model_files`` lists: attached, or by
    hash in ``model-files/`` beside the recording; each checked against its SHA-256.
    Raises ``RecordingError`` in one line for a file missing or changed."""
    text = rec.info.get("model_files")
    if not text:
        return {}
    try:
        listed = json.loads(text)
        stored, store, entries = listed["stored"], listed.get("store", "model-files"), listed["files"]
        entries = [(str(e["path"]), str(e["sha256"])) for e in entries]
    except (ValueError, KeyError, TypeError):
        raise RecordingError(f"{rec.path}: metadata model_files is not a list of files with their hashes") from None
    out = {}
    for path, digest in entries:
        if stored == "by hash":
            where = rec.path.parent / store / digest
            try:
                data = where.read_bytes()
            except OSError:
                raise RecordingError(f"{rec.path}: model file {path} is stored by hash and {where} is missing (copy the "
                                     f"{store}/ folder beside the recording with it)") from None
        else:
            name = MODEL_FILE_PREFIX + path
            if name not in rec.attachments:
                raise RecordingError(f"{rec.path}: model file {path} is listed in model_files but not attached")
            data = rec.attachments[name]
        if sha256(data) != digest:
            raise RecordingError(f"{rec.path}: model file {path} does not match its recorded SHA-256 {digest[:12]}…")
        out[path] = data
    return out


def recorded_decimation(rec: Recording, scenario: Scenario) -> Scenario:
    """``scenario`` recording every ``record_every``-th step as ``rec`` did (its metadata; a
    recording of contract 3 or older holds every step), so that a re-run compares message
    for message even when ``run --every`` or another scenario file (``--against``) set it."""
    text = rec.info.get("record_every", "1")
    if not (text.isascii() and text.isdigit()) or not 1 <= int(text) <= MAX_COUNT:
        raise RecordingError(f"{rec.path}: metadata record_every is {text!r:.40}, expected a whole number from 1 to 2^53")
    return scenario.with_record_every(int(text))


def steps_reached(rec: Recording, record_every: int) -> int:
    """Control steps up to and with the last one ``rec`` holds: of a recording of every
    ``record_every``-th step (``run --every``, ``output.period``), ``(rows - 1) * record_every + 1``."""
    return (rec.n_steps - 1) * record_every + 1 if rec.n_steps else 0


def rerun_recording(setup: RunSetup, out: Path, compiling: Optional[Compiling] = None) -> Recording:
    """Simulate the prepared run ``setup`` into the MCAP file ``out`` and read it back
    (``compiling``: see ``simulation.engine.Batch.run``)."""
    simulate(setup, sinks=[McapSink(out)], keep_log=False, compiling=compiling)
    return read_recording(out)


def interrupted(rec: Recording) -> bool:
    """The recorded run was ended by a signal (its result says ``interrupted``)."""
    return rec.result.get("status") == "interrupted"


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
                    tolerances: Tolerances = Tolerances(), compiling: Optional[Compiling] = None) -> CheckResult:
    """Re-run the recording's scenario (or ``against``, a scenario file) with the current
    code and compare. A damaged recording is compared on the steps it still holds
    (``recording.damage`` says so; the caller decides what that means). A ``.partial`` file
    that is whole (its run killed while its files were moved into place), a recording of
    another contract version and a result record whose figures are not figures raise
    ``RecordingError`` (``verify_reference``)."""
    rec = read_recording(path)
    if Path(path).name.endswith(PARTIAL) and not rec.damage:
        raise RecordingError(f"{path}: a {PARTIAL} file, the unfinished output of a run (still being written, or left "
                             "by a run that was killed before it was moved into place): check takes a finished recording")
    verify_reference(rec)
    with tempfile.TemporaryDirectory(prefix="ppc-check-") as tmp_name:
        tmp = Path(tmp_name)
        if against is not None:
            scenario = load_scenario(shipped.find(against))
            engine = rec.info.get("engine")
            if engine and engine != scenario.engine:
                scenario = scenario.with_engine(engine)
            scenario = recorded_decimation(rec, scenario)
            source = f"{against} ({scenario.engine} engine)"
        else:
            scenario = scenario_from_recording(rec, tmp)
            source = f"the recorded scenario {rec.info.get('scenario_attachment')} ({scenario.engine} engine)"
        setup = prepare(scenario)
        if interrupted(rec) and not rec.damage and rec.n_steps:
            # a signal ended it: re-run as far as its last recorded step (not the whole duration) and compare those steps
            setup = setup.with_duration(steps_reached(rec, setup.scenario.record_every) * setup.scenario.control_period)
        new = rerun_recording(setup, tmp / "rerun.mcap", compiling)
    new = dataclasses.replace(new, path=Path("re-run"))
    reference = rec
    if rec.damage or interrupted(rec):  # compare what is left (the signal's own event is not the run's)
        new = at_times(new, rec.step_times)
        reference = at_times(rec, rec.step_times)
        reference = dataclasses.replace(reference, events=tuple(e for e in reference.events if e.kind != "interrupted"))
    cmp = compare_recordings(reference, new, tolerances, reference_name=str(path), candidate_name=f"a re-run of {source}")
    return CheckResult(rec, new, cmp, source)


def recorded_columns(rec: Recording, setup) -> dict[str, np.ndarray]:
    """The recorded steps as columns, their widths checked against the scenario's."""
    if rec.n_steps == 0:
        raise RecordingError(f"{rec.path}: the recording holds no steps")
    lay = layout(setup.dims.n, setup.dims.m, len(setup.phi_true))
    out = {}
    for f, w in zip(STEP_FIELDS, lay.widths):
        if f.name not in rec.steps:
            raise RecordingError(f"{rec.path}: {f.name} is not in the step messages")
        col = rec.steps[f.name]
        if (col.ndim == 1) != (f.size == "1") or (col.ndim == 2 and col.shape[1] != w):
            raise RecordingError(f"{rec.path}: step field {f.name} has width {col.shape[1:]}, the scenario needs {int(w)}")
        out[f.name] = col
    return out


def write_rrd(rec: Recording, out: Path) -> Path:
    """Rebuild the Rerun file of a recording with the sink ``run`` uses (same blueprint,
    same blocks, events at the same points), from the recorded steps."""
    # imported here for start-up only: Rerun's import (about 0.3 s) for the commands that write an .rrd
    from .rerun import RerunSink, ending  # noqa: PLC0415

    with tempfile.TemporaryDirectory(prefix="ppc-view-") as tmp:
        scenario = scenario_from_recording(rec, Path(tmp))
        try:
            setup = prepare(scenario)
        except PpcError as exc:
            raise RecordingError(f"{rec.path}: the recorded scenario cannot be prepared with this code: {exc}") from None
        cols = recorded_columns(rec, setup)
        sink = RerunSink(out)
        sink.begin(setup)
        try:
            events = list(rec.events)
            n = rec.n_steps
            for start in range(0, n, BLOCK):
                stop = min(start + BLOCK, n)
                t_last = cols["t"][stop - 1]
                while events and (events[0].t <= t_last or stop == n):
                    sink.event(events.pop(0))
                sink.write({k: v[start:stop] for k, v in cols.items()})
            for ev in events:
                sink.event(ev)
            counts: dict[str, int] = {}
            for ev in rec.events:
                counts[ev.kind] = counts.get(ev.kind, 0) + 1
            status = rec.result.get("status")
            closing = (ending(status, rec.result.get("message", ""), counts) if status else
                       ("interrupted", f"the recording ends at step {n} without a result: its run did not finish writing"))
        except BaseException:
            sink.abort()
            raise
        sink.finish(closing)
    return Path(out)
