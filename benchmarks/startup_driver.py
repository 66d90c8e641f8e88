"""``ppc-mujoco run ...`` as the console script runs it (``ppc_mujoco.entry.entry``), with the
command's parts timed: wall and CPU (``time.process_time``: every thread of the process) of
the interpreter's start, the import of ``ppc_mujoco.cli``, the scenario's load and
validation, ``prepare`` (the arm), the sinks made (Rerun's import), the sinks' ``begin``,
numba's load of the cached loop, the steps, the sinks' ``end`` (the queue drained, the MCAP
footer, Rerun's flush), the files moved into place and the rest; written as JSON to the
first argument before the process exits (the exit itself is the caller's clock less the
last mark here).

    python benchmarks/startup_driver.py TIMES.json run SCENARIO --out DIR -q

Run by ``benchmarks.process.bench_startup_parts`` (the same interpreter as the measured
command); the repository root (or ``$PPC_MUJOCO_TREE``: another tree's, e.g. a worktree of the
commit before) comes first on ``sys.path``, as for ``python -m ppc_mujoco`` run from it.
"""

import time

STARTED = (time.perf_counter(), time.process_time())

import json  # noqa: E402 -- after the first mark: the interpreter's start is what comes before it
import os  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, os.environ.get("PPC_MUJOCO_TREE") or str(Path(__file__).resolve().parent.parent))
os.environ.setdefault("MUJOCO_GL", "disable")  # as ppc_mujoco.entry sets it, before MuJoCo's import

marks: dict[str, list[float]] = {}


def _mark(name: str, wall: float, cpu: float) -> None:
    total = marks.setdefault(name, [0.0, 0.0])
    total[0] += wall
    total[1] += cpu


def timed(name: str, fn):
    """``fn`` with its wall and CPU added to ``marks[name]`` at each call."""

    def call(*args, **kwargs):
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            return fn(*args, **kwargs)
        finally:
            _mark(name, time.perf_counter() - t0, time.process_time() - c0)

    return call


t0, c0 = time.perf_counter(), time.process_time()
import ppc_mujoco.cli as cli  # noqa: E402
import ppc_mujoco.entry as entry  # noqa: E402
from ppc_mujoco.simulation import engine  # noqa: E402

_mark("import ppc_mujoco.cli", time.perf_counter() - t0, time.process_time() - c0)

cli.load_scenario = timed("scenario load and validation", cli.load_scenario)
cli.prepare = timed("prepare (the arm, the model's values)", cli.prepare)
cli.run_sinks = timed("the sinks made (Rerun's import)", cli.run_sinks)
cli.simulate = timed("simulate", cli.simulate)
engine._begin = timed("the sinks' begin", engine._begin)
engine.ready_loop = timed("numba loads the cached loop", engine.ready_loop)
engine.commit_all = timed("the files moved into place", engine.commit_all)
# the first close waits for the sinks' ``end``; a second one (on the way out) does nothing
engine._Workers.close = timed("the sinks' end (queue drained, MCAP footer, Rerun's flush)", engine._Workers.close)
_main = cli.main
OUT = Path(sys.argv[1])


def _main_then_write(argv=None) -> int:
    t0, c0 = time.perf_counter(), time.process_time()
    code = _main(argv)
    _mark("main", time.perf_counter() - t0, time.process_time() - c0)
    OUT.write_text(json.dumps({"started": STARTED, "marks": marks, "code": code,
                                             "ended": (time.perf_counter(), time.process_time())}))
    return code


cli.main = _main_then_write
sys.argv = ["ppc-mujoco", *sys.argv[2:]]
entry.entry()
