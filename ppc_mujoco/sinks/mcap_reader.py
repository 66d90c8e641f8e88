"""Reading an MCAP recording back: ``read_recording(path)`` returns a frozen ``Recording``
(step columns, events, metadata, attachments). It reads the file front to back, so a file
whose writer was killed (no footer) still gives every complete chunk, and says so in
``damage``.
"""

from __future__ import annotations

import io
import struct
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Optional

import numpy as np
from mcap.exceptions import EndOfFile, RecordLengthLimitExceeded
from mcap.records import Attachment, Channel, Chunk, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap_ros2._dynamic import generate_dynamic

from ..errors import RecordingError
from ..reading import read_bytes
from ..simulation.record import STEP_NAMES
from ..simulation.results import Event
from ..version import DEPENDENCIES
from .mcap_codec import (
    EVENT_TOPIC,
    METADATA_NAME,
    RESULT_METADATA_NAME,
    SCALAR_FIELDS,
    STEP_SCHEMA,
    STEP_SCHEMA_NAME,
    STEP_TOPIC,
    decode_steps,
)

__all__ = ["Recording", "read_recording", "MCAP_MAGIC", "RRD_MAGIC"]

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
