"""Adding many messages to an MCAP file at once: ``add_messages`` builds a block's Message
records with NumPy and hands them to ``mcap.writer.Writer``'s current chunk, byte for byte
what ``Writer.add_message`` per message writes (tested), at a fraction of the cost.

mcap (1.6) has no public call for this; the writer's private state the fast path needs is
read in one place, ``chunk_internals`` (tests/test_mcap.py fails if an mcap release moves it;
the path then falls back to ``add_message`` per message, slower but the same file).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple, Optional

import numpy as np
from mcap.opcode import Opcode
from mcap.records import MessageIndex
from mcap.writer import Writer

__all__ = ["add_messages", "chunk_internals", "ChunkInternals"]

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


def add_messages(writer: Writer, channel_id: int, log_times: np.ndarray, payloads: np.ndarray, sequence: int,
                 *, bulk: bool = True) -> int:
    """Add one message per row of ``payloads`` ``(N, L)`` uint8 with ``log_times`` ``(N,)``
    [ns] (publish time = log time, sequences from ``sequence``); return the next sequence.

    The bulk path builds the N Message records with NumPy and hands them to the writer's
    current chunk in slices that end exactly where ``Writer.add_message`` would close a
    chunk, updating its message index and statistics as it would: the file is byte for
    byte the same as with ``add_message`` per row (tested), at a fraction of the cost.
    It reaches into ``mcap.writer.Writer``'s private state (``chunk_internals``); if that is
    not there (another mcap version), it falls back to ``add_message`` per row.
    """
    n = len(payloads)
    internals = chunk_internals(writer) if bulk and n else None
    if internals is None:
        for i in range(n):
            ts = int(log_times[i])
            writer.add_message(channel_id, ts, payloads[i].tobytes(), ts, sequence + i)
        return sequence + n
    builder, stats, chunk_size, finalize = internals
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
