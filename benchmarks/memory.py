"""Peak memory of a run against its simulated duration: ``ppc-mujoco run`` of the paper scenario
(MCAP and ``.rrd`` written) in a child process, its peak resident set size read from the
kernel (``wait4``'s ``ru_maxrss``).

    python -m benchmarks.memory [--durations 20,200,2000,10000] [--every 100]

from the repository root. A run keeps its running figures, not its steps (the summary, the
metrics and the events come from them), so its memory is set by the block of 1000 steps and
by what the sinks hold per send, not by the duration; ``--every N`` (``output.every``) keeps
the files of the longest runs small (10,000 s at 1 kHz is 10^7 steps: 2.3 GB of MCAP at every
step). Not a test: nothing is asserted; ``benchmarks/README.md`` holds the results.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "paper.yaml"


def scenario_text(duration: float, every: int) -> str:
    text = SCENARIO.read_text()
    assert "duration: 20.0" in text and "\noutput:" not in text
    text = text.replace("duration: 20.0", f"duration: {duration}")
    text = text.replace("model: ../models/", f"model: {ROOT / 'models'}/")
    return text + f"\noutput:\n  every: {every}\n"


def measure(duration: float, every: int, work: Path) -> dict:
    """One child run: ``{duration, every, steps, rss_mb, wall_s, mcap_mb, rrd_mb}``."""
    path = work / f"paper_{duration:g}.yaml"
    path.write_text(scenario_text(duration, every).replace("name: paper\n", f"name: paper_{duration:g}\n"))
    out = work / "out"
    cmd = [sys.executable, "-m", "ppc_mujoco", "run", str(path), "--out", str(out), "-q"]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    stderr = proc.stderr.read().decode() if proc.stderr else ""
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"run of {duration:g} s failed: {stderr}")
    files = {p.suffix: p.stat().st_size / 1e6 for p in out.glob(f"paper_{duration:g}.*")}
    for p in out.glob(f"paper_{duration:g}.*"):
        p.unlink()
    return {"duration": duration, "every": every, "steps": int(round(duration * 1000)),
            "rss_mb": usage.ru_maxrss / 1024, "wall_s": wall, "mcap_mb": files.get(".mcap", 0.0),
            "rrd_mb": files.get(".rrd", 0.0)}


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--durations", default="20,200,2000,10000", help="simulated seconds, comma-separated")
    p.add_argument("--every", type=int, default=100, help="output.every for every run (default 100)")
    args = p.parse_args(argv)
    durations = [float(d) for d in args.durations.split(",")]
    with tempfile.TemporaryDirectory(prefix="ppc-memory-") as tmp:
        work = Path(tmp)
        measure(0.01, args.every, work)  # the compilation cache filled, not measured
        rows = [measure(d, args.every, work) for d in durations]
    base = rows[0]["rss_mb"]
    print(f"| simulated [s] | control steps | output.every | peak RSS [MB] | vs {rows[0]['duration']:g} s | wall [s] "
          "| MCAP [MB] | .rrd [MB] |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print(f"| {r['duration']:g} | {r['steps']:,} | {r['every']} | {r['rss_mb']:.0f} | {r['rss_mb'] / base - 1:+.1%} "
              f"| {r['wall_s']:.1f} | {r['mcap_mb']:.1f} | {r['rrd_mb']:.1f} |")


if __name__ == "__main__":
    main()
