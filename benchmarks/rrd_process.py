"""Prototype, not in the package (issue 20, start-up's fourth pass): the Rerun sink in a process
of its own, started first.

    python benchmarks/rrd_process.py run SCENARIO --out DIR [-q]

is ``ppc-mujoco run`` with one difference: before anything heavy is imported, the process
forks a child that imports ``ppc_mujoco.sinks.rerun`` (Rerun, and with it NumPy, MuJoCo and
numba, which the sink's poses need) while the parent imports the command line; the run's
Rerun sink is then a proxy that sends ``begin`` / ``write`` / ``event`` / ``end`` / ``commit``
(their arguments pickled) through a pipe to a real ``RerunSink`` in the child, which writes
the ``.rrd``. The MCAP sink stays in the parent, in its thread. ``python -m benchmarks.run
rrdprocess`` measures it against today's command (the sink in a thread of the process).
"""

import multiprocessing
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def _serve(conn) -> None:
    """The child: Rerun's sink imported at once, then each call received run on it."""
    from ppc_mujoco.sinks.rerun import RerunSink  # noqa: PLC0415 -- in the child only, beside the parent's imports

    sink = None
    while True:
        name, args = conn.recv()
        if name == "make":
            sink = RerunSink(*args)
            continue
        try:
            getattr(sink, name)(*args)
            reply = None
        except BaseException as exc:  # noqa: BLE001 -- handed back to the parent, which raises it
            reply = exc
        if name in ("commit", "abort"):
            conn.send(reply)
            return
        if reply is not None:
            conn.send(reply)
            return


class RerunProcessSink:
    """The run's Rerun sink as seen by the engine: every call sent to the child."""

    def __init__(self, conn, proc, path: Path):
        self.conn, self.proc, self.path = conn, proc, path
        conn.send(("make", (path,)))

    def begin(self, setup) -> None:
        self.conn.send(("begin", (setup,)))

    def write(self, block) -> None:
        self.conn.send(("write", (block,)))

    def event(self, ev) -> None:
        self.conn.send(("event", (ev,)))

    def end(self, result=None) -> None:
        self.conn.send(("end", (result,)))

    def _last(self, name: str) -> None:
        self.conn.send((name, ()))
        reply = self.conn.recv()
        self.proc.join()
        if reply is not None:
            raise reply

    def commit(self) -> None:
        self._last("commit")

    def abort(self) -> None:
        self._last("abort")


if __name__ == "__main__":
    context = multiprocessing.get_context("fork")  # forked while only the standard library is loaded
    parent_end, child_end = context.Pipe()
    child = context.Process(target=_serve, args=(child_end,), daemon=True)
    child.start()

    import ppc_mujoco.cli as cli
    import ppc_mujoco.entry as entry

    made = cli.run_sinks

    def run_sinks(folder, stem, *, mcap=True, rrd=True, live=()):
        sinks, paths = made(folder, stem, mcap=mcap, rrd=False, live=live)
        if folder is not None and rrd:
            paths.append(folder / f"{stem}.rrd")
            sinks.append(RerunProcessSink(parent_end, child, paths[-1]))
        return sinks, paths

    cli.run_sinks = run_sinks
    sys.argv = ["ppc-mujoco", *sys.argv[1:]]
    entry.entry()
