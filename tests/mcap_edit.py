"""Write an edited copy of a recording (a changed value, dropped messages, another
schema), the way a user's damaged or drifted reference would look. Test tooling only."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Optional

import numpy as np
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from ppc_mujoco.sinks.mcap import (
    EVENT_SCHEMA,
    EVENT_SCHEMA_NAME,
    EVENT_TOPIC,
    STEP_SCHEMA,
    STEP_SCHEMA_NAME,
    STEP_TOPIC,
    encode_event,
    encode_steps,
    read_recording,
    time_ns,
)


def edited_copy(src: Path, dst: Path, *, edit: Optional[Callable[[dict], None]] = None, drop_last: int = 0,
                step_schema: str = STEP_SCHEMA, without_events_topic: bool = False,
                edit_metadata: Optional[Callable[[dict], None]] = None, attachments: Optional[dict[str, bytes]] = None) -> Path:
    """Copy ``src`` to ``dst`` with ``edit(columns)`` applied (in place, on writable
    copies), the last ``drop_last`` steps removed, optionally another schema text,
    ``edit_metadata({name: {key: value}})`` applied to the metadata, and the attachments
    named in ``attachments`` given those bytes. The other topics (the standard ROS 2 ones)
    are copied as they are."""
    rec = read_recording(src)
    metadata = {name: dict(meta) for name, meta in rec.metadata.items()}
    if edit_metadata is not None:
        edit_metadata(metadata)
    cols = {k: np.array(v) for k, v in rec.steps.items()}
    if edit is not None:
        edit(cols)
    if drop_last:
        cols = {k: v[:-drop_last] for k, v in cols.items()}
    with open(dst, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start(profile="ros2", library="tests")
        step = w.register_channel(STEP_TOPIC, "cdr", w.register_schema(STEP_SCHEMA_NAME, "ros2msg", step_schema.encode()))
        if not without_events_topic:
            ev = w.register_channel(EVENT_TOPIC, "cdr", w.register_schema(EVENT_SCHEMA_NAME, "ros2msg", EVENT_SCHEMA.encode()))
        for name, meta in metadata.items():
            w.add_metadata(name, meta)
        for name, data in {**rec.attachments, **(attachments or {})}.items():
            w.add_attachment(0, 0, name, "application/octet-stream", data)
        payloads, stamps = encode_steps(cols), time_ns(cols["t"])
        for i in range(len(stamps)):
            w.add_message(step, int(stamps[i]), payloads[i].tobytes(), int(stamps[i]), i)
        if not without_events_topic:
            for e in rec.events:
                w.add_message(ev, int(time_ns(e.t)), encode_event(e), int(time_ns(e.t)), 0)
        _copy_other_topics(src, w)
        w.finish()
    return Path(dst)


def _copy_other_topics(src: Path, w: Writer) -> None:
    """Every channel of ``src`` but the contract's two, with its schema and messages."""
    ids: dict[int, int] = {}
    with open(src, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
            if channel.topic in (STEP_TOPIC, EVENT_TOPIC):
                continue
            if channel.id not in ids:
                assert schema is not None
                sid = w.register_schema(schema.name, schema.encoding, schema.data)
                ids[channel.id] = w.register_channel(channel.topic, channel.message_encoding, sid)
            w.add_message(ids[channel.id], message.log_time, message.data, message.publish_time, message.sequence)
