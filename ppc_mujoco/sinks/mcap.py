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

The names and encoding are in ``sinks.mcap_codec``, the bulk message writer in
``sinks.mcap_writer``, the reader in ``sinks.mcap_reader``; this module is the sink and
the place to import any of them from.
"""

from __future__ import annotations

import contextlib
import io
import json
import platform
from pathlib import Path
from typing import Optional

import mujoco
import numpy as np
from mcap.writer import CompressionType, Writer

from ..arm.assets import STORE_DIR, store_by_hash
from ..simulation.prepare import RunSetup
from ..simulation.results import Event, RunResult
from ..version import __version__, dependency_versions
from .files import Earlier, commit, remove, temporary_path, writing
from .mcap_codec import (
    CONTRACT_VERSION,
    EVENT_SCHEMA,
    EVENT_SCHEMA_NAME,
    EVENT_TOPIC,
    METADATA_NAME,
    MODEL_FILE_PREFIX,
    RESULT_METADATA_NAME,
    ROS2_MESSAGES,
    STEP_SCHEMA,
    STEP_SCHEMA_NAME,
    STEP_TOPIC,
    decode_steps,
    encode_event,
    encode_steps,
    step_layout,
    time_ns,
)
from .mcap_reader import Recording, read_recording
from .mcap_writer import Messages, add_messages, fast_crc32
from .ros_topics import RosTopics

__all__ = [
    "STEP_TOPIC", "EVENT_TOPIC", "STEP_SCHEMA_NAME", "STEP_SCHEMA", "EVENT_SCHEMA_NAME", "EVENT_SCHEMA",
    "METADATA_NAME", "RESULT_METADATA_NAME", "ROS2_MESSAGES", "McapSink", "encode_steps", "decode_steps", "step_layout",
    "Recording", "read_recording", "MODEL_FILE_PREFIX", "CONTRACT_VERSION", "encode_event", "time_ns",
]

PROFILE = "ros2"
LIBRARY = f"ppc-mujoco/{__version__}"

#: Chunk compression. float64 data compress poorly: zstd (level 3) makes chunks 46 % of their
#: size at 1.4 µs a step, LZ4 56 % at 0.45 µs (measured on the paper run), and LZ4 keeps the
#: MCAP encoder from being the slowest part of a recorded run. Every MCAP reader reads both.
COMPRESSION = CompressionType.LZ4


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

    def __init__(self, path: str | Path, *, chunk_size: int = 1 << 20, bulk: bool = True,
                 compression: CompressionType = COMPRESSION):
        """``bulk=False`` adds the messages one ``Writer.add_message`` at a time (the
        reference the bulk path is tested against; same bytes, slower). ``compression``: of
        the chunks (``COMPRESSION`` unless measuring another)."""
        self.path = Path(path)
        self.tmp: Optional[Path] = None
        self.chunk_size = chunk_size
        self.compression = compression
        self.bulk = bulk
        self._seq = 0
        self._file: Optional[io.BufferedWriter] = None

    def begin(self, ctx: RunSetup) -> None:
        self.tmp = temporary_path(self.path)
        fast_crc32()  # the chunks' CRC by ISA-L: the same checksum
        with writing(self.path):
            self._file = open(self.tmp, "wb")
            w = Writer(self._file, chunk_size=self.chunk_size, compression=self.compression)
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
            self._ros = RosTopics(w, ctx)  # /joint_states, /tf, /tf_static, /clock, /ppc/scene
        self._writer = w

    def write(self, block: dict[str, np.ndarray]) -> None:
        """The block's steps and its messages on the ROS 2 topics, added in one call."""
        stamps = time_ns(block["t"])
        groups = [Messages(self._step, stamps, encode_steps(block), self._seq), *self._ros.messages(block, stamps)]
        with writing(self.path):
            self._seq = add_messages(self._writer, groups, bulk=self.bulk)[0]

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
