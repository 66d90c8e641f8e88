"""The MCAP data contract's names and encoding: topics, schema and metadata names, the
contract version, the ROS 2 message definitions of ``/ppc/step`` (generated from
``simulation.record.STEP_FIELDS``) and ``/ppc/events``, and their CDR encoding.

Step payloads are built with NumPy for a whole block of steps at once; the layout is
the standard CDR one (tested byte for byte against ``mcap-ros2-support``'s encoder).
The contract as a whole (topics, metadata, attachments) is described in ``sinks.mcap``.
"""

from __future__ import annotations

import functools

import numpy as np
from mcap_ros2._dynamic import serialize_dynamic

from ..simulation.record import STEP_FIELDS, STEP_NAMES
from ..simulation.results import Event

__all__ = [
    "STEP_TOPIC", "EVENT_TOPIC", "STEP_SCHEMA_NAME", "STEP_SCHEMA", "EVENT_SCHEMA_NAME", "EVENT_SCHEMA",
    "METADATA_NAME", "RESULT_METADATA_NAME", "CONTRACT_VERSION", "ROS2_MESSAGES", "MODEL_FILE_PREFIX", "SCALAR_FIELDS",
    "step_layout", "encode_steps", "decode_steps", "time_ns", "encode_event",
]

STEP_TOPIC = "/ppc/step"
EVENT_TOPIC = "/ppc/events"
STEP_SCHEMA_NAME = "ppc_mujoco/msg/Step"
EVENT_SCHEMA_NAME = "ppc_mujoco/msg/Event"
METADATA_NAME = "ppc_mujoco"
RESULT_METADATA_NAME = "ppc_mujoco.result"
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


@functools.lru_cache(maxsize=32)
def _word_layout(widths: tuple[tuple[str, int], ...]) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """A step payload of these vector ``widths`` as 4-byte words (every CDR value of a step is
    4-aligned, so a payload is whole words): the words that do not change from step to step
    (the encapsulation header, the vectors' lengths, the padding) and where the data words go,
    in the order of ``STEP_NAMES``' values (each float64 two words)."""
    width = dict(widths)
    parts, size = step_layout(width)
    words = np.zeros((4 + size) // 4, dtype="<u4")
    words[0] = np.frombuffer(_HEADER.tobytes(), "<u4")[0]
    data = []
    for f, len_off, off in parts:
        w = width.get(f, 1)
        if len_off >= 0:
            words[(4 + len_off) // 4] = w
        data.append((4 + off) // 4 + np.arange(2 * w))
    return words, np.concatenate(data), tuple(f for f, _, _ in parts)


def encode_steps(columns: dict[str, np.ndarray]) -> np.ndarray:
    """Encode N steps at once: ``(N, 4 + size)`` uint8, one CDR payload a row. The block is
    built transposed (a row per word of the payload, a column per step), where each field's
    values and each word are whole rows to copy, then turned into one payload a row: NumPy
    copies rows of N values at once but the narrow columns of the payloads one row at a time."""
    n_rows = len(columns["t"])
    widths = tuple((f, columns[f].shape[1]) for f in STEP_NAMES if f not in SCALAR_FIELDS)
    words, data, names = _word_layout(widths)
    values = np.empty((len(data) // 2, n_rows), dtype="<f8")  # a row per float64 of the payload
    at = 0
    for f in names:
        col = columns[f]
        w = 1 if col.ndim == 1 else col.shape[1]
        values[at:at + w] = col.reshape(n_rows, w).T
        at += w
    halves = values.view("<u4").reshape(len(values), n_rows, 2)  # each float64's low and high word
    out = np.empty((len(words), n_rows), dtype="<u4")
    out[:] = words[:, None]
    out[data[0::2]] = halves[:, :, 0]
    out[data[1::2]] = halves[:, :, 1]
    return np.ascontiguousarray(out.T).view(np.uint8)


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
    parts, size = step_layout({**widths, **dict.fromkeys(SCALAR_FIELDS, 0)})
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


def time_ns(t: np.ndarray) -> np.ndarray:
    """Simulation time [s] to integer nanoseconds, rounded (not truncated)."""
    return np.rint(np.asarray(t) * 1e9).astype(np.int64)


_encode_event = serialize_dynamic(EVENT_SCHEMA_NAME, EVENT_SCHEMA)[EVENT_SCHEMA_NAME]


def encode_event(ev: Event) -> bytes:
    return _encode_event({"t": float(ev.t), "kind": ev.kind, "message": ev.message})


#: Attachment name of a model's other file: ``model-files/PATH`` (PATH relative to the MJCF's root).
MODEL_FILE_PREFIX = "model-files/"
