"""Where a sweep's batches run: in this process (``LocalExecutor``) or as Ray tasks on a
cluster (``RayExecutor``). Both run the same task, a module-level function
``task(shared, payload, *, threads, progress, interruption) -> result`` (for sweeps
``apps.sweep.run_batch``: the batched engine on one batch of runs), and yield
``(key, result)`` for each ``(key, payload)`` as batches finish.

Used as context managers (``with executor:``): the Ray executor connects to a cluster, or
starts a private Ray instance on this machine, on entry and lets it go on exit.

Progress: a task calls ``progress(x)`` with the runs it has done so far (a float, from the
engine's control steps); the executor passes ``on_progress(key, x)`` on to the caller, from
a Ray task through a small actor (``ProgressBoard``) that the driver polls.
"""

from __future__ import annotations

import math
import os
import shutil
import signal
import tempfile
import threading
import time
from collections.abc import Callable, Generator, Iterable
from typing import Any, Optional, Protocol

from ..errors import PpcError
from ..simulation.signals import Interruption

__all__ = ["Executor", "ExecutorError", "LocalExecutor", "RayExecutor", "ProgressBoard", "RAY_INSTALL"]

#: How to get Ray (the one line a missing Ray is answered with).
RAY_INSTALL = "pip install 'ppc-mujoco[ray]' (or: pip install 'ray[client]')"
#: Seconds between two progress reports of a Ray task.
PROGRESS_PERIOD = 1.0
#: Batches per worker slot that a Ray sweep is cut into at least (so that every CPU has work
#: to the end), and batches in flight per slot (so that a slot never waits for the driver).
BATCHES_PER_SLOT, IN_FLIGHT_PER_SLOT = 4, 2

Task = Callable[..., Any]
OnProgress = Callable[[Any, float], None]


class ExecutorError(PpcError):
    """An executor cannot run (Ray missing, a cluster not reachable, a worker unlike the driver)."""


class Executor(Protocol):
    def __enter__(self) -> Executor: ...
    def __exit__(self, *exc: object) -> None: ...
    def batch_size(self, batch: int, runs: int) -> int: ...
    def run(self, task: Task, shared: Any, payloads: Iterable[tuple[Any, Any]], *, on_progress: OnProgress,
            interruption: Interruption) -> Generator[tuple[Any, Any], None, None]: ...


class LocalExecutor:
    """Batches one after the other in this process, each on ``threads`` threads (0: one per
    CPU); a signal noted in ``interruption`` ends the batch in flight after its current block
    (its finished runs are kept) and starts no other."""

    def __init__(self, *, threads: int = 0):
        self.threads = threads

    def __enter__(self) -> LocalExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        pass

    def batch_size(self, batch: int, runs: int) -> int:
        return batch

    def run(self, task: Task, shared: Any, payloads: Iterable[tuple[Any, Any]], *, on_progress: OnProgress,
            interruption: Interruption) -> Generator[tuple[Any, Any], None, None]:
        for key, payload in payloads:
            if interruption:
                return
            yield key, task(shared, payload, threads=self.threads, progress=lambda x, key=key: on_progress(key, x),
                            interruption=interruption)


class ProgressBoard:
    """A Ray actor: the runs done so far of each batch in flight, as its task reports them."""

    def __init__(self) -> None:
        self.runs: dict[Any, float] = {}
        self.finished: set = set()

    def set(self, key: Any, runs: float) -> None:
        if key not in self.finished:
            self.runs[key] = runs

    def take(self, finished: list) -> dict[Any, float]:
        for key in finished:
            self.finished.add(key)
            self.runs.pop(key, None)
        return dict(self.runs)


def _remote_batch(task: Task, shared: Any, key: Any, payload: Any, threads: int, board: Any) -> Any:
    """The body of a Ray task: ``task`` on one payload, progress sent to ``board`` once a
    ``PROGRESS_PERIOD``. A worker takes no part in the driver's signals (a fresh
    ``Interruption`` that nothing sets): the driver cancels what it no longer wants."""
    last = [time.monotonic()]

    def report(runs: float) -> None:
        now = time.monotonic()
        if now - last[0] >= PROGRESS_PERIOD:
            last[0] = now
            board.set.remote(key, runs)

    return task(shared, payload, threads=threads, progress=report, interruption=Interruption())


def _import_ray() -> Any:
    try:
        import ray  # noqa: PLC0415 (optional, and 0.3 s to import: only for --executor ray)
    except ImportError:
        raise ExecutorError(f"--executor ray needs Ray, which is not installed: {RAY_INSTALL}") from None
    return ray


class RayExecutor:
    """Batches as Ray tasks (the same engine, one batch per task on ``threads`` threads, which
    the task reserves as CPUs).

    Args:
      address: a running cluster to join (``"auto"``, ``"HOST:PORT"`` or ``"ray://HOST:PORT"``);
        None: ``$RAY_ADDRESS`` if set, else a private Ray instance started on this machine
        (listening on 127.0.0.1 only, in a temporary directory of its own, shut down and
        removed on exit). If this process is already connected to Ray, that connection is
        used and kept.
      cpus: CPUs of the private instance (default: this machine's).
      threads: threads (and CPUs) per task.
      max_retries: times Ray runs a batch again whose worker died (a lost node, a killed
        process); a batch's rows reach the driver once, when its task has returned.
    """

    def __init__(self, *, address: Optional[str] = None, cpus: Optional[int] = None, threads: int = 1,
                 max_retries: int = 3):
        self.address = address or os.environ.get("RAY_ADDRESS") or None
        self.cpus = cpus
        self.threads = max(1, threads)
        self.max_retries = max_retries
        self._ray: Any = None
        self._owned = False
        self._temp_dir: Optional[str] = None
        self._depth = 0
        self._sigterm: Any = None
        self.slots = 1

    # -- connection ------------------------------------------------------------------------
    def __enter__(self) -> RayExecutor:
        if self._depth == 0:
            self._connect()
        self._depth += 1
        return self

    def _connect(self) -> None:
        ray = self._ray = _import_ray()
        if not ray.is_initialized():
            # ray.init sets a SIGTERM handler of its own and leaves it: put back ours on exit
            self._sigterm = signal.getsignal(signal.SIGTERM) if threading.current_thread() is threading.main_thread() else None
            if self.address is None:
                self._start_private(ray)
            else:
                try:
                    ray.init(address=self.address, logging_level="WARNING")
                except (ConnectionError, RuntimeError, ValueError) as exc:
                    raise ExecutorError(f"--address {self.address}: cannot join the Ray cluster: "
                                        f"{' '.join(str(exc).split())[:300]}") from None
            self._owned = True
        cpus = float(ray.cluster_resources().get("CPU", 1.0))
        self.slots = max(1, int(cpus // self.threads))

    def _start_private(self, ray: Any) -> None:
        self._temp_dir = tempfile.mkdtemp(prefix="ppc-mujoco-ray-")
        # Ray announces a node by its network address even when asked for 127.0.0.1, unless
        # its single-machine switch is off (as on macOS and Windows): a private instance
        # needs no other machine to reach it.
        constants = getattr(getattr(ray, "_private", None), "ray_constants", None)
        saved = getattr(constants, "ENABLE_RAY_CLUSTER", None)
        if constants is not None and saved is not None:
            constants.ENABLE_RAY_CLUSTER = False
        try:
            ray.init(address="local", num_cpus=self.cpus or os.cpu_count() or 1, include_dashboard=False,
                     _temp_dir=self._temp_dir, object_store_memory=256 * 2**20, logging_level="WARNING")
        except BaseException:
            shutil.rmtree(self._temp_dir, ignore_errors=True)
            raise
        finally:
            if constants is not None and saved is not None:
                constants.ENABLE_RAY_CLUSTER = saved

    def __exit__(self, *exc: object) -> None:
        self._depth -= 1
        if self._depth > 0:
            return
        if self._owned and self._ray is not None:
            self._ray.shutdown()
            self._owned = False
            if self._sigterm is not None:
                signal.signal(signal.SIGTERM, self._sigterm)
        if self._temp_dir is not None:
            shutil.rmtree(self._temp_dir, ignore_errors=True)
            self._temp_dir = None

    # -- batches ------------------------------------------------------------------------------
    def batch_size(self, batch: int, runs: int) -> int:
        """At most ``batch`` runs a task, and small enough that every slot gets
        ``BATCHES_PER_SLOT`` tasks."""
        return max(1, min(batch, math.ceil(runs / (BATCHES_PER_SLOT * self.slots))))

    def run(self, task: Task, shared: Any, payloads: Iterable[tuple[Any, Any]], *, on_progress: OnProgress,
            interruption: Interruption) -> Generator[tuple[Any, Any], None, None]:
        ray = self._ray
        if ray is None:
            raise RuntimeError("RayExecutor.run outside `with executor:`")
        remote = ray.remote(_remote_batch).options(num_cpus=self.threads, max_retries=self.max_retries)
        board = ray.remote(ProgressBoard).options(num_cpus=0).remote()
        shared_ref = ray.put(shared)
        window = IN_FLIGHT_PER_SLOT * self.slots
        todo = iter(payloads)
        pending: dict[Any, Any] = {}  # ObjectRef -> key
        finished: list = []
        exhausted = False
        try:
            while True:
                while not exhausted and not interruption and len(pending) < window:
                    item = next(todo, None)
                    if item is None:
                        exhausted = True
                        break
                    key, payload = item
                    pending[remote.remote(task, shared_ref, key, payload, self.threads, board)] = key
                if not pending or interruption:
                    return
                ready, _ = ray.wait(list(pending), num_returns=1, timeout=0.5)
                if ready:
                    ready, _ = ray.wait(list(pending), num_returns=len(pending), timeout=0)
                for ref in ready:
                    key = pending.pop(ref)
                    try:
                        result = self._get(ref)
                    except Exception:
                        if interruption:  # a task that the signal (sent to the workers too, by Ctrl-C) ended
                            continue
                        raise
                    finished.append(key)
                    yield key, result
                for key, runs in ray.get(board.take.remote(finished)).items():
                    if key in pending.values():
                        on_progress(key, runs)
                finished = []
        finally:
            for ref in pending:
                ray.cancel(ref)  # a KeyboardInterrupt in the task, after its current block

    def _get(self, ref: Any) -> Any:
        ray = self._ray
        try:
            return ray.get(ref)
        except ray.exceptions.RayTaskError as exc:
            cause = getattr(exc, "cause", None)
            if isinstance(cause, PpcError):  # bad input or an unlike worker: one line, as locally
                raise cause from None
            raise
