"""Write an edited copy of a recording (a changed value, dropped messages, another
schema), the way a user's damaged or drifted reference would look. Test tooling only."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Optional

import numpy as np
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
    named in ``attachments`` given those bytes."""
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
        w.finish()
    return Path(dst)
