"""MCAP recordings: the data contract.

Topics (ROS 2 message definitions, CDR encoding, LZ4-compressed chunks):

* ``/ppc/step`` (``ppc_mujoco/msg/Step``): one message per control step, log time =
  simulation time [ns]; fields ``t q qdot x x_d xdot_d e delta kappa u phi_hat
  lyapunov tau_servo tau_acting q_true x_true e_true`` (scalars float64, vectors float64[]); ``q x e``
  are what the controller saw, ``*_true`` the plant's.
* ``/ppc/events`` (``ppc_mujoco/msg/Event``): ``t kind message``.
* standard ROS 2 topics from the same steps (``sinks/ros_topics.py``): ``/joint_states``,
  ``/tf``, ``/tf_static``, ``/clock``, ``/ppc/scene``.

Metadata ``ppc_mujoco`` (versions, engine, scenario name, attachment names) and
``ppc_mujoco.result`` (how the run ended); attachments: the scenario file and the MJCF,
so a recording alone suffices to re-run it. A model of several files (includes, meshes,
textures) lists them in ``model_files`` (path, SHA-256, size) and attaches each as
``model-files/PATH``; over ``arm.assets.ATTACH_LIMIT`` they are stored once by hash in
``model-files/`` beside the recording instead (``model_files`` says ``by hash``).

Step payloads are built with NumPy for a whole block of steps at once; the layout is
the standard CDR one (tested byte for byte against ``mcap-ros2-support``'s encoder).

Reading: ``read_recording(path)`` returns a frozen ``Recording`` (step columns, events,
metadata, attachments). It reads the file front to back, so a file whose writer was
killed (no footer) still gives every complete chunk, and says so in ``damage``.
"""

from __future__ import annotations

import contextlib
import io
import json
import platform
import struct
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from types import MappingProxyType
from typing import Optional

import mujoco
import numpy as np
from mcap.exceptions import EndOfFile, RecordLengthLimitExceeded
from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, Chunk, Footer, Message, MessageIndex, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType, Writer
from mcap_ros2._dynamic import generate_dynamic, serialize_dynamic

from ..arm.assets import STORE_DIR, store_by_hash
from ..errors import RecordingError
from ..reading import read_bytes
from ..simulation.prepare import RunSetup
from ..simulation.record import STEP_FIELDS, STEP_NAMES
from ..simulation.results import Event, RunResult
from ..version import DEPENDENCIES, __version__, dependency_versions
from .files import Earlier, commit, remove, temporary_path, writing
from .ros_topics import RosTopics

__all__ = [
    "STEP_TOPIC", "EVENT_TOPIC", "STEP_SCHEMA_NAME", "STEP_SCHEMA", "EVENT_SCHEMA_NAME", "EVENT_SCHEMA",
    "METADATA_NAME", "RESULT_METADATA_NAME", "ROS2_MESSAGES", "McapSink", "encode_steps", "decode_steps", "step_layout",
    "Recording", "read_recording", "MODEL_FILE_PREFIX",
]

STEP_TOPIC = "/ppc/step"
EVENT_TOPIC = "/ppc/events"
STEP_SCHEMA_NAME = "ppc_mujoco/msg/Step"
EVENT_SCHEMA_NAME = "ppc_mujoco/msg/Event"
METADATA_NAME = "ppc_mujoco"
RESULT_METADATA_NAME = "ppc_mujoco.result"
PROFILE = "ros2"
LIBRARY = f"ppc-mujoco/{__version__}"
#: 5: the standard ROS 2 topics beside the contract's own (``sinks/ros_topics.py``:
#: ``/joint_states``, ``/tf``, ``/tf_static``, ``/clock``, ``/ppc/scene``), log times and stamps
#: stated as the simulation time from 0 (with ``/clock``); ``/ppc/step``, ``/ppc/events`` and the
#: metadata unchanged. 4: ``record_every`` in the metadata (the file holds the control steps k with
#: k mod record_every = 0; the result's steps, events and metrics cover every step), the
#: result's ``events`` counts every event of the run; the model's options in force
#: (``model_options``), those the scenario overrode (``options_overridden``) and what was made
#: of the model for the run (``model_notes``); ``tau`` renamed ``tau_servo`` (the servo's
#: force at the joint at the start of the step, as before) and ``tau_acting`` added (the force
#: that acts at the joint over the step, ``M Δq̇/h + bias − passive``); the result metadata
#: gains the metrics of the feedback effort, peak |κe|, chatter and both forces. 3: the step
#: schema generated from one field table (tau is 0, not NaN, under the kinematic engine, as it
#: always was); margins and near-bound times judged against the bound active at each step (a
#: funnel's value at t, not at 0). 2: q_true, x_true, e_true, tau added.
CONTRACT_VERSION = "5"

#: Chunk compression. float64 data compress poorly: zstd (level 3) makes chunks 46 % of their
#: size at 1.4 µs a step, LZ4 56 % at 0.45 µs (measured on the paper run), and LZ4 keeps the
#: MCAP encoder from being the slowest part of a recorded run. Every MCAP reader reads both.
COMPRESSION = CompressionType.LZ4

#: Scalar fields of a step (the rest are vectors).
SCALAR_FIELDS = tuple(f.name for f in STEP_FIELDS if f.size == "1")

def _schema_line(name: str, size: str, unit: str, doc: str) -> str:
    kind = "float64" if size == "1" else "float64[]"
    return f"{kind + ' ' + name:<18} # {doc}" + (f" [{unit}]" if unit else "")


#: The ROS 2 message definition of a step, generated from ``simulation.record.STEP_FIELDS``.
STEP_SCHEMA = "# One control step of a ppc-mujoco run (SI units).\n" + "".join(
    _schema_line(f.name, f.size, f.unit, f.doc) + "\n" for f in STEP_FIELDS)

EVENT_SCHEMA = """\
# Something that happened during a run (bound crossed, run stopped, ...).
float64 t          # simulation time [s]
string kind        # short tag, e.g. bound_crossed
string message     # a sentence for people
"""

#: The ROS 2 message files of the two channels (``ros2/ppc_mujoco/msg`` in the repository, a
#: ROS 2 interface package; ``ppc-mujoco schema --ros2 DIR`` writes them).
ROS2_MESSAGES = {"Step.msg": STEP_SCHEMA, "Event.msg": EVENT_SCHEMA}


def _align(off: int, size: int) -> int:
    return off + (-off) % size


def step_layout(widths: dict[str, int]) -> tuple[list[tuple[str, int, int]], int]:
    """CDR layout of a step message: ``[(field, length_offset, data_offset)]`` and the
    payload size after the 4-byte encapsulation header. Offsets count from after the
    header, as CDR alignment does; scalars have ``length_offset = -1``."""
    parts = []
    off = 0
    for f in STEP_NAMES:
        if f in SCALAR_FIELDS:
            off = _align(off, 8)
            parts.append((f, -1, off))
            off += 8
        else:
            w = widths[f]
            off = _align(off, 4)
            len_off = off
            off += 4
            if w:
                off = _align(off, 8)
            parts.append((f, len_off, off))
            off += 8 * w
    return parts, off


_HEADER = np.array([0, 1, 0, 0], dtype=np.uint8)  # CDR, little endian


def encode_steps(columns: dict[str, np.ndarray]) -> np.ndarray:
    """Encode N steps at once: ``(N, 4 + size)`` uint8, one CDR payload a row."""
    n_rows = len(columns["t"])
    widths = {f: (0 if f in SCALAR_FIELDS else columns[f].shape[1]) for f in STEP_NAMES}
    parts, size = step_layout(widths)
    buf = np.zeros((n_rows, 4 + size), dtype=np.uint8)
    buf[:, :4] = _HEADER
    for f, len_off, off in parts:
        col = np.ascontiguousarray(columns[f], dtype="<f8")
        if len_off >= 0:
            buf[:, 4 + len_off : 8 + len_off] = np.frombuffer(np.uint32(widths[f]).astype("<u4").tobytes(), np.uint8)
            w = widths[f]
        else:
            w = 1
        if w:
            buf[:, 4 + off : 4 + off + 8 * w] = col.reshape(n_rows, w).view(np.uint8)
    return buf


def decode_steps(payloads: list[bytes]) -> dict[str, np.ndarray]:
    """Inverse of ``encode_steps`` for payloads sharing one layout (one run)."""
    if not payloads:
        return {}
    first = payloads[0]
    widths, off = {}, 0
    for f in STEP_NAMES:  # read the lengths from the first message
        if f in SCALAR_FIELDS:
            off = _align(off, 8) + 8
        else:
            off = _align(off, 4)
            w = int(np.frombuffer(first, "<u4", 1, 4 + off)[0])
            widths[f] = w
            off += 4
            if w:
                off = _align(off, 8)
            off += 8 * w
    parts, size = step_layout({**widths, **{f: 0 for f in SCALAR_FIELDS}})
    raw = np.frombuffer(b"".join(payloads), np.uint8)
    if raw.size != len(payloads) * (4 + size):
        raise ValueError("step messages do not share one layout")
    raw = raw.reshape(len(payloads), 4 + size)
    out = {}
    for f, _, o in parts:
        w = widths.get(f, 1)
        block = np.ascontiguousarray(raw[:, 4 + o : 4 + o + 8 * w]).view("<f8")
        out[f] = block[:, 0].copy() if f in SCALAR_FIELDS else block.reshape(len(payloads), w).copy()
    return out


_MESSAGE_OPCODE = 0x05
_MESSAGE_HEADER = 2 + 4 + 8 + 8  # channel id, sequence, log time, publish time


class _BulkMessageIndex(MessageIndex):
    """A chunk's message index kept as arrays of (time, offset) pairs and written in one
    piece (``MessageIndex`` keeps a tuple per message and writes each with two Python
    calls): the same bytes."""

    def __init__(self, channel_id: int):
        super().__init__(channel_id=channel_id, records=[])
        self.parts: list[np.ndarray] = []

    def add(self, times: np.ndarray, offsets: np.ndarray) -> None:
        self.parts.append(np.stack([times, offsets], axis=1).astype("<u8"))

    def write(self, stream) -> None:
        entries = np.concatenate(self.parts) if self.parts else np.zeros((0, 2), "<u8")
        stream.start_record(Opcode.MESSAGE_INDEX)
        stream.write2(self.channel_id)
        stream.write4(len(entries) * 16)
        stream.write(entries.tobytes())
        stream.finish_record()


def add_messages(writer: Writer, channel_id: int, log_times: np.ndarray, payloads: np.ndarray, sequence: int,
                 *, bulk: bool = True) -> int:
    """Add one message per row of ``payloads`` ``(N, L)`` uint8 with ``log_times`` ``(N,)``
    [ns] (publish time = log time, sequences from ``sequence``); return the next sequence.

    The bulk path builds the N Message records with NumPy and hands them to the writer's
    current chunk in slices that end exactly where ``Writer.add_message`` would close a
    chunk, updating its message index and statistics as it would: the file is byte for
    byte the same as with ``add_message`` per row (tested), at a fraction of the cost.
    It reaches into ``mcap.writer.Writer``'s private state; if that is not there (another
    mcap version), it falls back to ``add_message`` per row.
    """
    n = len(payloads)
    builder = getattr(writer, "_Writer__chunk_builder", None)
    stats = getattr(writer, "_Writer__statistics", None)
    chunk_size = getattr(writer, "_Writer__chunk_size", None)
    finalize = getattr(writer, "_Writer__finalize_chunk", None)
    if not bulk or n == 0 or builder is None or stats is None or chunk_size is None or finalize is None:
        for i in range(n):
            ts = int(log_times[i])
            writer.add_message(channel_id, ts, payloads[i].tobytes(), ts, sequence + i)
        return sequence + n
    size = 9 + _MESSAGE_HEADER + payloads.shape[1]
    rec = np.empty((n, size), dtype=np.uint8)
    rec[:, 0] = _MESSAGE_OPCODE
    rec[:, 1:9] = np.full(n, _MESSAGE_HEADER + payloads.shape[1], "<u8").view(np.uint8).reshape(n, 8)
    rec[:, 9:11] = np.full(n, channel_id, "<u2").view(np.uint8).reshape(n, 2)
    rec[:, 11:15] = (np.arange(sequence, sequence + n) & 0xFFFFFFFF).astype("<u4").view(np.uint8).reshape(n, 4)
    stamps = np.asarray(log_times, dtype="<u8")
    rec[:, 15:23] = stamps.view(np.uint8).reshape(n, 8)
    rec[:, 23:31] = rec[:, 15:23]
    rec[:, 31:] = payloads
    if stats.message_count == 0:
        stats.message_start_time = int(stamps[0])
    stats.message_start_time = min(stats.message_start_time, int(stamps.min()))
    stats.message_end_time = max(stats.message_end_time, int(stamps.max()))
    stats.channel_message_counts[channel_id] += n
    stats.message_count += n
    i = 0
    while i < n:
        count = builder.count
        # add_message closes the chunk after the first message that takes it past chunk_size
        j = min(n, i + max(1, (chunk_size - count) // size + 1))
        part = stamps[i:j]
        if builder.num_messages == 0:
            builder.message_start_time = int(part[0])
        builder.message_start_time = min(builder.message_start_time, int(part.min()))
        builder.message_end_time = max(builder.message_end_time, int(part.max()))
        index = builder.message_indices.get(channel_id)
        if index is None:
            index = builder.message_indices[channel_id] = _BulkMessageIndex(channel_id)
        index.add(part, count + size * np.arange(j - i, dtype=np.uint64))
        builder.num_messages += j - i
        builder.record_writer.write(rec[i:j].tobytes())
        if builder.count > chunk_size:
            finalize()
        i = j
    return sequence + n


def time_ns(t: np.ndarray) -> np.ndarray:
    """Simulation time [s] to integer nanoseconds, rounded (not truncated)."""
    return np.rint(np.asarray(t) * 1e9).astype(np.int64)


_encode_event = serialize_dynamic(EVENT_SCHEMA_NAME, EVENT_SCHEMA)[EVENT_SCHEMA_NAME]


def encode_event(ev: Event) -> bytes:
    return _encode_event({"t": float(ev.t), "kind": ev.kind, "message": ev.message})


def run_metadata(ctx: RunSetup) -> dict[str, str]:
    s = ctx.scenario
    meta = {
        "contract_version": CONTRACT_VERSION,
        "package": "ppc-mujoco",
        "package_version": __version__,
        "mujoco_version": mujoco.__version__,
        "numba_version": dependency_versions()["numba"],
        "numpy_version": np.__version__,
        "python_version": platform.python_version(),
        "engine": s.engine,
        "scenario_name": s.name,
        "scenario_attachment": scenario_attachment_name(ctx),
        "model_attachment": model_attachment_name(ctx),
        "controller": s.controller_name,
        "timestep": repr(s.timestep),
        "control_period": repr(s.control_period),
        "planned_steps": str(s.n_steps),
        "record_every": str(s.record_every),
        "joints": ",".join(s.joints),
        "param_names": ",".join(ctx.param_names),
        "phi_true": ",".join(repr(float(v)) for v in ctx.phi_true),
        "physics": json.dumps(s.physics.metadata(), sort_keys=True),
        "sensing": json.dumps(s.sensing.metadata() if s.sensing is not None else {}, sort_keys=True),
    }
    bounds = s.bounds
    if bounds.time_varying or not bounds.symmetric:
        # delta in /ppc/step is the upper bound; the lower one is -delta_lower_factor * delta
        meta["bounds"] = bounds.describe()
        meta["delta_lower_factor"] = ",".join(repr(float(v)) for v in bounds.lower)
    if ctx.unidentifiable:
        meta["unidentifiable"] = " | ".join(ctx.unidentifiable)
    if ctx.arm.options:
        meta["model_options"] = json.dumps({k: o["value"] for k, o in ctx.arm.options.items()}, sort_keys=True)
        overridden = [k for k, o in ctx.arm.options.items() if o["overridden"]]
        if overridden:
            meta["options_overridden"] = ",".join(overridden)
    if ctx.notes:
        meta["model_notes"] = " | ".join(ctx.notes)
    files = ctx.arm.files
    if files is not None and files.others:
        meta["model_files"] = json.dumps({
            "stored": "by hash" if files.by_hash else "attached", "store": STORE_DIR, "root": files.root,
            "files": [{"path": f.path, "sha256": f.sha256, "size": f.size} for f in files.others]})
    return meta


#: Attachment name of a model's other file: ``model-files/PATH`` (PATH relative to the MJCF's root).
MODEL_FILE_PREFIX = "model-files/"


def scenario_attachment_name(ctx: RunSetup) -> str:
    return ctx.scenario.source_path.name if ctx.scenario.source_path else "scenario.yaml"


def model_attachment_name(ctx: RunSetup) -> str:
    """The MJCF's path relative to the folder of its files (its file name for a model of one file)."""
    return ctx.arm.files.main if ctx.arm.files is not None else ctx.arm.path.name


class McapSink:
    """Writes a run to ``path`` as it goes (chunked, so a crash keeps complete chunks), under a
    temporary name of its own beside it (``sinks.files.temporary_path``: concurrent runs never
    share one); ``end`` finishes the file, ``commit`` moves it onto ``path``, ``abort`` removes
    it. A write the system refuses is raised as a ``WriteError`` naming ``path``."""

    def __init__(self, path: str | Path, *, chunk_size: int = 1 << 20, bulk: bool = True):
        """``bulk=False`` adds the step messages one ``Writer.add_message`` at a time (the
        reference the bulk path is tested against; same bytes, slower)."""
        self.path = Path(path)
        self.tmp: Optional[Path] = None
        self.chunk_size = chunk_size
        self.bulk = bulk
        self._seq = 0
        self._file: Optional[io.BufferedWriter] = None

    def begin(self, ctx: RunSetup) -> None:
        self.tmp = temporary_path(self.path)
        with writing(self.path):
            self._file = open(self.tmp, "wb")
            w = Writer(self._file, chunk_size=self.chunk_size, compression=COMPRESSION)
            w.start(profile=PROFILE, library=LIBRARY)
            step_schema = w.register_schema(STEP_SCHEMA_NAME, "ros2msg", STEP_SCHEMA.encode())
            event_schema = w.register_schema(EVENT_SCHEMA_NAME, "ros2msg", EVENT_SCHEMA.encode())
            self._step = w.register_channel(STEP_TOPIC, "cdr", step_schema)
            self._event = w.register_channel(EVENT_TOPIC, "cdr", event_schema)
            w.add_metadata(METADATA_NAME, run_metadata(ctx))
            s = ctx.scenario
            w.add_attachment(0, 0, scenario_attachment_name(ctx), "application/yaml", s.source_text.encode())
            w.add_attachment(0, 0, model_attachment_name(ctx), "application/xml", ctx.arm.xml.encode())
            files = ctx.arm.files
            if files is not None and files.by_hash:
                store_by_hash(self.path.parent, files)
            elif files is not None:
                for f in files.others:
                    media = "application/xml" if f.path.lower().endswith(".xml") else "application/octet-stream"
                    w.add_attachment(0, 0, MODEL_FILE_PREFIX + f.path, media, f.data)
            self._ros = RosTopics(w, ctx, partial(add_messages, bulk=self.bulk))  # /joint_states, /tf, /tf_static, /clock, /ppc/scene
        self._writer = w

    def write(self, block: dict[str, np.ndarray]) -> None:
        payloads = encode_steps(block)
        stamps = time_ns(block["t"])
        with writing(self.path):
            self._seq = add_messages(self._writer, self._step, stamps, payloads, self._seq, bulk=self.bulk)
            self._ros.write(block, stamps)

    def event(self, ev: Event) -> None:
        ts = int(time_ns(np.asarray(ev.t)))
        with writing(self.path):
            self._writer.add_message(self._event, ts, encode_event(ev), ts, 0)

    def end(self, result: RunResult) -> None:
        metrics = result.metrics.row()
        with writing(self.path):
            self._writer.add_metadata(
                RESULT_METADATA_NAME,
                {"status": result.status, "message": result.message, "steps": str(result.steps),
                 "events": str(result.event_total), **{f"metric.{k}": repr(v) for k, v in metrics.items()}},
            )
            self._writer.finish()
            assert self._file is not None
            self._file.close()

    def keep_earlier(self) -> Earlier:
        """Before ``commit``: ``path`` checked and the file there kept aside (``sinks.files.Earlier``)."""
        return Earlier(self.path)

    def commit(self) -> None:
        """Move the finished file onto ``path`` (an earlier file there is replaced whole)."""
        assert self.tmp is not None
        commit(self.tmp, self.path)
        self.tmp = None

    def abort(self) -> None:
        """Close and remove the unfinished file."""
        if self._file is not None:
            with contextlib.suppress(OSError, ValueError):
                self._file.close()
        remove(self.tmp)
        self.tmp = None


# -- reading ---------------------------------------------------------------------------

MCAP_MAGIC = b"\x89MCAP0\r\n"


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Recording:
    """An MCAP recording read back.

    Attributes:
      path: the file.
      steps: ``/ppc/step`` as columns, ``field -> (N,)`` or ``(N, w)`` float64, read-only;
        the contract's fields in schema order (or, for a recording with another schema,
        whatever numeric fields its messages carry).
      step_times: ``(N,)`` int64 log times of the step messages [ns].
      events: ``/ppc/events`` in file order.
      schemas: ``topic -> (schema name, schema text)``.
      message_counts: ``topic -> number of messages read``.
      metadata: ``name -> {key: value}`` (``ppc_mujoco``, ``ppc_mujoco.result``).
      attachments: ``name -> bytes`` (the scenario file and the MJCF).
      damage: ``None`` for a complete file; else what was wrong (truncated, corrupt)
        and how much was recovered.
    """

    path: Path
    steps: Mapping[str, np.ndarray]
    step_times: np.ndarray
    events: tuple[Event, ...]
    schemas: Mapping[str, tuple[str, str]]
    message_counts: Mapping[str, int]
    metadata: Mapping[str, Mapping[str, str]]
    attachments: Mapping[str, bytes]
    damage: Optional[str] = None

    @property
    def n_steps(self) -> int:
        return len(self.step_times)

    @property
    def info(self) -> Mapping[str, str]:
        """The ``ppc_mujoco`` metadata (empty if absent)."""
        return self.metadata.get(METADATA_NAME, {})

    @property
    def result(self) -> Mapping[str, str]:
        """The ``ppc_mujoco.result`` metadata (empty if the run did not finish writing)."""
        return self.metadata.get(RESULT_METADATA_NAME, {})

    def attachment(self, role: str) -> tuple[str, bytes]:
        """``(name, data)`` of the ``scenario`` or ``model`` attachment named in the metadata."""
        name = self.info.get(f"{role}_attachment")
        if name is None or name not in self.attachments:
            raise RecordingError(f"{self.path}: no {role} attachment (not written by ppc-mujoco run?)")
        return name, self.attachments[name]

    def dependency_versions(self) -> dict[str, str]:
        """The versions of MuJoCo, numba and NumPy the run was recorded with (``{"mujoco":
        "4.0.1", ...}``; a recording older than contract 4's numba/NumPy entries names MuJoCo only)."""
        return {name: self.info[f"{name}_version"] for name in DEPENDENCIES if self.info.get(f"{name}_version")}

    def __repr__(self) -> str:  # the dataclass's would print every array and attachment
        damage = f", damaged: {self.damage}" if self.damage else ""
        return f"Recording({str(self.path)!r}, {self.describe()}, fields {', '.join(self.steps)}{damage})"

    def describe(self) -> str:
        """``'20000 steps, 0 events, 0.000-19.999 s'``."""
        span = f", {self.steps['t'][0]:.3f}-{self.steps['t'][-1]:.3f} s" if self.n_steps and "t" in self.steps else ""
        return f"{self.n_steps} steps, {len(self.events)} events{span}"


def _decode_generic(name: str, text: str, payloads: list[bytes]) -> dict[str, np.ndarray]:
    """Columns of numeric fields through mcap-ros2-support's decoder (any ros2msg schema)."""
    decode = generate_dynamic(name, text)[name]
    rows = [decode(p) for p in payloads]
    out = {}
    for f in getattr(rows[0], "__slots__", ()) if rows else ():
        try:
            col = np.array([getattr(r, f) for r in rows], dtype=float)
        except (TypeError, ValueError):
            continue  # strings, nested messages, ragged arrays: not compared
        out[f] = col
    return out


def _recovered(n_chunks: int, steps: list) -> str:
    return f"recovered {len(steps)} steps from {n_chunks} complete chunk{'s' if n_chunks != 1 else ''}"


#: The first bytes of a Rerun ``.rrd`` file.
RRD_MAGIC = b"RRF2"
def _attachment_crc_holds(rec: Attachment, raw: bytes, end: int) -> bool:
    """The CRC of the attachment record that ends at byte ``end`` of ``raw`` (the reader
    skips it) matches its fields (a CRC of 0 means none was written)."""
    size = 8 + 8 + 4 + len(rec.name.encode()) + 4 + len(rec.media_type.encode()) + 8 + len(rec.data) + 4
    start = end - size
    if start < 0:
        return False
    (stored,) = struct.unpack_from("<I", raw, end - 4)
    return stored == 0 or stored == zlib.crc32(raw[start:end - 4])


def read_recording(path: str | Path) -> Recording:
    """Read an MCAP recording of a run; raise ``RecordingError`` (one line) if unusable.

    The file is read front to back (not through its summary), so a file truncated
    mid-write keeps every complete chunk; ``Recording.damage`` then says what was lost.
    A file that is empty, not MCAP, or has no ``/ppc/step`` channel is unusable.
    """
    path = Path(path)
    try:
        raw = read_bytes(path, limit=None)
    except FileNotFoundError:
        raise RecordingError(f"{path}: no such file") from None
    except OSError as exc:
        raise RecordingError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if not raw:
        raise RecordingError(f"{path}: empty file, not an MCAP recording")
    if not raw.startswith(MCAP_MAGIC):
        if raw.startswith(RRD_MAGIC) or path.suffix == ".rrd":
            beside = path.with_suffix(".mcap")
            hint = f"{beside}, written with it" if beside.is_file() else "the .mcap file written with it"
            raise RecordingError(f"{path}: a Rerun file, not an MCAP recording: check, diff and plot read the MCAP ({hint}); "
                                 "view opens either")
        raise RecordingError(f"{path}: not an MCAP file (it does not start with the MCAP magic bytes)")

    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    payloads: dict[int, list[bytes]] = {}
    times: dict[int, list[int]] = {}
    metadata: dict[str, dict[str, str]] = {}
    attachments: dict[str, bytes] = {}
    n_chunks = 0
    stream = io.BytesIO(raw)
    reader = StreamReader(stream, emit_chunks=True, validate_crcs=True, record_size_limit=len(raw))

    def take(rec) -> None:
        if isinstance(rec, Schema):
            schemas[rec.id] = rec
        elif isinstance(rec, Channel):
            channels[rec.id] = rec
        elif isinstance(rec, Message):
            payloads.setdefault(rec.channel_id, []).append(rec.data)
            times.setdefault(rec.channel_id, []).append(rec.log_time)
        elif isinstance(rec, Metadata):
            metadata[rec.name] = dict(rec.metadata)
        elif isinstance(rec, Attachment):
            if not _attachment_crc_holds(rec, raw, stream.tell()):
                problems.append(f"attachment {rec.name!r}: its CRC does not match its bytes (damaged)")
            attachments[rec.name] = bytes(rec.data)

    footer = False
    problems: list[str] = []  # (take adds to it)
    bad_chunks: list[Chunk] = []
    try:
        for rec in reader.records:
            if isinstance(rec, Chunk):
                try:
                    inner = breakup_chunk(rec, validate_crc=True)  # the whole chunk or nothing
                except Exception:
                    bad_chunks.append(rec)  # its length was intact: skip it and read on
                    continue
                n_chunks += 1
                for r in inner:
                    take(r)
            else:
                take(rec)
            if isinstance(rec, Footer):
                footer = True
    except Exception as exc:  # the mcap reader raises many types on bad bytes
        at = stream.tell()
        if at >= len(raw) or isinstance(exc, (EndOfFile, RecordLengthLimitExceeded)):
            problems.append(f"truncated: it ends inside a record at byte {at} of {len(raw)} "
                            "(the writer did not finish, e.g. it was killed)")
        else:
            what = " ".join((type(exc).__name__ + (f": {exc}" if str(exc) else "")).split())[:120]
            problems.append(f"corrupt at byte {at} of {len(raw)} ({what}); nothing after it was read")
    if not footer and not problems:
        problems.append("truncated: it ends before its footer (the writer did not finish, e.g. it was killed)")
    elif footer and stream.tell() != len(raw):
        problems.append(f"{len(raw) - stream.tell()} bytes after the end of the MCAP data (it does not end with its "
                        "closing magic bytes: appended to, or two files joined)")
    if bad_chunks:
        spans = ", ".join(f"{c.message_start_time / 1e9:.3f}-{c.message_end_time / 1e9:.3f} s" for c in bad_chunks[:3])
        problems.append(f"{len(bad_chunks)} damaged chunk{'s' if len(bad_chunks) > 1 else ''} skipped (log times {spans})")
    damage = "; ".join(problems) or None

    by_topic = {c.topic: c for c in channels.values()}
    if STEP_TOPIC not in by_topic:
        if damage and not by_topic:
            raise RecordingError(f"{path}: {damage}; nothing recoverable (no complete chunk)")
        topics = ", ".join(sorted(by_topic)) or "none"
        raise RecordingError(f"{path}: no {STEP_TOPIC} channel, not a ppc-mujoco recording (topics: {topics})")

    def schema_of(ch: Channel) -> tuple[str, str]:
        sc = schemas.get(ch.schema_id)
        if sc is None:
            raise RecordingError(f"{path}: channel {ch.topic} refers to schema {ch.schema_id}, which is not in the file")
        return sc.name, sc.data.decode("utf-8", "replace")

    step_ch = by_topic[STEP_TOPIC]
    step_payloads = payloads.get(step_ch.id, [])
    name, text = schema_of(step_ch)
    steps: dict[str, np.ndarray] = {}
    try:
        if step_payloads and name == STEP_SCHEMA_NAME and text == STEP_SCHEMA and step_ch.message_encoding == "cdr":
            try:
                steps = decode_steps(step_payloads)
            except ValueError:
                steps = _decode_generic(name, text, step_payloads)
        elif step_payloads:
            steps = _decode_generic(name, text, step_payloads)
        else:
            w0 = np.zeros(0)
            steps = {f: w0 if f in SCALAR_FIELDS else np.zeros((0, 0)) for f in STEP_NAMES}
    except RecordingError:
        raise
    except Exception as exc:
        raise RecordingError(f"{path}: cannot decode the {STEP_TOPIC} messages with schema {name!r}: {exc}") from None

    events: list[Event] = []
    if EVENT_TOPIC in by_topic:
        ev_ch = by_topic[EVENT_TOPIC]
        ev_payloads = payloads.get(ev_ch.id, [])
        if ev_payloads:
            ev_name, ev_text = schema_of(ev_ch)
            try:
                decode = generate_dynamic(ev_name, ev_text)[ev_name]
                for p in ev_payloads:
                    d = decode(p)
                    events.append(Event(float(d.t), str(d.kind), str(d.message)))
            except Exception as exc:
                raise RecordingError(f"{path}: cannot decode the {EVENT_TOPIC} messages with schema {ev_name!r}: {exc}") from None

    if damage:
        damage += f"; {_recovered(n_chunks, step_payloads)}"
    return Recording(
        path=path,
        steps=MappingProxyType({f: _frozen(v) for f, v in steps.items()}),
        step_times=_frozen(np.array(times.get(step_ch.id, []), dtype=np.int64)),
        events=tuple(events),
        schemas=MappingProxyType({c.topic: schema_of(c) for c in channels.values()}),
        message_counts=MappingProxyType({c.topic: len(payloads.get(c.id, [])) for c in channels.values()}),
        metadata=MappingProxyType({k: MappingProxyType(v) for k, v in metadata.items()}),
        attachments=MappingProxyType(attachments),
        damage=damage,
    )
