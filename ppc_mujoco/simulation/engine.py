"""The engine: runs made ready (``prepare``) stepped by the one compiled loop
(``simulation.loop.run_rows``), a block of ``BLOCK`` control steps at a time.

A single run is a batch of one: ``simulate(scenario, sinks=...)`` and a sweep's
``run_scenarios(scenarios)`` both go through ``Batch``. Between blocks the engine, in
Python: evaluates the desired paths of the block (NumPy, each trajectory's ``evaluate``),
draws the block's sensing noise (``simulation.sensing``), turns the loop's event records into
``Event`` objects, hands the recorded steps to the sinks (each on a thread of its own, so
that encoding uses the other core while the next block is stepped), reports progress, and ends
the run cleanly on SIGINT or SIGTERM (``simulation.signals``).

Engines: ``mujoco`` (physics: ``mj_step1`` → law → ``ctrl`` → ``mj_step2``, then
``substeps − 1`` further ``mj_step1`` / ``mj_step2`` with the command held) and ``kinematic`` (the
paper's ideal plant ``q̇ = u``: ``q(t+T) = q(t) + T u`` exactly under the zero-order hold,
``x`` the model's site at ``q``). Runs of either engine may share a batch.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import queue
import threading
import time as _time
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import partial
from typing import Any, Optional, Protocol

import mujoco
import numpy as np

from ..arm.model import Arm, load_arm
from ..errors import PpcError, WriteError
from ..kernels import new_work
from ..kernels.events import EVENT_KINDS, INTERRUPTED, describe, max_per_step, new_event_buffer
from ..spec.scenario import Scenario
from . import record as R
from .loop import (
    COMPLETED,
    RUNNING,
    STOPPED,
    BoundArrays,
    Compiling,
    DesiredPath,
    LoopReady,
    Plant,
    Progress,
    Record,
    Sensing,
    ThreadData,
    compiled_for,
    loop_function,
    new_scratch,
    ready_loop,
)
from .natives import stage_timers_off
from .prepare import RunSetup, prepare
from .results import Event, RunResult, StepLog, metrics_of
from .sensing import SensingStreams
from .signals import Interruption, interruptions

__all__ = ["BLOCK", "Sink", "SinkThread", "Batch", "simulate", "run_scenarios", "group_key", "STATE_SPEC"]

#: Control steps per block: the loop's unit of work, of recording and of interruption.
BLOCK = 1000
#: Event records a run holds between two drains.
EVENT_CAPACITY = 256
#: Events a run keeps in memory (``RunResult.events``: the first ones); every event goes to the
#: sinks and is counted in ``RunResult.event_counts``, so that a run's memory does not grow
#: with its number of events either.
EVENTS_KEPT = 1000
#: The MuJoCo state a run carries from one block to the next (``mj_getState``).
STATE_SPEC = int(mujoco.mjtState.mjSTATE_INTEGRATION)


class Sink(Protocol):
    """Receives a run as it goes: ``begin`` before the first step, ``write`` each block of
    recorded steps (``{field: (R,) or (R, w)}`` per ``simulation.record.STEP_FIELDS``; the steps
    ``k`` with ``k mod record_every = 0``), ``event`` each event (before the block it happened
    in), ``end`` with the result.

    A sink that writes files may also have ``commit()``, called once every sink of the run has
    ended without error (move the finished files into place; with ``keep_earlier()``, called
    for every sink before the first ``commit``, the files are moved together or not at all:
    ``commit_all``), and ``abort()``, called instead if the run or any of its sinks failed
    (remove the unfinished files). A failed write is a
    ``WriteError`` (``errors.py``) naming the file; another ``OSError`` is turned into one."""

    def begin(self, setup: RunSetup) -> None: ...
    def write(self, block: dict[str, np.ndarray]) -> None: ...
    def event(self, ev: Event) -> None: ...
    def end(self, result: RunResult) -> None: ...


class SinkThread:
    """Calls one sink's methods in order on a thread of its own (each sink has one, so that
    the MCAP and Rerun encoders and the loop use the cores together); the first error is kept
    and re-raised by ``check``."""

    def __init__(self) -> None:
        self._queue: queue.Queue = queue.Queue(maxsize=8)
        self.error: Optional[BaseException] = None
        self._closed = False
        self._thread = threading.Thread(target=self._work, name="ppc-mujoco sinks", daemon=True)
        self._thread.start()

    def _work(self) -> None:
        while True:
            call = self._queue.get()
            if call is None:
                return
            if self.error is None:
                try:
                    call()
                except BaseException as exc:  # kept, raised in the engine's thread
                    self.error = exc

    def submit(self, call: Callable[[], None]) -> None:
        self._queue.put(call)

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self._queue.put(None)
            self._thread.join()

    def check(self) -> None:
        if self.error is not None:
            exc = self.error
            if isinstance(exc, OSError) and not isinstance(exc, PpcError):
                raise WriteError(exc.filename or "an output", exc.strerror or str(exc)) from None
            raise exc


class _Workers:
    """The sink threads of a run, by sink."""

    def __init__(self, threads: dict[int, SinkThread]):
        self.threads = threads

    def submit(self, sink: Sink, call: Callable[[], None]) -> None:
        self.threads[id(sink)].submit(call)

    def close(self) -> None:
        for t in self.threads.values():
            t.close()

    def check(self) -> None:
        for t in self.threads.values():
            t.check()


def group_key(setup: RunSetup) -> tuple:
    """Runs with equal keys can share a batch: one controller and chain, one model structure."""
    s = setup.scenario
    model = setup.arm.model
    return (setup.controller.name, str(s.model_path), s.joints, s.end_effector, s.task_axes, setup.kinematics.param_names,
            mujoco.mj_stateSize(model, STATE_SPEC), model.nq, model.nv, model.nu, model.nsite)


def _thread_data(data: mujoco.MjData) -> ThreadData:
    nv = len(data.qvel)
    return ThreadData(data._address, data.qpos, data.qvel, data.qacc, data.ctrl, data.actuator_force, data.site_xpos,
                      data.qfrc_bias, data.qfrc_passive, np.zeros(nv), np.zeros(nv), np.zeros(nv))


class Batch:
    """Runs of one group (``group_key``) stepped together; owns their ``MjData`` (one per
    thread), MuJoCo states, controller arrays and buffers.

    Args:
      setups: the runs, made ready by ``prepare``.
      threads: threads stepping them (each a share of the runs and an ``MjData`` of its own).
      recorded: indices of the runs whose steps go to sinks or to an in-memory log.
      keep_events: keep every run's events as ``Event`` objects (else only counts, and the
        event that stopped a run).
    """

    def __init__(self, setups: Sequence[RunSetup], *, threads: int = 1, recorded: Iterable[int] = (),
                 keep_events: bool = True):
        if not setups:
            raise ValueError("a batch needs at least one run")
        key = group_key(setups[0])
        for s in setups[1:]:
            if group_key(s) != key:
                raise ValueError(f"run {s.scenario.name} cannot share a batch with {setups[0].scenario.name} (group_key)")
        self.setups = list(setups)
        self.keep_events = keep_events
        B = len(setups)
        s0 = setups[0]
        n, m, p = s0.dims.n, s0.dims.m, len(s0.phi_true)
        self.n, self.m, self.p = n, m, p
        arm0 = s0.arm
        self.threads = max(1, min(threads, B))
        # MuJoCo: the runs' models and initial states; one MjData per thread.
        self._models = [s.arm.model for s in setups]
        size = mujoco.mj_stateSize(arm0.model, STATE_SPEC)
        state = np.zeros((B, size))
        templates: dict[int, mujoco.MjData] = {}
        for b, s in enumerate(setups):
            model = s.arm.model
            data = templates.setdefault(id(model), mujoco.MjData(model))
            s.arm.reset(data, s.scenario.q0)
            mujoco.mj_getState(model, data, state[b], STATE_SPEC)
        self._data = [mujoco.MjData(arm0.model) for _ in range(self.threads)]
        self._views = [_thread_data(d) for d in self._data]
        self.plant = Plant(
            model=np.array([mdl._address for mdl in self._models], dtype=np.int64),
            physics=np.array([s.scenario.engine == "mujoco" for s in setups], dtype=np.bool_),
            substeps=np.array([s.scenario.substeps for s in setups], dtype=np.int64),
            steps=np.array([s.scenario.n_steps for s in setups], dtype=np.int64),
            period=np.array([s.scenario.control_period for s in setups], dtype=float),
            state=state, state_spec=STATE_SPEC,
            q_ideal=np.array([s.scenario.q0 for s in setups], dtype=float).reshape(B, n),
            qpos_adr=np.ascontiguousarray(arm0.qpos_adr, dtype=np.int64),
            dof_adr=np.ascontiguousarray(arm0.dof_adr, dtype=np.int64),
            actuator=np.ascontiguousarray(arm0.actuator_ids, dtype=np.int64),
            ctrl_per_u=np.array([s.arm.ctrl_per_u for s in setups], dtype=float).reshape(B, n),
            gear=np.array([s.arm.gear for s in setups], dtype=float).reshape(B, n),
            site=int(arm0.site_id), task_axes=np.ascontiguousarray(arm0.task_axes, dtype=np.int64),
            timestep=np.array([mdl.opt.timestep for mdl in self._models], dtype=float),
        )
        # The law.
        self.par, self.st = s0.controller.pack([s.scenario.controller_params for s in setups], [s.dims for s in setups])
        self._work = [new_work(s0.kinematics.chain, n, m, p) for _ in range(self.threads)]
        self._scratch = [new_scratch(n, m, p) for _ in range(self.threads)]
        # Bounds and desired paths.
        bounds = [s.scenario.bounds for s in setups]
        self.bounds = BoundArrays(*(np.array([getattr(bd, f) for bd in bounds], dtype=float).reshape(B, m)
                                    for f in ("rho0", "rho_inf", "rate", "lower")))  # decay, lower_factor
        paths: dict[tuple, int] = {}
        of = np.zeros(B, dtype=np.int64)
        self._path_of: list[tuple] = []
        for b, s in enumerate(setups):
            k = (type(s.scenario.trajectory).__name__, s.scenario.trajectory.model_dump_json(), s.scenario.control_period)
            if k not in paths:
                paths[k] = len(paths)
                self._path_of.append((s.scenario.trajectory, s.scenario.control_period))
            of[b] = paths[k]
        self.path = DesiredPath(np.zeros((len(paths), BLOCK, m)), np.zeros((len(paths), BLOCK, m)), of)
        # Sensing.
        specs = [s.scenario.sensing for s in setups]
        on = np.array([sp is not None for sp in specs], dtype=np.bool_)
        rows = B if on.any() else 0
        depth = max([sp.latency_steps for sp in specs if sp is not None] + [0]) + 1
        self.streams = SensingStreams(specs)

        def per(getter: Callable[[Any], Any], width: int, default: Any) -> np.ndarray:
            return np.array([getter(sp) if sp is not None else default for sp in specs], dtype=float).reshape(B, width)

        self.sensing = Sensing(
            on=on,
            camera_noise=per(lambda sp: sp.x_noise, m, np.zeros(m)),
            latency=np.array([sp.latency_steps if sp else 0 for sp in specs], dtype=np.int64),
            sample=np.array([sp.sample_steps if sp else 1 for sp in specs], dtype=np.int64),
            dropout=np.array([sp.dropout if sp else 0.0 for sp in specs], dtype=float),
            encoder_noise=per(lambda sp: sp.q_noise, n, np.zeros(n)),
            camera_draw=np.zeros((rows, BLOCK, m)), dropout_draw=np.zeros((rows, BLOCK)),
            encoder_draw=np.zeros((rows, BLOCK, n)),
            ring=np.zeros((B, depth, m)), ring_lost=np.zeros((B, depth), dtype=np.bool_), held=np.zeros((B, m)),
        )
        # Records, figures, events.
        self.layout = R.layout(n, m, p)
        self.recorded = sorted(set(recorded))
        slot = np.full(B, -1, dtype=np.int64)
        slot[self.recorded] = np.arange(len(self.recorded))
        self.record = Record(np.zeros((len(self.recorded), BLOCK, self.layout.width)), slot, self.layout.named)
        self.record_every = np.array([s.scenario.record_every for s in setups], dtype=np.int64)
        self.figure_layout = R.figure_layout(n, m, p)
        self.progress = Progress(
            k_next=np.zeros(B, dtype=np.int64), status=np.full(B, RUNNING, dtype=np.int64),
            outside=np.zeros((B, m), dtype=np.bool_),
            stop_on_violation=np.array([s.scenario.on_violation == "stop" for s in setups], dtype=np.bool_),
            phi_true=np.array([s.phi_true for s in setups], dtype=float).reshape(B, p),
            figures=R.new_figures(B, self.figure_layout), figure_offsets=self.figure_layout.named,
            event_room=max_per_step(m, p),
        )
        self.events = new_event_buffer(B, EVENT_CAPACITY)
        self.loop_ready = LoopReady(0.0, False)
        self._run_rows: Callable[..., None] = loop_function()  # the dispatcher; compiled_for once ready
        self._rows = [np.arange(t, B, self.threads, dtype=np.int64) for t in range(self.threads)]

    # -- one block --------------------------------------------------------------------------
    def _fill_block(self, k0: int) -> None:
        steps = np.arange(k0, k0 + BLOCK)
        for g, (trajectory, period) in enumerate(self._path_of):
            x_d, xdot_d = trajectory.evaluate(steps * period)
            self.path.x_d[g] = x_d
            self.path.xdot_d[g] = xdot_d
        if self.sensing.on.any():
            self.streams.draw(k0, BLOCK, self.sensing.camera_draw, self.sensing.dropout_draw, self.sensing.encoder_draw)

    def _arguments(self, t: int, k0: int, k1: int) -> tuple:
        """``run_rows``'s arguments for thread ``t`` and the steps ``k0`` to ``k1``."""
        return (self._rows[t], k0, k1, self.plant, self._views[t], self.path, self.bounds, self.sensing, self.par,
                self.st, self.record, self.progress, self._work[t], self._scratch[t], self.events)

    def _step(self, k0: int, k1: int, pool: Optional[ThreadPoolExecutor]) -> None:
        run_rows = self._run_rows

        def call(t: int) -> None:
            run_rows(*self._arguments(t, k0, k1))

        if pool is None:
            call(0)
        else:
            list(pool.map(call, range(self.threads)))

    def run(self, *, sinks: Optional[dict[int, list[Sink]]] = None, keep_log: Iterable[int] = (),
            progress: Optional[Callable[[int], None]] = None, interruption: Optional[Interruption] = None,
            compiling: Optional[Compiling] = None) -> list[RunResult]:
        """Step every run to its end (or until SIGINT / SIGTERM); return their results in order.

        ``sinks[b]`` receive run ``b``'s steps and events (runs given to the constructor as
        ``recorded``); ``keep_log``: runs whose steps are also kept in memory
        (``RunResult.log``); ``progress(steps)`` after each block with the control steps
        advanced since the last call. ``interruption``: the note of SIGINT and SIGTERM the
        caller keeps (``simulation.signals.interruptions``); without one the batch keeps its own
        while it runs and until its sinks have ended. A signal ends the runs after the block
        it arrived in; every result then carries ``signum`` (runs that had finished keep
        their status, the others are ``interrupted``).

        The loop is made ready for the batch's types first (``loop.ready_loop``: compiled, or
        loaded from the cache), apart from the run's time (``RunResult.wall_time``); the time it
        took is each result's ``loop_ready``. ``compiling(expected)`` gives a context manager
        entered while the loop compiles (to tell the user: see ``ready_loop``). MuJoCo's
        per-stage timers are off meanwhile (``natives.stage_timers_off``).
        """
        with stage_timers_off():
            if interruption is None:
                with interruptions() as flag:
                    return self._run(sinks or {}, set(keep_log), progress, flag, compiling)
            return self._run(sinks or {}, set(keep_log), progress, interruption, compiling)

    def _run(self, sinks: dict[int, list[Sink]], keep: set[int], progress: Optional[Callable[[int], None]],
             flag: Interruption, compiling: Optional[Compiling] = None) -> list[RunResult]:
        B = len(self.setups)
        events: list[list[Event]] = [[] for _ in range(B)]
        counts: list[dict[str, int]] = [{} for _ in range(B)]
        last: list[Optional[Event]] = [None] * B
        blocks: dict[int, list[dict[str, np.ndarray]]] = {b: [] for b in keep}
        written = np.zeros(B, dtype=np.int64)
        workers = {id(s): SinkThread() for run in sinks.values() for s in run}
        worker = _Workers(workers) if workers else None
        pool = ThreadPoolExecutor(self.threads, thread_name_prefix="ppc-mujoco step") if self.threads > 1 else None
        stop = self.progress
        finished = False
        try:
            # a run's Ctrl-C while it compiles stops it at once: no step, no file is finished (a
            # sweep notes it, as always, and keeps the rows it has)
            with flag.acting() if sinks else contextlib.nullcontext():
                self.loop_ready = ready_loop(self._arguments(0, 0, 0), compiling)
            self._run_rows = compiled_for(self._arguments(0, 0, 0))
            wall0 = _time.perf_counter()
            for k0 in range(0, int(self.plant.steps.max()), BLOCK):
                if flag and sinks and not int(stop.k_next.sum()):
                    raise KeyboardInterrupt  # before the first step: the files are removed, earlier ones kept
                if flag or not np.any(stop.status == RUNNING):
                    break
                k1 = k0 + BLOCK
                before = int(stop.k_next.sum())
                self._fill_block(k0)
                while True:
                    self._step(k0, k1, pool)
                    self._drain(events, counts, last, sinks, worker)
                    ends = np.minimum(k1, self.plant.steps)
                    if not np.any((stop.status == RUNNING) & (stop.k_next < ends)):
                        break
                self._hand_over(k0, written, sinks, blocks, worker)
                if progress is not None:
                    progress(int(stop.k_next.sum()) - before)
                if worker is not None:
                    worker.check()
            wall = _time.perf_counter() - wall0
            results = [self._result(b, events[b], counts[b], last[b], blocks.get(b), wall, flag) for b in range(B)]
            if worker is not None:
                for b, result in enumerate(results):
                    for s in sinks.get(b, []):
                        if result.status == "interrupted":
                            worker.submit(s, partial(s.event, result.events[-1]))
                        worker.submit(s, partial(s.end, result))
                worker.close()
                worker.check()
                commit_all([s for run in sinks.values() for s in run])
            finished = True
        except WriteError as exc:
            raise exc.noted(self._stopped_note(sinks)) from None
        finally:
            if worker is not None:
                worker.close()
            if pool is not None:
                pool.shutdown()
            if not finished:
                abort(s for run in sinks.values() for s in run)
        return results

    def _stopped_note(self, sinks: dict[int, list[Sink]]) -> str:
        """What became of a run whose sink failed, for the ``WriteError``."""
        done = [int(self.progress.k_next[b]) for b in sinks]
        period = self.setups[next(iter(sinks))].scenario.control_period if sinks else 0.0
        at = f" after {done[0]} control steps (at t = {done[0] * period:.3f} s)" if len(done) == 1 else ""
        return f"the run ended{at} and its unfinished files were removed; earlier files are left as they were"

    def _drain(self, events: Any, counts: Any, last: Any, sinks: Any, worker: Any) -> None:
        ev = self.events
        for b in np.flatnonzero(ev.held):
            setup = self.setups[b]
            period = setup.scenario.control_period
            keep = self.keep_events or b in sinks
            recs = ev.records[b, : ev.held[b]]
            for code, k, index, a, c in recs:
                kind = EVENT_KINDS[int(code)][0]
                counts[b][kind] = counts[b].get(kind, 0) + 1
                if keep:
                    _, message = describe(int(code), k * period, int(index), a, c, setup.param_names)
                    event = Event(k * period, kind, message)
                    if len(events[b]) < EVENTS_KEPT:
                        events[b].append(event)
                    for s in sinks.get(b, []):
                        worker.submit(s, partial(s.event, event))
            code, k, index, a, c = recs[-1]
            last[b] = Event(k * period, *describe(int(code), k * period, int(index), a, c, setup.param_names))
            ev.held[b] = 0

    def _hand_over(self, k0: int, written: Any, sinks: Any, blocks: Any, worker: Any) -> None:
        """Give the block's recorded steps (each run's every ``record_every``-th) to the sinks and
        the in-memory logs."""
        for b in self.recorded:
            lo, hi = int(written[b]), int(self.progress.k_next[b])
            if hi <= lo:
                continue
            every = int(self.record_every[b])
            first = lo + (-lo) % every  # the first step at or after lo that is recorded
            written[b] = hi
            if first >= hi:
                continue
            rows = self.record.rows[self.record.slot[b], first - k0:hi - k0:every].copy()
            block = R.columns_of(rows, self.layout)
            for s in sinks.get(b, []):
                worker.submit(s, partial(s.write, block))
            if b in blocks:
                blocks[b].append(block)

    def _result(self, b: int, events: Any, counts: Any, last: Any, blocks: Any, wall: Any, flag: Interruption) -> RunResult:
        setup = self.setups[b]
        period = setup.scenario.control_period
        metrics = metrics_of(self.progress.figures[b], self.figure_layout, period)
        status_code = int(self.progress.status[b])
        reason = ""
        if status_code == COMPLETED:
            status, message = "completed", f"ran {metrics.steps} steps"
        elif status_code == STOPPED:
            status, reason = "stopped", last.kind if last is not None else "stopped"
            message = last.message if last is not None else "stopped"
        else:
            status = "interrupted"
            t_last = (metrics.steps - 1) * period if metrics.steps else 0.0
            kind, message = describe(INTERRUPTED, t_last, 0, metrics.steps, 0.0)
            event = Event(t_last, kind, message)
            events.append(event)
            counts[kind] = counts.get(kind, 0) + 1
            reason = kind
        log = None
        if blocks is not None:
            widths = {f.name: int(w) for f, w in zip(self.layout.fields, self.layout.widths)}
            log = StepLog(blocks, widths)
        return RunResult(setup, status, message, reason, events, dict(counts), metrics, wall, log, flag.signum,
                         self.loop_ready)


def abort(sinks: Iterable[Sink]) -> None:
    """Let each sink remove what it wrote (``abort``, if it has one); never raises."""
    for s in sinks:
        cancel = getattr(s, "abort", None)
        if cancel is not None:
            with contextlib.suppress(Exception):  # already failing: the first error is the one reported
                cancel()


def commit_all(sinks: Sequence[Sink]) -> None:
    """Put the finished files of ``sinks`` in place together or not at all: every sink's
    ``keep_earlier`` (its destination checked, the file there kept aside) before the first
    ``commit``; if one fails, the sinks moved are undone (their earlier files back, new ones
    where there were none removed) and the error raised; the earlier files are dropped once the
    last move is done."""
    movers: list[Any] = [s for s in sinks if getattr(s, "commit", None) is not None]
    kept: list[Any] = []
    moved: list[Any] = []
    try:
        for s in movers:
            keep = getattr(s, "keep_earlier", None)
            kept.append(keep() if keep is not None else None)
        for s, earlier in zip(movers, kept):
            s.commit()
            moved.append(earlier)
    except BaseException as exc:
        lost = []
        for earlier in reversed(moved):
            if earlier is not None:
                try:
                    earlier.restore()
                except WriteError:
                    lost.append(str(earlier.path))
        if lost and isinstance(exc, WriteError):
            raise exc.noted(f"{', '.join(lost)} could not be put back as it was") from None
        raise
    finally:
        for earlier in kept:
            if earlier is not None:
                earlier.drop()


def _begin(sinks: Sequence[Sink], setup: RunSetup) -> None:
    """``begin`` each sink; if one fails, the sinks begun are aborted and a ``WriteError`` raised."""
    for i, s in enumerate(sinks):
        try:
            s.begin(setup)
        except BaseException as exc:
            abort(sinks[: i + 1])
            if isinstance(exc, OSError) and not isinstance(exc, PpcError):
                where = exc.filename or getattr(s, "path", "an output")
                raise WriteError(where, exc.strerror or str(exc), "nothing was run") from None
            if isinstance(exc, WriteError):
                raise exc.noted("nothing was run") from None
            raise


def simulate(scenario: Scenario | RunSetup, *, sinks: Sequence[Sink] = (), progress: Optional[Callable[[int], None]] = None,
             keep_log: bool = True, compiling: Optional[Compiling] = None) -> RunResult:
    """Run ``scenario`` (a batch of one; a ``RunSetup`` is one ``prepare`` made already);
    feed its steps and events to ``sinks`` as it goes.

    ``progress(steps)`` is called after each block with the control steps advanced;
    ``keep_log=False`` keeps no steps in memory (the result's figures are computed as the
    run goes; memory is then set by the block, not the duration). SIGINT or SIGTERM ends
    the run after the current block: the sinks receive every step and an ``interrupted``
    event, and ``RunResult.signum`` says which signal it was (also for a signal that came
    after the last block, while the files were finished: they are whole, and the caller
    still ends as interrupted). ``compiling``: see ``Batch.run``.
    """
    setup = scenario if isinstance(scenario, RunSetup) else prepare(scenario)
    sinks = list(sinks)
    with interruptions() as flag:  # from the first file created to the last one finished
        _begin(sinks, setup)
        try:
            batch = Batch([setup], recorded=[0] if (sinks or keep_log) else [])
        except BaseException:
            abort(sinks)
            raise
        result = batch.run(sinks={0: sinks}, keep_log=[0] if keep_log else [], progress=progress, interruption=flag,
                           compiling=compiling)[0]
    if flag.signum is not None and result.signum is None:  # it came while the files were finished: they are whole
        result = dataclasses.replace(result, signum=flag.signum)
    return result


@dataclass
class _ArmCache:
    arms: dict

    def get(self, s: Scenario) -> Arm:
        key = s.arm_key
        if key not in self.arms:
            self.arms[key] = load_arm(s)
        return self.arms[key]


def run_scenarios(scenarios: Iterable[Scenario], *, threads: int = 0, batch: int = 1000,
                  progress: Optional[Callable[[int], None]] = None, interruption: Optional[Interruption] = None,
                  compiling: Optional[Compiling] = None) -> Iterator[tuple[int, RunResult]]:
    """Run many scenarios, ``batch`` at a time, grouped into batches that share a model and a
    controller; yield ``(index, result)`` for each (in run order within a batch). Runs keep
    no steps and no events (their counts and the one that stopped them). ``threads = 0``:
    one per CPU. A scenario that cannot start raises ``ScenarioError``.

    SIGINT or SIGTERM (noted in ``interruption`` if the caller keeps one, else by each batch
    while it runs) ends the runs after the block it arrived in: that batch's results carry
    ``signum``, and no later batch starts. ``compiling``: see ``Batch.run``."""
    threads = threads or os.cpu_count() or 1
    cache = _ArmCache({})
    chunk: list[tuple[int, Scenario]] = []
    stopped = False

    def flush() -> Iterator[tuple[int, RunResult]]:
        nonlocal stopped
        groups: dict[tuple, list[tuple[int, RunSetup]]] = {}
        for i, s in chunk:
            setup = prepare(s, arm=cache.get(s))
            groups.setdefault(group_key(setup), []).append((i, setup))
        chunk.clear()
        for members in groups.values():
            if stopped:
                return
            results = Batch([st for _, st in members], threads=threads, keep_events=False).run(
                progress=progress, interruption=interruption, compiling=compiling)
            yield from zip((i for i, _ in members), results)
            stopped = any(r.signum is not None for r in results)

    for i, s in enumerate(scenarios):
        if stopped:
            return
        chunk.append((i, s))
        if len(chunk) >= batch:
            yield from flush()
    if chunk and not stopped:
        yield from flush()
