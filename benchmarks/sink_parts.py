"""The sinks' CPU per recorded step, part by part.

    python -m benchmarks.sink_parts [--scenario NAME] [--steps N] [--repeat R]

from the repository root. It runs the shipped scenario ``NAME`` (default ``paper``) once for
``N`` control steps without sinks, keeping the blocks the sinks would receive; then, in rounds,
it feeds those blocks to a fresh MCAP sink and a fresh ``.rrd`` sink in this thread (``begin``,
every ``write``, ``end``), so that what a sink costs is CPU time of one thread, not a share of
a loaded machine's wall clock:

* the MCAP sink: the thread's CPU (``time.thread_time``) over its ``write`` and ``end``, and of
  each part, by wrapping the functions it calls for the time of the measurement (the step
  payloads, the bodies' poses, ``/tf``'s frames, the templates, the Message records, LZ4, the
  chunk's CRC); "the rest" is the total less the parts (the writer's Python, copies, the
  index);
* the ``.rrd`` sink: this thread's CPU (our conversion and the ``send_columns`` calls: what
  Rerun's Python and Rust do in the caller's thread) and the process's CPU of every other
  thread meanwhile (Rerun's encoder and file threads, our pipe's copy), with the poses apart.

µs per recorded step, medians of the rounds. Nothing is asserted.
"""

from __future__ import annotations

import argparse
import collections
import importlib
import os
import sys
import tempfile
import time
from collections.abc import Callable
from contextlib import ExitStack, contextmanager
from pathlib import Path
from typing import Any

import lz4.frame
import mcap.writer
import numpy as np

from benchmarks.run import _for_steps, machine
from ppc_mujoco.simulation import poses as poses_module
from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.simulation.prepare import RunSetup, prepare
from ppc_mujoco.sinks import mcap as mcap_sink
from ppc_mujoco.sinks import mcap_writer, ros_topics


class _Keep:
    """A sink that keeps the blocks it is given (copies: the engine's are its own)."""

    def __init__(self) -> None:
        self.blocks: list[dict[str, np.ndarray]] = []

    def begin(self, ctx: RunSetup) -> None:
        self.ctx = ctx

    def write(self, block: dict[str, np.ndarray]) -> None:
        self.blocks.append({k: np.array(v) for k, v in block.items()})

    def event(self, ev: Any) -> None:
        pass

    def end(self, result: Any) -> None:
        pass


class _Clock:
    """CPU seconds of this thread spent in each wrapped function, less what it spent in the
    wrapped functions it called (each part counted once)."""

    def __init__(self) -> None:
        self.spent: collections.Counter[str] = collections.Counter()
        self._children: list[float] = []

    def wrap(self, name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*args: Any, **kwargs: Any) -> Any:
            self._children.append(0.0)
            t0 = time.thread_time()
            try:
                return fn(*args, **kwargs)
            finally:
                inclusive = time.thread_time() - t0
                self.spent[name] += inclusive - self._children.pop()
                if self._children:
                    self._children[-1] += inclusive
        return timed


@contextmanager
def _patched(clock: _Clock, targets: list[tuple[Any, str, str]]):
    """``getattr(owner, attr)`` replaced by its timed wrapper (named ``name``) meanwhile."""
    with ExitStack() as stack:
        for owner, attr, name in targets:
            original = getattr(owner, attr)
            setattr(owner, attr, clock.wrap(name, original))
            stack.callback(setattr, owner, attr, original)
        yield


#: The parts of the MCAP sink timed apart: (owner, attribute, part). Whatever of these a
#: version of the sink does not call is simply 0.
MCAP_PARTS = [
    (mcap_sink, "encode_steps", "encode_steps (the step payloads)"),
    (ros_topics.PoseSampler, "__call__", "the bodies' poses (compiled mj_kinematics; since the fourth pass with /tf's frames)"),
    (ros_topics.Template, "fill", "the templates (/joint_states, /tf, /clock, /ppc/scene)"),
    (ros_topics.RosTopics, "_markers", "/ppc/scene: the block's markers, less their template"),
    (ros_topics.RosTopics, "messages", "the ROS 2 topics' other arrays (stamps, stacking)"),
    (mcap_writer, "records", "the Message records"),
    (mcap_sink, "add_messages", "adding the records to the chunk (index, statistics, copy)"),
    (lz4.frame, "compress", "LZ4 (the chunks)"),
]


def mcap_parts(setup: RunSetup, blocks: list[dict[str, np.ndarray]], tmp: Path) -> dict[str, float]:
    """CPU seconds of one MCAP sink over ``blocks``, by part, and its total (``write`` + ``end``)."""
    clock = _Clock()
    sink = mcap_sink.McapSink(tmp / "parts.mcap")
    sink.begin(setup)
    # the CRC of mcap's writer: zlib's, or (since the fourth pass) ISA-L's through ``fast_crc32``
    targets = [t for t in MCAP_PARTS if hasattr(t[0], t[1])] + [(mcap.writer.zlib, "crc32", "the chunk's CRC32")]
    if hasattr(ros_topics, "_qrot"):  # /tf's frames by NumPy's quaternion algebra, before the fourth pass
        targets += [(ros_topics, f, "/tf: the moving bodies in their parents' frames") for f in ("_qconj", "_qmul", "_qrot")]
    with _patched(clock, targets):
        t0 = time.thread_time()
        for block in blocks:
            sink.write(block)
        sink.end(_Result())
        total = time.thread_time() - t0
    sink.abort()
    out = dict(clock.spent)
    out["the rest (the sink's write, the chunk's finishing)"] = total - sum(out.values())
    out["total"] = total
    return out


class _Result:
    """What ``end`` reads of a run's result."""

    status, message, steps, event_total, event_counts, events = "completed", "", 0, 0, {}, []

    class metrics:
        @staticmethod
        def row() -> dict[str, float]:
            return {}


def rrd_parts(setup: RunSetup, blocks: list[dict[str, np.ndarray]], tmp: Path) -> dict[str, float]:
    """CPU seconds of one ``.rrd`` sink over ``blocks``: this thread's (ours and Rerun's calls),
    the poses within it, and every other thread's meanwhile (Rerun's encoder and writer)."""
    clock = _Clock()
    # imported here, not with the module: an MCAP-only measurement then has the process of
    # ``ppc-mujoco run --no-rrd``, without Rerun (whose import changes how malloc returns memory)
    rerun_sink = importlib.import_module("ppc_mujoco.sinks.rerun")
    sink = rerun_sink.RerunSink(tmp / "parts.rrd")
    sink.begin(setup)
    with _patched(clock, [(poses_module.PoseSampler, "__call__", "poses")]):
        sink.rec.flush()
        t0, p0 = time.thread_time(), time.process_time()
        for block in blocks:
            sink.write(block)
        sink.end(_Result())  # type: ignore[arg-type]
        mine, process = time.thread_time() - t0, time.process_time() - p0
    sink.abort()
    return {"the bodies' poses (compiled mj_kinematics, every 10 ms)": clock.spent["poses"],
            "the sink's thread: our arrays and the send_columns calls": mine - clock.spent["poses"],
            "Rerun's threads (encoding, compression, the file) and the pipe's copy": process - mine,
            "total": process}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.sink_parts")
    p.add_argument("--scenario", default="paper")
    p.add_argument("--steps", type=int, default=100_000)
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--sinks", nargs="*", default=["mcap", "rrd"], choices=["mcap", "rrd"])
    a = p.parse_args(argv)
    tmp = Path(tempfile.mkdtemp())
    keep = _Keep()
    setup = prepare(_for_steps(a.scenario, a.steps))
    simulate(setup, sinks=[keep], keep_log=False)
    rows = sum(len(b["t"]) for b in keep.blocks)
    print(f"machine: {machine()}\n")
    for name, measure in (("mcap", mcap_parts), ("rrd", rrd_parts)):
        if name not in a.sinks:
            continue
        measure(setup, keep.blocks[:20], tmp)  # compiled code loaded, caches warm
        rounds = [measure(setup, keep.blocks, tmp) for _ in range(a.repeat)]
        print(f"## {name}: {a.scenario}, {rows:,} recorded steps, CPU µs per recorded step, medians of {a.repeat} "
              f"(load {os.getloadavg()[0]:.2f})\n")
        print("| part | µs/step | share |\n| --- | --- | --- |")
        total = float(np.median([r["total"] for r in rounds]))
        for part in rounds[0]:
            v = float(np.median([r.get(part, 0.0) for r in rounds]))
            print(f"| {'**total**' if part == 'total' else part} | {v / rows * 1e6:.3f} | {v / total:.0%} |")
        print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
