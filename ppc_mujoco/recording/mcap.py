"""MCAP recordings: the data contract.

Topics (ROS 2 message definitions, CDR encoding, zstd chunks):

* ``/ppc/step`` (``ppc_mujoco/msg/Step``): one message per control step, log time =
  simulation time [ns]; fields ``t q qdot x x_d xdot_d e delta kappa u phi_hat
  lyapunov tau q_true x_true e_true`` (scalars float64, vectors float64[]); ``q x e``
  are what the controller saw, ``*_true`` the plant's.
* ``/ppc/events`` (``ppc_mujoco/msg/Event``): ``t kind message``.

Metadata ``ppc_mujoco`` (versions, engine, scenario name, attachment names) and
``ppc_mujoco.result`` (how the run ended); attachments: the scenario file and the MJCF,
so a recording alone suffices to re-run it.

Step payloads are built with NumPy for a whole block of steps at once; the layout is
the standard CDR one (tested byte for byte against ``mcap-ros2-support``'s encoder).
"""

from __future__ import annotations

import json
import os
import platform
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import mujoco
import numpy as np
from mcap.writer import CompressionType, Writer
from mcap_ros2._dynamic import serialize_dynamic

from .. import __version__
from ..engines import STEP_FIELDS, Event, RunContext, RunResult, StepLog
from ..metrics import run_metrics

__all__ = [
    "STEP_TOPIC", "EVENT_TOPIC", "STEP_SCHEMA_NAME", "STEP_SCHEMA", "EVENT_SCHEMA_NAME", "EVENT_SCHEMA",
    "METADATA_NAME", "RESULT_METADATA_NAME", "McapSink", "encode_steps", "decode_steps", "step_layout",
]

STEP_TOPIC = "/ppc/step"
EVENT_TOPIC = "/ppc/events"
STEP_SCHEMA_NAME = "ppc_mujoco/msg/Step"
EVENT_SCHEMA_NAME = "ppc_mujoco/msg/Event"
METADATA_NAME = "ppc_mujoco"
RESULT_METADATA_NAME = "ppc_mujoco.result"
PROFILE = "ros2"
LIBRARY = f"ppc-mujoco/{__version__}"
CONTRACT_VERSION = "2"

#: Vector fields of a step (the rest, ``t`` and ``lyapunov``, are scalars).
SCALAR_FIELDS = ("t", "lyapunov")

STEP_SCHEMA = """\
# One control step of a ppc-mujoco run (SI units).
float64 t          # simulation time [s]
float64[] q        # joint angles as the controller measured them [rad]
float64[] qdot     # joint velocities [rad/s]
float64[] x        # end-effector position as the controller measured it [m]
float64[] x_d      # desired position [m]
float64[] xdot_d   # desired velocity [m/s]
float64[] e        # tracking error the controller saw, x_d - x [m]
float64[] delta    # performance bound: |e_i| < delta_i [m]
float64[] kappa    # diagonal of the gain matrix [1/s]
float64[] u        # joint-velocity command [rad/s]
float64[] phi_hat  # kinematic parameter estimates [m]
float64 lyapunov   # V of eq. 14, evaluated with the true parameters and e_true
float64[] tau      # servo force per joint, data.actuator_force [N m] (NaN: kinematic engine)
float64[] q_true   # true joint angles [rad]
float64[] x_true   # true end-effector site position [m]
float64[] e_true   # true tracking error x_d - x_true [m]; the bounds are judged on it
"""

EVENT_SCHEMA = """\
# Something that happened during a run (bound crossed, run stopped, ...).
float64 t          # simulation time [s]
string kind        # short tag, e.g. bound_crossed
string message     # a sentence for people
"""


def _align(off: int, size: int) -> int:
    return off + (-off) % size


def step_layout(widths: dict[str, int]) -> tuple[list[tuple[str, int, int]], int]:
    """CDR layout of a step message: ``[(field, length_offset, data_offset)]`` and the
    payload size after the 4-byte encapsulation header. Offsets count from after the
    header, as CDR alignment does; scalars have ``length_offset = -1``."""
    parts = []
    off = 0
    for f in STEP_FIELDS:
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
    widths = {f: (0 if f in SCALAR_FIELDS else columns[f].shape[1]) for f in STEP_FIELDS}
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
    for f in STEP_FIELDS:  # read the lengths from the first message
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
    for f, len_off, o in parts:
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


def run_metadata(ctx: RunContext) -> dict[str, str]:
    s = ctx.scenario
    return {
        "contract_version": CONTRACT_VERSION,
        "package": "ppc-mujoco",
        "package_version": __version__,
        "mujoco_version": mujoco.__version__,
        "python_version": platform.python_version(),
        "engine": s.engine,
        "scenario_name": s.name,
        "scenario_attachment": scenario_attachment_name(ctx),
        "model_attachment": model_attachment_name(ctx),
        "controller": s.controller_name,
        "timestep": repr(s.timestep),
        "control_period": repr(s.control_period),
        "planned_steps": str(s.n_steps),
        "joints": ",".join(s.joints),
        "param_names": ",".join(ctx.param_names),
        "phi_true": ",".join(repr(float(v)) for v in ctx.phi_true),
        "physics": json.dumps(s.physics.metadata(), sort_keys=True),
        "sensing": json.dumps(s.sensing.metadata() if s.sensing is not None else {}, sort_keys=True),
    }


def scenario_attachment_name(ctx: RunContext) -> str:
    return ctx.scenario.source_path.name if ctx.scenario.source_path else "scenario.yaml"


def model_attachment_name(ctx: RunContext) -> str:
    return ctx.arm.path.name


class McapSink:
    """Writes a run to ``path`` as it goes (chunked, so a crash keeps complete chunks),
    under ``path + '.partial'`` until the run ends, then renames."""

    def __init__(self, path: str | Path, *, chunk_size: int = 1 << 20):
        self.path = Path(path)
        self.tmp = self.path.with_name(self.path.name + ".partial")
        self.chunk_size = chunk_size
        self._seq = 0

    def begin(self, ctx: RunContext) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.tmp, "wb")
        w = Writer(self._file, chunk_size=self.chunk_size, compression=CompressionType.ZSTD)
        w.start(profile=PROFILE, library=LIBRARY)
        step_schema = w.register_schema(STEP_SCHEMA_NAME, "ros2msg", STEP_SCHEMA.encode())
        event_schema = w.register_schema(EVENT_SCHEMA_NAME, "ros2msg", EVENT_SCHEMA.encode())
        self._step = w.register_channel(STEP_TOPIC, "cdr", step_schema)
        self._event = w.register_channel(EVENT_TOPIC, "cdr", event_schema)
        w.add_metadata(METADATA_NAME, run_metadata(ctx))
        s = ctx.scenario
        w.add_attachment(0, 0, scenario_attachment_name(ctx), "application/yaml", s.source_text.encode())
        w.add_attachment(0, 0, model_attachment_name(ctx), "application/xml", ctx.arm.xml.encode())
        self._writer = w

    def write(self, log: StepLog, start: int, stop: int) -> None:
        payloads = encode_steps(log.columns(start, stop))
        stamps = time_ns(log.t[start:stop])
        add = self._writer.add_message
        ch = self._step
        for i in range(stop - start):
            ts = int(stamps[i])
            add(ch, ts, payloads[i].tobytes(), ts, self._seq)
            self._seq += 1

    def event(self, ev: Event) -> None:
        ts = int(time_ns(ev.t))
        self._writer.add_message(self._event, ts, encode_event(ev), ts, 0)

    def end(self, result: RunResult) -> None:
        s = result.scenario
        metrics = run_metrics(result.log.columns(), s.delta, s.control_period).row()
        self._writer.add_metadata(
            RESULT_METADATA_NAME,
            {"status": result.status, "message": result.message, "steps": str(result.log.count), "events": str(len(result.events)),
             **{f"metric.{k}": repr(v) for k, v in metrics.items()}},
        )
        self._writer.finish()
        self._file.close()
        os.replace(self.tmp, self.path)
