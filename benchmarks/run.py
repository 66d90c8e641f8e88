"""Benchmarks: ratios against bare MuJoCo stepping, measured in the same process (or, for
whole processes, against a bare process on the same model).

    python -m benchmarks.run [loop|full|live|process|rrdprocess|sweep|executors|startup|all ...] [--steps N] [--runs B] [--repeat R]

from the repository root (prefix ``env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE`` where
those are set). Each part prints a markdown table; ``benchmarks/README.md`` holds the
results and how they were taken. Nothing here is a test: no threshold is asserted.

* ``loop``: every shipped scenario (``spec.shipped``), the engine without sinks against MuJoCo's own C rollout
  of the run's own commands (``mujoco.rollout.rollout`` through ``arm.replay.CommandReplay``, one
  thread: the anchor; the commands from a run of the same scenario without sinks, before the
  timing) and a bare Python loop of ``mj_step1`` / ``ctrl`` / ``mj_step2`` (+ the scenario's
  substeps) of the same commands, on the same compiled model, the same steps and substeps, in
  rounds; beside them the old anchor, the rollout with every ctrl held at 0.1.
* ``full``: the same with the MCAP and Rerun sinks.
* ``sinks``: the paper scenario (``--scenario``) with no sinks, the MCAP sink only, the Rerun
  sink only and both, in rounds: µs per control step of the whole ``simulate`` call and the
  marginal µs per step (runs of ``--steps`` and a tenth of it differenced, so that a run's
  fixed cost, its sinks' ``begin`` and ``end`` and the files' finishing, is not counted).
* ``gil``: whether the compiled loop releases the GIL while it steps: a Python thread counts
  while the main thread steps the paper scenario through the engine's compiled entry point,
  and while it runs Python for as long (increments per second in each).
* ``live``: the paper scenario with its files, against the same also streamed live to a web
  viewer (``ppc-mujoco run --serve-web``), and streamed alone.
* ``process``: ``ppc-mujoco run`` of the paper scenario for 200 s (``--all-scenarios``: and of every
  shipped scenario at its own duration), the whole process, wall and CPU,
  against a bare process that imports MuJoCo and steps the same model as many times.
* ``rrdprocess`` (not in ``all``): the prototype of ``benchmarks/rrd_process.py`` (the Rerun sink in a
  process of its own, started first) against today's command on the 200 s paper run, wall and CPU.
* ``sweep``: a sweep of each kind (paper, constant gain, funnel, sensing, three_dof,
  redundant, kinematic engine) on the batched engine against bare ``mujoco.batch.Batch``
  stepping of the same model, runs, steps and threads.
* ``executors``: the shipped ``phi_hat0.yaml`` sweep with the local executor and through
  Ray on this machine, runs per second, and the overhead of a batch (``benchmarks/executors.py``).
* ``startup``: ``ppc-mujoco run scenarios/paper.yaml`` with an empty compilation cache
  (compilation included) and again with the cache filled, wall and CPU seconds; then the
  whole process by part, wall and CPU (the interpreter, the command line's import, the
  scenario's load, ``prepare``, the sinks, numba's load of the cached loop, the steps, the
  files' finishing, the exit: ``benchmarks/startup_driver.py``) and the imports by package
  (``python -X importtime``).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import os
import platform
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path

import mujoco
import numpy as np
from mcap.writer import CompressionType
from mujoco.batch import Batch
from mujoco.rollout import Rollout

from benchmarks.executors import bench_executors, print_executors
from benchmarks.process import (
    bench_process,
    bench_rrd_process,
    bench_startup,
    bench_startup_parts,
    print_process,
    print_rrd_process,
    print_startup,
)
from ppc_mujoco.apps.viewer import WebViewer
from ppc_mujoco.arm.replay import CommandReplay
from ppc_mujoco.simulation.engine import BLOCK, Sink, run_scenarios, simulate
from ppc_mujoco.simulation.engine import Batch as EngineBatch
from ppc_mujoco.simulation.loop import compiled_for, ready_loop
from ppc_mujoco.simulation.natives import stage_timers_off
from ppc_mujoco.simulation.prepare import RunSetup, prepare
from ppc_mujoco.sinks.mcap import McapSink
from ppc_mujoco.sinks.rerun import RerunSink
from ppc_mujoco.spec.scenario import Scenario
from ppc_mujoco.spec.shipped import names as shipped_names
from ppc_mujoco.spec.variants import variant

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
#: Every shipped scenario (``spec.shipped``), the paper's first: the rows of ``loop`` and ``full``.
SHIPPED = ("paper", *sorted(set(shipped_names("scenario")) - {"paper"}))
SWEEP_KINDS: dict[str, tuple[str, dict]] = {
    "paper": ("paper", {}),
    "constant gain": ("paper_constant_gain", {}),
    "funnel": ("funnel", {}),
    "sensing": ("paper", {"sensing.seed": 1, "sensing.camera.noise": 0.0002, "sensing.camera.latency_steps": 2}),
    "three_dof": ("three_dof", {}),
    "redundant": ("three_link_redundant", {}),
    "kinematic engine": ("paper", {"engine": "kinematic"}),
}


def _best(fn: Callable[[], object], repeat: int) -> float:
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return min(out)


def _rounds(fns: dict[str, Callable[[], object]], repeat: int) -> tuple[dict[str, float], dict[str, float]]:
    """Each of ``fns`` timed ``repeat`` times, in rounds (one call of each per round), so that
    a slow spell of the (shared) machine slows all alike: ``(seconds, ratio)`` by name, the
    median of each one's times and of its per-round ratios to the first of ``fns``."""
    times: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(repeat):
        for name, fn in fns.items():
            times[name].append(_best(fn, 1))
    first = np.asarray(next(iter(times.values())))
    return ({name: float(np.median(t)) for name, t in times.items()},
            {name: float(np.median(np.asarray(t) / first)) for name, t in times.items()})


def _paired(bare: Callable[[], object], ours: Callable[[], object], repeat: int) -> tuple[float, float, float]:
    """``(bare, ours, ratio)``: each timed ``repeat`` times, alternately (``_rounds``); the
    median of each and of the per-round ratios."""
    seconds, ratio = _rounds({"bare": bare, "ours": ours}, repeat)
    return seconds["bare"], seconds["ours"], ratio["ours"]


def _for_steps(name: str, steps: int, **overrides) -> Scenario:
    """The shipped scenario ``name`` lengthened to ``steps`` control steps; it runs on past a
    broken bound (``on_violation: continue``) so that every scenario runs every step."""
    s = variant(SCENARIOS / f"{name}.yaml", {"on_violation": "continue", **overrides})
    return dataclasses.replace(s, duration=steps * prepare(s).scenario.control_period)


def replay_loop(replay: CommandReplay, substeps: int) -> None:
    """The Python loop of the run's own ctrl: from the replay's start state, ``mj_step1`` /
    ``ctrl`` (the hold's, ``replay.control``) / ``mj_step2`` (+ ``substeps - 1`` ``mj_step``)."""
    model = replay.model
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, replay.start, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    data.qacc_warmstart[:] = replay.warmstart
    data.mocap_pos[:], data.mocap_quat[:] = replay.mocap_start()  # as the rollout's rows hold them
    ctrl = data.ctrl
    s1, s2, step = mujoco.mj_step1, mujoco.mj_step2, mujoco.mj_step
    for held in replay.control[::substeps]:
        s1(model, data)
        ctrl[:] = held
        s2(model, data)
        for _ in range(substeps - 1):
            step(model, data)


def rollout_stepper(model: mujoco.MjModel, qpos_adr, q0, n_steps: int, substeps: int,
                    timers: bool = False) -> Callable[[], object]:
    """The old anchor (main's until the fifth pass), ctrl held at 0.1: ``mujoco.rollout`` of
    ``n_steps × substeps`` physics steps from the scenario's start, one thread (no thread
    pool), in MuJoCo's C loop with no Python per step; MuJoCo's stage timers off, as the engine
    steps (``timers=True``: on, as ``import mujoco`` leaves them). Its arrays (the start state,
    the control, the states it writes) are made here, before the timing."""
    data = mujoco.MjData(model)
    data.qpos[qpos_adr] = q0
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    start = np.empty((1, mujoco.mj_stateSize(model, spec)))
    mujoco.mj_getState(model, data, start[0], spec)
    nstep = n_steps * substeps
    control = np.full((1, nstep, model.nu), 0.1)
    state = np.empty((1, nstep, start.shape[1]))
    sensordata = np.empty((1, nstep, model.nsensordata))
    roll = Rollout(nthread=0)

    def run() -> None:
        with contextlib.nullcontext() if timers else stage_timers_off():
            roll.rollout(model, data, start, control, state=state, sensordata=sensordata)

    return run


def replay_stepper(replay: CommandReplay, timers: bool = False) -> Callable[[], object]:
    """**The anchor**: the run's own commands through ``mujoco.rollout`` (``arm.replay``: the
    same model, start state, physics steps and ctrl as the run, one thread, no Python per
    step), MuJoCo's stage timers off as the engine steps (``timers=True``: on)."""
    def run() -> None:
        with contextlib.nullcontext() if timers else stage_timers_off():
            replay.run()

    return run


def run_commands(s: Scenario) -> np.ndarray:
    """``(K, n)`` the commands ``u`` of a run of ``s`` without sinks (for the replays; not timed)."""
    return simulate(s, keep_log=True).kept_log().column("u")


def _run_with_sinks(s: Scenario | RunSetup, stem: Path | None) -> None:
    """``simulate(s)``, with the MCAP and Rerun sinks writing ``stem.mcap`` and ``stem.rrd`` if ``stem``."""
    sinks: list[Sink] = [McapSink(stem.with_suffix(".mcap")), RerunSink(stem.with_suffix(".rrd"))] if stem is not None else []
    simulate(s, sinks=sinks, keep_log=False)


def bench_loop(steps: int, repeat: int, sinks: bool, every: int = 1) -> list[dict]:
    """Every shipped scenario against the rollout of its own commands (``replay_stepper``: the
    anchor), and against the old anchor (``rollout_stepper``: ctrl held at 0.1) in the same
    rounds; ``every``: the sinks record every k-th step (``output.every``)."""
    recorded = {"output.every": every} if every > 1 else {}
    rows = []
    tmp = Path(tempfile.mkdtemp())
    for name in SHIPPED:
        s = _for_steps(name, steps, **recorded)
        setup = prepare(s)
        # compile / load once: the loop and, for ``full``, the sinks' compiled encoders (not in the first round)
        _run_with_sinks(setup.with_duration(10 * setup.scenario.control_period), tmp / f"{name}_warm" if sinks else None)
        arm, resolved = setup.arm, setup.scenario
        u = run_commands(s)  # the run's own commands (a run that stops early is replayed as far as it went)
        done = len(u)
        short = max(1, done // 10)
        replay, replay_short = CommandReplay(arm, resolved.q0, u, resolved.substeps), \
            CommandReplay(arm, resolved.q0, u[:short], resolved.substeps)
        fns: dict[str, Callable[[], object]] = {
            "rollout": replay_stepper(replay),
            "timed": replay_stepper(replay, timers=True),
            "constant": rollout_stepper(arm.model, arm.qpos_adr, resolved.q0, done, resolved.substeps),
            "bare": partial(replay_loop, replay, resolved.substeps),
            "ours": partial(_run_with_sinks, s, tmp / name if sinks else None),
            "rollout_short": replay_stepper(replay_short),
            "ours_short": partial(_run_with_sinks, _for_steps(name, short, **recorded), tmp / name if sinks else None)}
        times: dict[str, list[float]] = {k: [] for k in fns}
        for _ in range(repeat):
            for k, fn in fns.items():
                times[k].append(_best(fn, 1))
        t = {k: np.asarray(v) for k, v in times.items()}
        # marginal: the long run less the short one over the steps between (a run's fixed cost not counted)
        ours_m, roll_m = (t["ours"] - t["ours_short"]) / (done - short), (t["rollout"] - t["rollout_short"]) / (done - short)
        rows.append({"scenario": name, "steps": done, "substeps": resolved.substeps,
                     **{f"{k}_us": float(np.median(t[k])) / done * 1e6 for k in ("rollout", "timed", "constant", "bare", "ours")},
                     **{f"{k}_x": float(np.median(t[k] / t["rollout"])) for k in ("timed", "constant", "bare", "ours")},
                     "ours_old_x": float(np.median(t["ours"] / t["constant"])),
                     "ours_marginal_us": float(np.median(ours_m)) * 1e6, "rollout_marginal_us": float(np.median(roll_m)) * 1e6,
                     "marginal_x": float(np.median(ours_m / roll_m))})
    return rows


#: The sink sets of ``sinks``: name and the sinks it writes into ``stem.*``.
SINK_SETS: dict[str, Callable[[Path], list]] = {
    "no sinks": lambda stem: [],
    "MCAP only": lambda stem: [McapSink(stem.with_suffix(".mcap"))],
    "MCAP only, chunks not compressed": lambda stem: [McapSink(stem.with_suffix(".mcap"), compression=CompressionType.NONE)],
    ".rrd only": lambda stem: [RerunSink(stem.with_suffix(".rrd"))],
    "MCAP + .rrd": lambda stem: [McapSink(stem.with_suffix(".mcap")), RerunSink(stem.with_suffix(".rrd"))],
}


def _wall_and_cpu(fn: Callable[[], object]) -> tuple[float, float]:
    """Wall seconds of ``fn()`` and the CPU seconds of the process meanwhile (every thread)."""
    t0, c0 = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - t0, time.process_time() - c0


def bench_sinks(name: str, steps: int, repeat: int) -> list[dict]:
    """The scenario ``name`` for ``steps`` and ``steps // 10`` control steps with each of
    ``SINK_SETS``, all in the same rounds: µs/step of the long run (the whole ``simulate``
    call), the marginal µs/step (long − short over the steps between) of wall and of the
    process's CPU (all threads: what the sinks cost where no core is free for their
    threads), each the median of its rounds; the sinks' cost is each set's marginal less
    that of no sinks, round by round."""
    tmp = Path(tempfile.mkdtemp())
    short = max(1, steps // 10)
    long_s, short_s = _for_steps(name, steps), _for_steps(name, short)
    warm = prepare(long_s)
    for make in SINK_SETS.values():  # the loop and the sinks' compiled encoders loaded
        simulate(warm.with_duration(10 * warm.scenario.control_period), sinks=make(tmp / "warm"), keep_log=False)
    fns: dict[str, Callable[[], object]] = {}
    for label, make in SINK_SETS.items():
        for length, s in (("long", long_s), ("short", short_s)):
            fns[f"{label}|{length}"] = partial(lambda s, make: simulate(s, sinks=make(tmp / "run"), keep_log=False),
                                               s, make)
    times: dict[str, list[tuple[float, float]]] = {k: [] for k in fns}
    for _ in range(repeat):
        for k, fn in fns.items():
            times[k].append(_wall_and_cpu(fn))
    rows = []
    base: dict[str, np.ndarray] = {}
    for label in SINK_SETS:
        long_t, short_t = np.asarray(times[f"{label}|long"]), np.asarray(times[f"{label}|short"])
        marginal = (long_t - short_t) / (steps - short) * 1e6  # (rounds, wall / CPU)
        base = base or {"marginal": marginal}
        added = np.median(marginal - base["marginal"], axis=0)
        rows.append({"sinks": label, "whole_us": float(np.median(long_t[:, 0])) / steps * 1e6,
                     "marginal_us": float(np.median(marginal[:, 0])), "added_us": float(added[0]),
                     "cpu_us": float(np.median(marginal[:, 1])), "cpu_added_us": float(added[1])})
    return rows


def bench_gil(steps: int) -> dict:
    """Increments per second of a Python thread counting while the main thread steps the paper
    scenario ``steps`` control steps block by block through the loop's compiled entry point
    (as the engine does), and while the main thread runs Python for as long: near the same
    (or more) if the compiled loop releases the GIL, near none if it held it."""
    setup = prepare(_for_steps("paper", steps))
    batch = EngineBatch([setup])
    ready_loop(batch._arguments(0, 0, 0))
    run = compiled_for(batch._arguments(0, 0, 0))
    count, stop = [0], threading.Event()

    def counter() -> None:
        while not stop.is_set():
            count[0] += 1

    thread = threading.Thread(target=counter)
    thread.start()
    try:
        time.sleep(0.05)
        with stage_timers_off():
            c0, t0 = count[0], time.perf_counter()
            for k0 in range(0, steps, BLOCK):
                batch._fill_block(k0)
                run(*batch._arguments(0, k0, k0 + BLOCK))
            c1, t1 = count[0], time.perf_counter()
        x = 0
        while time.perf_counter() - t1 < t1 - t0:
            x += 1
        c2, t2 = count[0], time.perf_counter()
    finally:
        stop.set()
        thread.join()
    return {"loop_s": t1 - t0, "during_loop": (c1 - c0) / (t1 - t0), "during_python": (c2 - c1) / (t2 - t1)}


def bench_live(steps: int, repeat: int) -> dict:
    """The paper scenario with the MCAP and .rrd sinks, against the same streamed live to a
    ``rerun --serve-web`` server as it goes (``ppc-mujoco run --serve-web``: blocks of 1000
    steps), in rounds alternately; also the .rrd alone against it streamed."""
    tmp = Path(tempfile.mkdtemp())
    s = _for_steps("paper", steps)
    setup = prepare(s)
    simulate(setup.with_duration(10 * setup.scenario.control_period), keep_log=False)
    viewer = WebViewer.start(None)
    try:
        def files() -> None:
            simulate(s, sinks=[McapSink(tmp / "a.mcap"), RerunSink(tmp / "a.rrd")], keep_log=False)

        def live() -> None:
            simulate(s, sinks=[McapSink(tmp / "b.mcap"), RerunSink(tmp / "b.rrd", live=[viewer.grpc_url])], keep_log=False)

        def live_only() -> None:
            simulate(s, sinks=[RerunSink(None, live=[viewer.grpc_url])], keep_log=False)

        base, streamed, ratio = _paired(files, live, repeat)
        only = _best(live_only, repeat)
    finally:
        viewer.stop()
    return {"steps": steps, "files_us": base / steps * 1e6, "live_us": streamed / steps * 1e6, "ratio": ratio,
            "live_only_us": only / steps * 1e6}


def bare_batch(model: mujoco.MjModel, qpos_adr, q0, nsim: int, n_steps: int, substeps: int, threads: int) -> None:
    """The baseline: ``mujoco.batch.Batch`` stepping ``nsim`` copies, ``ctrl`` written each
    control step, ``substeps`` physics steps per control step."""
    b = Batch(model, nsim, nthread=threads)
    b.bind("qpos")[:, qpos_adr] = q0
    ctrl = b.bind("ctrl")
    stage = int(mujoco.mjtStage.mjSTAGE_VEL)
    b.forward(stage=stage)
    for _ in range(n_steps):
        ctrl[:] = 0.1
        b.step(None, nstep=substeps, stage=stage)


def _sweep(scenarios: list[Scenario], threads: int, batch: int) -> None:
    for _ in run_scenarios(scenarios, threads=threads, batch=batch):
        pass


def bench_sweep(runs: int, steps: int, threads: int, repeat: int) -> list[dict]:
    rows = []
    rng = np.random.default_rng(1)
    for kind, (name, overrides) in SWEEP_KINDS.items():
        base = _for_steps(name, steps, **overrides)
        phi0 = np.asarray(base.controller_params.phi_hat0)  # type: ignore[attr-defined]
        draws = phi0 * rng.uniform(0.9, 1.1, (runs, len(phi0)))
        scenarios = [dataclasses.replace(base, controller_params=base.controller_params.model_copy(
            update={"phi_hat0": d.tolist()})) for d in draws]
        setup = prepare(base)
        list(run_scenarios(scenarios[:2], threads=threads))  # compile / load once
        bare, ours, ratio = _paired(
            partial(bare_batch, setup.arm.model, setup.arm.qpos_adr, setup.scenario.q0, runs, steps, setup.scenario.substeps,
                    threads),
            partial(_sweep, scenarios, threads, runs), repeat)
        rows.append({"kind": kind, "runs": runs, "steps": steps, "bare_s": bare, "ours_s": ours, "throughput_ratio": 1 / ratio,
                     "ours_steps_per_s": runs * steps / ours})
    return rows


def machine() -> str:
    cpu = next((line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo") if line.startswith("model name")),
               platform.processor())
    load = os.getloadavg()[0]
    return (f"{cpu}, {os.cpu_count()} cores (load {load:.2f}), Python {platform.python_version()}, "
            f"MuJoCo {mujoco.__version__}, NumPy {np.__version__}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.run")
    p.add_argument("what", nargs="*", default=["all"],
                   choices=["loop", "full", "sinks", "gil", "live", "process", "rrdprocess", "sweep", "executors", "startup", "all"])
    p.add_argument("--steps", type=int, default=100_000, help="loop/full: control steps per run (default 100000)")
    p.add_argument("--scenario", default="paper", help="sinks: the shipped scenario (default paper)")
    p.add_argument("--runs", type=int, default=500, help="sweep: runs (default 500)")
    p.add_argument("--sweep-steps", type=int, default=2000, help="sweep: control steps per run (default 2000)")
    p.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    p.add_argument("--every", type=int, default=1, help="full: the sinks record every k-th step (output.every; default 1)")
    p.add_argument("--repeat", type=int, default=5, help="rounds of bare and ours, alternately; medians (default 5)")
    p.add_argument("--warm-only", action="store_true", help="startup: skip the run with an empty compilation cache")
    p.add_argument("--ray-cpus", type=int, help="executors: CPUs of the private Ray instance (default: all)")
    p.add_argument("--python", default=sys.executable,
                   help="process, startup: the interpreter of the processes (default: this one), e.g. a virtualenv's")
    p.add_argument("--all-scenarios", action="store_true",
                   help="process: every shipped scenario at its own duration too, each against its bare process")
    p.add_argument("--before", type=Path,
                   help="process: also run the command from this tree (e.g. a worktree of the commit before), same "
                        "rounds; startup: its start-up by part too")
    a = p.parse_args(argv)
    print(f"machine: {machine()}\n")
    for part, sinks in (("loop", False), ("full", True)):
        if {part, "all"} & set(a.what):
            recorded = f" (every {a.every}th step recorded)" if sinks and a.every > 1 else ""
            title = ("engine, MCAP and .rrd sinks" if sinks else "engine, no sinks") + recorded
            print(f"## {part}: {title}, {a.steps:,} control steps, against mujoco.rollout of the run's own commands "
                  "(one thread) and a mj_step1/mj_step2 Python loop of them\n")
            print("| scenario | substeps | rollout [µs/step] | rollout, stage timers on [µs/step] | rollout, ctrl 0.1 "
                  "(old anchor) [µs/step] | Python loop [µs/step] | ppc-mujoco [µs/step] | timers on × rollout | "
                  "old anchor × rollout | Python loop × rollout | **ppc-mujoco × rollout** | ppc-mujoco × old anchor | "
                  "rollout, marginal [µs/step] | ppc-mujoco, marginal [µs/step] | **marginal × rollout** |\n"
                  "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
            rows = bench_loop(a.steps, a.repeat, sinks, a.every if sinks else 1)
            for r in rows:
                print(f"| {r['scenario']} | {r['substeps']} | {r['rollout_us']:.2f} | {r['timed_us']:.2f} | "
                      f"{r['constant_us']:.2f} | {r['bare_us']:.2f} | {r['ours_us']:.2f} | {r['timed_x']:.2f} | "
                      f"{r['constant_x']:.2f} | {r['bare_x']:.2f} | **{r['ours_x']:.2f}** | {r['ours_old_x']:.2f} | "
                      f"{r['rollout_marginal_us']:.2f} | {r['ours_marginal_us']:.2f} | **{r['marginal_x']:.2f}** |")
            stopped = [f"{r['scenario']} ({r['steps']:,})" for r in rows if r["steps"] < a.steps]
            print("\n(µs per control step; rollout: the commands of a run of the same scenario without sinks (made "
                  "before the timing), held over each hold's substeps, from the run's start state, one thread, MuJoCo's "
                  "stage timers off as in the engine (bit for bit the run's motion: `arm.replay`); old anchor: the same "
                  "rollout with every ctrl at 0.1; the Python loop of the same commands with the timers on, as "
                  "`import mujoco` leaves them; × rollout: the median of the per-round ratios; "
                  f"marginal: runs of {a.steps:,} and {a.steps // 10:,} steps differenced, so that a run's fixed cost "
                  f"(setup, the sinks' begin and end) is not counted; load {os.getloadavg()[0]:.2f} at the end"
                  + (f"; stopped early, replayed and timed as far as they ran: {', '.join(stopped)}" if stopped else "")
                  + ")\n")
    if {"sinks", "all"} & set(a.what):
        print(f"## sinks: {a.scenario}, {a.steps:,} control steps, each sink set in the same rounds (load "
              f"{os.getloadavg()[0]:.2f})\n")
        print("| sinks | whole run [µs/step] | marginal [µs/step] | sinks' cost [µs/step] | CPU, marginal [µs/step] | "
              "sinks' CPU [µs/step] |\n| --- | --- | --- | --- | --- | --- |")
        for r in bench_sinks(a.scenario, a.steps, a.repeat):
            print(f"| {r['sinks']} | {r['whole_us']:.2f} | {r['marginal_us']:.2f} | {r['added_us']:+.2f} | {r['cpu_us']:.2f} | "
                  f"{r['cpu_added_us']:+.2f} |")
        print(f"\n(whole run: the `simulate` call over its steps, wall; marginal: runs of {a.steps:,} and {a.steps // 10:,} "
              "steps differenced; sinks' cost: the per-round difference of the marginals to no sinks; CPU: of the process, "
              f"every thread; medians of {a.repeat} rounds; load {os.getloadavg()[0]:.2f} at the end)\n")
    if {"gil", "all"} & set(a.what):
        r = bench_gil(a.steps)
        print(f"## gil: a Python thread counting while the compiled loop steps the paper scenario ({a.steps:,} steps, "
              f"{r['loop_s']:.2f} s) and while the main thread runs Python\n")
        print("| main thread | counter [M increments/s] |\n| --- | --- |")
        print(f"| in the compiled loop | {r['during_loop'] / 1e6:.2f} |\n| running Python | {r['during_python'] / 1e6:.2f} |\n")
    if {"live", "all"} & set(a.what):
        r = bench_live(a.steps, a.repeat)
        print(f"## live: the paper scenario, {a.steps:,} control steps, MCAP + .rrd, and the same streamed to a web viewer\n")
        print("| | µs/step |\n| --- | --- |")
        print(f"| MCAP + .rrd files (`ppc-mujoco run`) | {r['files_us']:.2f} |")
        print(f"| the same, streamed live to `rerun --serve-web` (`run --serve-web`) | {r['live_us']:.2f} |")
        print(f"| streamed live only (`run --serve-web --no-mcap --no-rrd`) | {r['live_only_us']:.2f} |")
        print(f"\nlive / files: **{r['ratio']:.2f}** (median of rounds)\n")
    if {"process", "all"} & set(a.what):
        load0 = os.getloadavg()[0]
        r = bench_process(a.repeat, a.python, a.all_scenarios, a.before)
        print_process(r, a.python, a.repeat, (load0, os.getloadavg()[0]))
    if "rrdprocess" in a.what:  # a prototype's measure (benchmarks/rrd_process.py): not in "all"
        load0 = os.getloadavg()[0]
        print_rrd_process(bench_rrd_process(a.repeat, a.python), a.python, a.repeat, (load0, os.getloadavg()[0]))
    if {"sweep", "all"} & set(a.what):
        print(f"## sweep: {a.runs} runs × {a.sweep_steps:,} control steps, {a.threads} threads, against bare mujoco.batch\n")
        print("| kind | bare batch [s] | ppc-mujoco [s] | throughput / bare | control steps/s |\n| --- | --- | --- | --- | --- |")
        for r in bench_sweep(a.runs, a.sweep_steps, a.threads, a.repeat):
            print(f"| {r['kind']} | {r['bare_s']:.2f} | {r['ours_s']:.2f} | {r['throughput_ratio']:.2f} | "
                  f"{r['ours_steps_per_s']:,.0f} |")
        print()
    if {"executors", "all"} & set(a.what):
        print_executors(bench_executors(a.repeat, a.ray_cpus))
    if {"startup", "all"} & set(a.what):
        load0 = os.getloadavg()[0]
        r = bench_startup(a.python, a.repeat, cold=not a.warm_only)
        parts = bench_startup_parts(a.python, a.repeat, trees=(ROOT, a.before) if a.before is not None else (ROOT,))
        print_startup(r, parts, a.python, a.repeat, a.warm_only, (load0, os.getloadavg()[0]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
