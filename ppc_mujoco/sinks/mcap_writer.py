"""Adding many messages to an MCAP file at once: ``add_messages`` builds the Message records
of a block of messages (of one or several channels, ``Messages``) with NumPy into one buffer
and hands it to ``mcap.writer.Writer``'s current chunk in as many pieces as there are chunks
it closes, byte for byte what ``Writer.add_message`` per message writes (tested), at a
fraction of the cost.

mcap (1.6) has no public call for this; the writer's private state the fast path needs is
read in one place, ``chunk_internals`` (tests/test_mcap.py fails if an mcap release moves it;
the path then falls back to ``add_message`` per message, slower but the same file).

``fast_crc32`` gives ``mcap.writer`` ISA-L's CRC32 (``isal``) in place of zlib's: the same
checksum (the chunks' ``uncompressed_crc``, the summary's), 18 times faster.
"""

from __future__ import annotations

import types
import zlib
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple, Optional

import mcap.writer
import numpy as np
from mcap.opcode import Opcode
from mcap.records import MessageIndex
from mcap.writer import Writer

# CRC32 as zlib computes it: ISA-L's if ``isal`` is installed (the same values, faster)
try:
    from isal.isal_zlib import crc32
except ImportError:  # without isal: zlib's
    crc32 = zlib.crc32

__all__ = ["Messages", "add_messages", "records", "chunk_internals", "ChunkInternals", "fast_crc32", "crc32"]

_MESSAGE_OPCODE = 0x05
_MESSAGE_HEADER = 2 + 4 + 8 + 8  # channel id, sequence, log time, publish time


class _ZlibWithFastCrc(types.ModuleType):
    """zlib with ``crc32`` taken from ISA-L: what ``mcap.writer`` is given as ``zlib``."""

    crc32 = staticmethod(crc32)

    def __getattr__(self, name: str):
        return getattr(zlib, name)


def fast_crc32() -> None:
    """Let ``mcap.writer`` compute its CRCs with ``crc32`` (ISA-L's, if installed): it calls
    ``zlib.crc32`` of its module's ``zlib`` and has no setting for it. Idempotent; the bytes it
    writes are the same (tests/test_mcap.py)."""
    if getattr(mcap.writer, "zlib", None) is zlib and crc32 is not zlib.crc32:
        mcap.writer.zlib = _ZlibWithFastCrc("zlib")


class _BulkMessageIndex(MessageIndex):
    """A chunk's message index kept as arrays of (time, offset) pairs and written in one
    piece (``MessageIndex`` keeps a tuple per message and writes each with two Python
    calls): the same bytes. Entries ``Writer.add_message`` appends to ``records`` (the
    messages added one at a time on the same channel, before or after) keep their place."""

    def __init__(self, channel_id: int, records: Optional[list] = None):
        super().__init__(channel_id=channel_id, records=records if records is not None else [])
        self.parts: list[np.ndarray] = []

    def _take_records(self) -> None:
        if self.records:
            self.parts.append(np.array(self.records, dtype="<u8").reshape(-1, 2))
            self.records.clear()

    def add(self, times: np.ndarray, offsets: np.ndarray) -> None:
        self._take_records()
        self.parts.append(np.stack([times, offsets], axis=1).astype("<u8"))

    def write(self, stream) -> None:
        self._take_records()
        entries = np.concatenate(self.parts) if self.parts else np.zeros((0, 2), "<u8")
        stream.start_record(Opcode.MESSAGE_INDEX)
        stream.write2(self.channel_id)
        stream.write4(len(entries) * 16)
        stream.write(entries.tobytes())
        stream.finish_record()


class ChunkInternals(NamedTuple):
    """The parts of ``mcap.writer.Writer``'s private state the bulk path updates as
    ``add_message`` would: the current chunk's builder, the file's statistics, the chunk
    size and the method that closes a chunk."""

    builder: Any
    statistics: Any
    chunk_size: int
    finalize_chunk: Callable[[], None]


#: What ``add_messages`` uses of the chunk builder and of the statistics (checked by ``chunk_internals``).
BUILDER_FIELDS = ("count", "num_messages", "message_start_time", "message_end_time", "message_indices", "record_writer")
STATISTICS_FIELDS = ("message_count", "message_start_time", "message_end_time", "channel_message_counts")


def chunk_internals(writer: Writer) -> Optional[ChunkInternals]:
    """The writer's private chunk state (mcap 1.6's name-mangled ``_Writer__*`` attributes),
    or None if this mcap has not got all of it (or writes no chunks): the one place that
    reaches into ``Writer``."""
    builder = getattr(writer, "_Writer__chunk_builder", None)
    stats = getattr(writer, "_Writer__statistics", None)
    chunk_size = getattr(writer, "_Writer__chunk_size", None)
    finalize = getattr(writer, "_Writer__finalize_chunk", None)
    if builder is None or stats is None or not isinstance(chunk_size, int) or not callable(finalize):
        return None
    if not all(hasattr(builder, f) for f in BUILDER_FIELDS) or not all(hasattr(stats, f) for f in STATISTICS_FIELDS):
        return None
    return ChunkInternals(builder, stats, chunk_size, finalize)


class Messages(NamedTuple):
    """One channel's messages: a row of ``payloads`` ``(N, L)`` uint8 each, at ``log_times``
    ``(N,)`` [ns] (publish time = log time), sequences from ``sequence``."""

    channel_id: int
    log_times: np.ndarray
    payloads: np.ndarray
    sequence: int


def _record_dtype(payload: int) -> np.dtype:
    """A Message record of a ``payload``-byte message as a packed structured type: the
    opcode, the record's length, the channel id, the sequence, the log and publish times and
    the payload, byte for byte as ``mcap`` writes them (little-endian, no padding)."""
    return np.dtype([("opcode", "u1"), ("length", "<u8"), ("channel", "<u2"), ("sequence", "<u4"), ("log_time", "<u8"),
                     ("publish_time", "<u8"), ("payload", "u1", (payload,))])


def records(groups: Sequence[Messages]) -> tuple[np.ndarray, np.ndarray]:
    """The Message records of ``groups``, one after the other in one buffer: ``(buffer,
    ends)``, ``ends[i]`` the offset just past message ``i`` (of all the groups' messages in order).
    Each group's records are filled field by field through a packed structured view of its
    part of the buffer (one pass per field, not per byte column)."""
    sizes = [9 + _MESSAGE_HEADER + g.payloads.shape[1] for g in groups]
    counts = [len(g.payloads) for g in groups]
    buf = np.empty(sum(n * size for n, size in zip(counts, sizes)), dtype=np.uint8)
    ends = []
    at = 0
    for g, n, size in zip(groups, counts, sizes):
        rec = buf[at:at + n * size].view(_record_dtype(g.payloads.shape[1]))
        rec["opcode"] = _MESSAGE_OPCODE
        rec["length"] = size - 9
        rec["channel"] = g.channel_id
        rec["sequence"] = np.arange(g.sequence, g.sequence + n) & 0xFFFFFFFF
        rec["log_time"] = g.log_times
        rec["publish_time"] = g.log_times
        rec["payload"] = g.payloads
        ends.append(at + size * np.arange(1, n + 1, dtype=np.int64))
        at += n * size
    return buf, np.concatenate(ends) if ends else np.zeros(0, dtype=np.int64)


def add_messages(writer: Writer, groups: Sequence[Messages], *, bulk: bool = True) -> list[int]:
    """Add the messages of ``groups`` in their order (each group's rows in order, then the next
    group's); return each group's next sequence.

    The bulk path builds all their Message records with NumPy into one buffer (``records``) and
    hands it to the writer's current chunk in slices that end exactly where
    ``Writer.add_message`` would close a chunk (after the first message that takes it past the
    chunk size), updating the chunk's message index and the file's statistics as it would: the
    file is byte for byte the same as with ``add_message`` per message (tested), at a fraction
    of the cost. It reaches into ``mcap.writer.Writer``'s private state (``chunk_internals``);
    if that is not there (another mcap version), it falls back to ``add_message`` per message.
    """
    nexts = [g.sequence + len(g.payloads) for g in groups]
    groups = [g for g in groups if len(g.payloads)]
    internals = chunk_internals(writer) if bulk and groups else None
    if internals is None:
        for g in groups:
            for i, ts in enumerate(np.asarray(g.log_times).tolist()):
                writer.add_message(g.channel_id, ts, g.payloads[i].tobytes(), ts, g.sequence + i)
        return nexts
    builder, stats, chunk_size, finalize = internals
    buf, ends = records(groups)
    stamps = np.concatenate([np.asarray(g.log_times, dtype=np.int64) for g in groups])
    first = np.cumsum([0] + [len(g.payloads) for g in groups])  # each group's first message
    start_time, end_time = int(stamps.min()), int(stamps.max())
    if stats.message_count == 0:
        stats.message_start_time = int(stamps[0])
    stats.message_start_time = min(stats.message_start_time, start_time)
    stats.message_end_time = max(stats.message_end_time, end_time)
    for g in groups:
        stats.channel_message_counts[g.channel_id] += len(g.payloads)
    stats.message_count += len(stamps)
    starts = np.concatenate([[0], ends[:-1]])
    i, at = 0, 0  # the next message, its offset in buf
    while i < len(stamps):
        count = builder.count
        # the chunk closes after the first message that takes it past chunk_size
        j = min(len(stamps), max(i, int(np.searchsorted(ends, at + chunk_size - count, side="right"))) + 1)
        part = stamps[i:j]
        if builder.num_messages == 0:
            builder.message_start_time = int(part[0])
        builder.message_start_time = min(builder.message_start_time, int(part.min()))
        builder.message_end_time = max(builder.message_end_time, int(part.max()))
        for k, g in enumerate(groups):
            lo, hi = max(i, int(first[k])), min(j, int(first[k + 1]))
            if lo >= hi:
                continue
            index = builder.message_indices.get(g.channel_id)
            if not isinstance(index, _BulkMessageIndex):  # none yet, or add_message's (its entries kept)
                index = builder.message_indices[g.channel_id] = _BulkMessageIndex(
                    g.channel_id, index.records if index is not None else None)
            index.add(stamps[lo:hi], (count - at + starts[lo:hi]).astype(np.uint64))
        builder.num_messages += j - i
        end = int(ends[j - 1])
        builder.record_writer.write(buf[at:end].data)
        if builder.count > chunk_size:
            finalize()
        i, at = j, end
    return nexts
