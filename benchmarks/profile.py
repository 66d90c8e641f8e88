"""A profile of the compiled control step, part by part, with ``perf`` (software clock: no
hardware counters needed).

    python -m benchmarks.profile [SCENARIO] [--steps N] [--frequency HZ]

from the repository root, with ``perf`` on the PATH (``apt-get install linux-perf`` or the
distribution's ``perf``). It runs the shipped scenario ``SCENARIO`` (default ``paper``) for
``N`` control steps without sinks, after the loop is loaded; meanwhile ``perf record -e
cpu-clock`` samples this process. numba's code is machine code in anonymous memory, unknown
to ``perf``: the script writes ``/tmp/perf-PID.map`` (the address, size and name of each
compiled function, from the loop's object code in numba's cache and the addresses the loaded
library gives) so that ``perf report`` names them. It prints the samples by function and by
part of the step (MuJoCo's step and what it calls, MuJoCo's stage timers, the compiled loop and
each of its compiled callees, Python between blocks). Nothing is asserted.

    python -m benchmarks.profile [SCENARIO] --without PART,PART,... [--steps N] [--repeat R] [--recorded]

instead times builds of the loop with parts removed (``PARTS``: ``all`` for every one, each
also alone): for each build, *here only*, a copy of ``simulation.loop.run_rows`` whose globals
name compiled stand-ins (below) instead of the loop's helpers is compiled (into a cache
directory of its own beside the loop's) and stepped over the scenario block by block as the
engine does; the thread's CPU time (``time.thread_time``) of the compiled calls, in rounds
with ``mujoco.rollout`` (one thread, timers off) and a compiled ``mj_step1`` / ``ctrl`` /
``mj_step2`` loop without Python (the floor a split step can reach). A part's cost is the
full build's µs/step less the build without it. Production code has one loop; the stand-ins
are in this file.
"""

from __future__ import annotations

import argparse
import collections
import hashlib
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import types
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mujoco
import numba
import numpy as np

from benchmarks.run import _for_steps, rollout_stepper
from ppc_mujoco.compile_cache import compiled_cache_dir
from ppc_mujoco.kernels import controller_files
from ppc_mujoco.maths.jit import njit
from ppc_mujoco.simulation import loop
from ppc_mujoco.simulation.engine import BLOCK, Batch, simulate
from ppc_mujoco.simulation.loop import RUNNING, loop_function, ready_loop
from ppc_mujoco.simulation.natives import mj_step1, mj_step2, stage_timers_off
from ppc_mujoco.simulation.prepare import RunSetup, prepare


def _elf_blobs(value: object, found: list[bytes]) -> None:
    """Every ELF object (bytes) inside numba's pickled cache entry ``value``."""
    if isinstance(value, bytes):
        if value.startswith(b"\x7fELF"):
            found.append(value)
    elif isinstance(value, (tuple, list)):
        for v in value:
            _elf_blobs(v, found)
    elif isinstance(value, dict):
        for v in value.values():
            _elf_blobs(v, found)


def _symbols(blob: bytes) -> list[tuple[str, int, int]]:
    """``(name, offset, size)`` of the functions an ELF object defines (``nm``; numba's code is
    in one section, ``.ltext``, so the offsets hold once it is loaded)."""
    with tempfile.NamedTemporaryFile(suffix=".o") as f:
        f.write(blob)
        f.flush()
        out = subprocess.run(["nm", "-S", "--defined-only", f.name], capture_output=True, text=True, check=True).stdout
    syms = []
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[2] in ("t", "T", "W"):
            syms.append((parts[3], int(parts[0], 16), int(parts[1], 16)))
    return syms


def write_perf_map() -> int:
    """``/tmp/perf-PID.map`` for the loaded loop's compiled functions (the loop and the callees
    linked into it); their number."""
    function = loop_function()
    cache_file = function._cache._cache_file
    blobs: list[bytes] = []
    for key in cache_file._load_index():  # every entry of the loop's cache: the loaded ones resolve below
        _elf_blobs(cache_file.load(key), blobs)
    entries = []
    for result in function.overloads.values():
        for blob in blobs:
            syms = _symbols(blob)
            base = None
            for name, offset, _ in syms:
                try:
                    address = result.library.get_pointer_to_function(name)
                except Exception:  # noqa: BLE001 (a symbol the engine does not export)
                    continue
                if address:
                    base = address - offset
                    break
            if base is not None:
                entries += [(base + offset, size, name) for name, offset, size in syms]
    with open(f"/tmp/perf-{os.getpid()}.map", "w") as f:
        for address, size, name in sorted(set(entries)):
            f.write(f"{address:x} {size:x} {name}\n")
    return len(set(entries))


#: numba's mangled names made readable: the qualified Python name.
_MANGLED = re.compile(r"_ZN(?:\d+cpython)?((?:\d+[A-Za-z_][A-Za-z0-9_]*)+)")


def readable(symbol: str) -> str:
    found = _MANGLED.search(symbol)
    if not found:
        return symbol
    parts, text = [], found.group(1)
    while text:
        n = re.match(r"\d+", text)
        if not n:
            break
        length = int(n.group(0))
        parts.append(text[len(n.group(0)):len(n.group(0)) + length])
        text = text[len(n.group(0)) + length:]
    name = ".".join(p for p in parts if p not in ("ppc_mujoco",))
    return ("[wrapper] " if "cpython" in symbol else "") + name


def part_of(dso: str, symbol: str) -> str:
    """The part of the control step a sample belongs to."""
    if "libmujoco" in dso or "libm.so" in dso:
        return "MuJoCo's step (mj_step1, mj_step2, mj_mulM and what they call)"
    if "_callbacks" in dso or "vdso" in dso or "clock_gettime" in symbol:
        return "MuJoCo's stage timers (mjcb_time of the Python bindings)"
    if "JIT" in dso or dso.startswith("/tmp/perf-"):
        return "compiled: " + readable(symbol)
    if "python" in dso or "numpy" in dso or "_multiarray" in dso or "dispatcher" in dso or "libc" in dso:
        return "Python between blocks (engine, NumPy, numba's dispatch)"
    return "other: " + dso


# -- timing builds with parts removed ----------------------------------------------------------
# The stand-ins take the helper's arguments and do what keeps the run going: nothing, or
# what sensing off does, or the constant bound's values; inlined, so that the call is gone too.


@njit(inline=True)
def _no_figures(fig, fo, k, tail_from, obs, out, v):  # type: ignore[no-untyped-def]
    pass


@njit(inline=True)
def _no_force_figures(fig, fo, tau_servo, tau_acting):  # type: ignore[no-untyped-def]
    pass


@njit(inline=True)
def _no_record_row(row, o, t, obs, qdot, out, v, q_true, x_true):  # type: ignore[no-untyped-def]
    pass


@njit(inline=True)
def _no_put(row, o, values):  # type: ignore[no-untyped-def]
    pass


@njit(inline=True)
def _no_lyapunov(par, st, b, obs, out, phi_true):  # type: ignore[no-untyped-def]
    return 0.0


@njit(inline=True)
def _no_bound_events(ev, progress, b, k, obs, outside):  # type: ignore[no-untyped-def]
    return False


@njit(inline=True)
def _no_acting_force(model, d, data, plant, h, weight, tau_acting):  # type: ignore[no-untyped-def]
    pass


@njit(inline=True)
def _no_unstable(data):  # type: ignore[no-untyped-def]
    return False


@njit(inline=True)
def _truth_measured(sensing, b, k, k0, x_true, q_true, x, q):  # type: ignore[no-untyped-def]
    for i in range(x.shape[0]):
        x[i] = x_true[i]
    for j in range(q.shape[0]):
        q[j] = q_true[j]


@njit(inline=True)
def _constant_bound(t, rho0, rho_inf, rate):  # type: ignore[no-untyped-def]
    return rho0, 0.0


@njit(inline=True)
def _constant_steady(rho0, rho_inf, rate):  # type: ignore[no-untyped-def]
    return rho0


@njit(inline=True)
def _no_law(par, st, b, k, t, obs, work, out, ev):  # type: ignore[no-untyped-def]
    for j in range(out.u.shape[0]):
        out.u[j] = 0.0
    return 0


#: The removable parts: ``name: (what it is, {global of simulation.loop: its stand-in})``.
PARTS: dict[str, tuple[str, dict[str, Any]]] = {
    "figures": ("the running figures (of the step and of the forces)",
                {"_update_figures": _no_figures, "_update_force_figures": _no_force_figures}),
    "record": ("the record row (recorded runs only: `--recorded`)", {"_record_row": _no_record_row, "_put": _no_put}),
    "lyapunov": ("V (the law's potential)", {"controller_lyapunov": _no_lyapunov}),
    "events": ("the bound events (crossing, re-entry)", {"_apply_bound_events": _no_bound_events}),
    "acting": ("`tau_acting` (`M Δq̇/h + bias − passive`, `mj_mulM`)", {"_acting_force": _no_acting_force}),
    "unstable": ("the unstable-physics check", {"_unstable": _no_unstable}),
    "sensing": ("sensing (the truth copied, as sensing off does, without the branch)", {"_measure": _truth_measured}),
    "bounds": ("the bound functions per axis (a constant bound's values)",
               {"bound_and_rate": _constant_bound, "steady_bound": _constant_steady}),
    "law": ("the law's step (u = 0: the arm held still; MuJoCo's step costs about the same)", {"controller_step": _no_law}),
}


def _loop_without(parts: tuple[str, ...]) -> Any:
    """``run_rows`` compiled with ``parts`` replaced by their stand-ins (the dispatcher), cached
    in a directory of its own per build (beside the loop's, keyed by this file too)."""
    if not parts:
        return loop_function()
    names: dict[str, Any] = dict(vars(loop))
    for part in parts:
        names.update(PARTS[part][1])
    fn = loop.run_rows
    copy = types.FunctionType(fn.__code__, names, fn.__name__, fn.__defaults__, fn.__closure__)
    copy.__qualname__, copy.__module__ = fn.__qualname__, fn.__module__
    digest = hashlib.sha256(Path(__file__).read_bytes()).hexdigest()[:12]
    cache = Path(compiled_cache_dir(controller_files())) / f"profile-{digest}-{'-'.join(sorted(parts))}"
    cache.mkdir(parents=True, exist_ok=True)
    return njit(copy, cache_dir=str(cache))


@njit
def bare_steps(model: int, d: int, ctrl: np.ndarray, steps: int, substeps: int) -> None:
    """The floor of a split step: ``mj_step1`` / ``ctrl`` / ``mj_step2`` (+ ``substeps − 1``
    more) compiled, no Python per step (MuJoCo through the loop's own natives)."""
    for _ in range(steps):
        mj_step1(model, d)
        for i in range(ctrl.shape[0]):
            ctrl[i] = 0.1
        mj_step2(model, d)
        for _ in range(substeps - 1):
            mj_step1(model, d)
            mj_step2(model, d)


def _blocks(setup: RunSetup, function: Any, recorded: bool) -> tuple[float, float]:
    """A fresh batch of ``setup`` stepped to its end block by block with ``function`` (as the
    engine does, events dropped): the thread's CPU seconds in the compiled calls and in
    ``_fill_block``."""
    batch = Batch([setup], recorded=[0] if recorded else [])
    args = batch._arguments(0, 0, 0)
    signature = tuple(numba.typeof(a) for a in args)
    if signature not in function.overloads:
        function.compile(signature)
    entry = function.overloads[signature].entry_point
    progress = batch.progress
    steps = int(batch.plant.steps[0])
    in_loop = in_fill = 0.0
    with stage_timers_off():
        for k0 in range(0, steps, BLOCK):
            c0 = time.thread_time()
            batch._fill_block(k0)
            c1 = time.thread_time()
            while True:
                entry(*batch._arguments(0, k0, k0 + BLOCK))
                batch.events.held[:] = 0
                if progress.status[0] != RUNNING or progress.k_next[0] >= min(k0 + BLOCK, steps):
                    break
            in_fill += c1 - c0
            in_loop += time.thread_time() - c1
    if progress.status[0] == RUNNING or progress.k_next[0] < steps:
        raise RuntimeError(f"the build stopped at step {progress.k_next[0]} of {steps}")
    return in_loop, in_fill


def _thread_seconds(fn: Callable[[], object]) -> float:
    c0 = time.thread_time()
    fn()
    return time.thread_time() - c0


def profile_without(name: str, steps: int, repeat: int, removed: list[str], recorded: bool) -> list[dict]:
    """The builds (full, each of ``removed`` alone, all of them) of the scenario ``name`` over
    ``steps`` control steps, with the rollout, the compiled floor and the engine's own
    ``simulate``, ``repeat`` rounds: the median CPU µs/step of each and of its per-round ratio to
    the rollout and the floor."""
    setup = prepare(_for_steps(name, steps))
    builds: dict[str, tuple[str, ...]] = {"full loop": ()}
    for part in removed:
        builds[f"without {part}"] = (part,)
    if len(removed) > 1:
        builds["without all of them"] = tuple(removed)
    functions = {label: _loop_without(parts) for label, parts in builds.items()}
    short = setup.with_duration(10 * setup.scenario.control_period)
    ready_loop(Batch([short])._arguments(0, 0, 0))
    for label, function in functions.items():  # compiled or loaded, outside the rounds
        t0 = time.perf_counter()
        _blocks(short, function, recorded)
        print(f"  {label}: ready in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    arm, resolved = setup.arm, setup.scenario
    rollout = rollout_stepper(arm.model, arm.qpos_adr, resolved.q0, steps, resolved.substeps)

    def floor() -> None:
        data = mujoco.MjData(arm.model)
        data.qpos[arm.qpos_adr] = resolved.q0
        with stage_timers_off():
            bare_steps(arm.model._address, data._address, data.ctrl, steps, resolved.substeps)

    floor_short = mujoco.MjData(arm.model)
    bare_steps(arm.model._address, floor_short._address, floor_short.ctrl, 10, resolved.substeps)  # compiled / loaded
    fns: dict[str, Callable[[], float]] = {"rollout": partial_seconds(rollout), "floor": partial_seconds(floor)}
    fill: list[float] = []

    def engine() -> float:
        return _thread_seconds(lambda: simulate(setup, keep_log=recorded))

    for label, function in functions.items():
        def build(function: Any = function, label: str = label) -> float:
            in_loop, in_fill = _blocks(setup, function, recorded)
            if label == "full loop":
                fill.append(in_fill)
            return in_loop
        fns[label] = build
    fns["engine (simulate, the blocks' Python too)"] = engine
    times: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(repeat):
        for k, fn in fns.items():
            times[k].append(fn())
    t = {k: np.asarray(v) for k, v in times.items()}
    full = t["full loop"]
    rows = [{"build": k, "us": float(np.median(v)) / steps * 1e6, "x_rollout": float(np.median(v / t["rollout"])),
             "x_floor": float(np.median(v / t["floor"])), "part_us": float(np.median(full - v)) / steps * 1e6}
            for k, v in t.items()]
    rows.append({"build": "`_fill_block` (desired paths, sensing draws)", "us": float(np.median(fill)) / steps * 1e6,
                 "x_rollout": float("nan"), "x_floor": float("nan"), "part_us": float("nan")})
    return rows


def partial_seconds(fn: Callable[[], object]) -> Callable[[], float]:
    return lambda: _thread_seconds(fn)


def print_without(name: str, steps: int, repeat: int, recorded: bool, rows: list[dict]) -> None:
    record = "recorded (a log kept)" if recorded else "not recorded (no sinks)"
    print(f"{name}: {steps:,} control steps, {record}; thread CPU time, medians of {repeat} rounds; load "
          f"{os.getloadavg()[0]:.2f}; numba {numba.__version__}, MuJoCo {mujoco.__version__}\n")
    print("| build | µs/step | × rollout | × compiled floor | the part [µs/step] |\n| --- | --- | --- | --- | --- |")
    for r in rows:
        part = "" if r["build"] in ("full loop", "rollout", "floor") or np.isnan(r["part_us"]) else f"{r['part_us']:+.2f}"
        ratios = ("", "") if np.isnan(r["x_rollout"]) else (f"{r['x_rollout']:.2f}", f"{r['x_floor']:.2f}")
        print(f"| {r['build']} | {r['us']:.3f} | {ratios[0]} | {ratios[1]} | {part} |")
    print("\n(the part: the full loop's µs/step less the build's, per round; rollout: `mujoco.rollout`, one thread; "
          "floor: `mj_step1` / ctrl / `mj_step2` compiled, no Python per step)")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.profile")
    p.add_argument("scenario", nargs="?", default="paper")
    p.add_argument("--steps", type=int, default=300_000)
    p.add_argument("--frequency", type=int, default=4000, help="samples per second (default 4000)")
    p.add_argument("--without", help=f"time builds without these parts instead of perf: {', '.join(PARTS)} or all")
    p.add_argument("--repeat", type=int, default=5, help="--without: rounds (default 5)")
    p.add_argument("--recorded", action="store_true", help="--without: the run is recorded (its rows written)")
    a = p.parse_args(argv)
    if a.without:
        removed = list(PARTS) if a.without == "all" else a.without.split(",")
        unknown = [r for r in removed if r not in PARTS]
        if unknown:
            print(f"--without: unknown part {unknown[0]!r}; the parts: {', '.join(PARTS)}", file=sys.stderr)
            return 2
        print_without(a.scenario, a.steps, a.repeat, a.recorded,
                      profile_without(a.scenario, a.steps, a.repeat, removed, a.recorded))
        return 0
    if shutil.which("perf") is None:
        print("perf is not on the PATH", file=sys.stderr)
        return 2
    s = _for_steps(a.scenario, a.steps)
    setup = prepare(s)
    simulate(setup.with_duration(10 * setup.scenario.control_period), keep_log=False)  # the loop loaded
    mapped = write_perf_map()
    data = Path(tempfile.mkdtemp()) / "perf.data"
    perf = subprocess.Popen(["perf", "record", "-q", "-e", "cpu-clock", "-F", str(a.frequency), "-p", str(os.getpid()),
                             "-o", str(data)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(1.0)  # perf attached
    t0 = time.perf_counter()
    simulate(setup, keep_log=False)
    wall = time.perf_counter() - t0
    perf.send_signal(signal.SIGINT)
    perf.wait()
    report = subprocess.run(["perf", "report", "-i", str(data), "--stdio", "--no-children", "--sort", "dso,sym",
                             "-F", "sample,dso,sym", "-t", "\t", "--percentage", "absolute"],
                            capture_output=True, text=True, check=True).stdout
    samples: collections.Counter[str] = collections.Counter()
    functions: collections.Counter[tuple[str, str]] = collections.Counter()
    for line in report.splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        fields = [f.strip() for f in line.split("\t")]
        if len(fields) < 3 or not fields[0].isdigit():
            continue
        n, dso, sym = int(fields[0]), fields[1], re.sub(r"^\[[.k]\]\s*", "", fields[2])
        samples[part_of(dso, sym)] += n
        functions[(dso, sym)] += n
    total = sum(samples.values()) or 1
    per_step = wall / a.steps * 1e6
    print(f"{a.scenario}: {a.steps:,} control steps without sinks, {per_step:.2f} µs/step wall; "
          f"{total} samples at {a.frequency} Hz; {mapped} compiled functions mapped; numba {numba.__version__}\n")
    print("| part | share | µs/step |\n| --- | --- | --- |")
    for part, n in samples.most_common():
        if n / total >= 0.003:
            print(f"| {part} | {100 * n / total:.1f} % | {per_step * n / total:.2f} |")
    print("\n| function (top 25) | share |\n| --- | --- |")
    for (dso, sym), n in functions.most_common(25):
        print(f"| {readable(sym)} ({Path(dso).name}) | {100 * n / total:.1f} % |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
