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
"""

from __future__ import annotations

import argparse
import collections
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba

from benchmarks.run import _for_steps
from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.simulation.loop import loop_function
from ppc_mujoco.simulation.prepare import prepare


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


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.profile")
    p.add_argument("scenario", nargs="?", default="paper")
    p.add_argument("--steps", type=int, default=300_000)
    p.add_argument("--frequency", type=int, default=4000, help="samples per second (default 4000)")
    a = p.parse_args(argv)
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
