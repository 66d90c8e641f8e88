"""Benchmarks: ratios against bare MuJoCo stepping measured in the same process.

    python -m benchmarks.run [single|sweep|scaling|all] [--duration S] [--runs N] [--threads T]

(from the repository root; ``env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE`` in front if
those are set on the machine). Prints markdown tables; see benchmarks/README.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "paper.yaml"


def _best(fn, repeat: int) -> float:
    return min(_timed(fn) for _ in range(repeat))


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def bare_loop(model: mujoco.MjModel, q0, n_steps: int) -> None:
    """The baseline: mj_step1 / ctrl / mj_step2 with nothing else, same model."""
    data = mujoco.MjData(model)
    data.qpos[:2] = q0
    ctrl = data.ctrl
    s1, s2 = mujoco.mj_step1, mujoco.mj_step2
    for _ in range(n_steps):
        s1(model, data)
        ctrl[0] = 0.1
        ctrl[1] = -0.1
        s2(model, data)


def bench_single(duration: float, repeat: int = 3) -> dict:
    from ppc_mujoco.engines import prepare, simulate
    from ppc_mujoco.fused import SCALAR, step
    from ppc_mujoco.recording.mcap import McapSink
    from ppc_mujoco.recording.rerun import RerunSink
    from ppc_mujoco.scenario import load_scenario

    s = dataclasses.replace(load_scenario(SCENARIO), duration=duration)
    n = s.n_steps
    ctx = prepare(s)
    tmp = Path(tempfile.mkdtemp())
    bare = _best(lambda: bare_loop(ctx.arm.model, s.q0, n), repeat)
    none = _best(lambda: simulate(s), repeat)
    res = simulate(s)
    log = res.log
    law = ctx.controller.fused_law()
    cols = [log.q[:, 0].tolist(), log.q[:, 1].tolist(), log.x[:, 0].tolist(), log.x[:, 1].tolist(),
            log.x_d[:, 0].tolist(), log.x_d[:, 1].tolist(), log.xdot_d[:, 0].tolist(), log.xdot_d[:, 1].tolist(),
            log.phi_hat[:, 0].tolist(), log.phi_hat[:, 1].tolist()]
    t1, t2 = (float(v) for v in ctx.phi_true)

    def controller_only():
        for args in zip(*cols):
            step(SCALAR, law, *args, t1, t2)

    ctrl = _best(controller_only, repeat)
    mcap = _best(lambda: simulate(s, sinks=[McapSink(tmp / "a.mcap")]), repeat)
    rrd = _best(lambda: simulate(s, sinks=[RerunSink(tmp / "a.rrd")]), repeat)
    full = _best(lambda: simulate(s, sinks=[McapSink(tmp / "b.mcap"), RerunSink(tmp / "b.rrd")]), repeat)
    s_plain = dataclasses.replace(s, duration=min(duration, 20.0))
    plain = _timed(lambda: simulate(s_plain, fused=False)) * n / s_plain.n_steps
    us = lambda sec: sec / n * 1e6
    return {
        "steps": n, "bare_us": us(bare), "full_us": us(full), "ratio": full / bare,
        "controller_us": us(ctrl), "bookkeeping_us": us(none - bare - ctrl),
        "mcap_us": us(mcap - none), "rerun_us": us(rrd - none), "no_sinks_us": us(none),
        "plain_loop_us": us(plain), "plain_ratio": plain / bare,
        "mcap_MB": (tmp / "b.mcap").stat().st_size / 1e6, "rrd_MB": (tmp / "b.rrd").stat().st_size / 1e6,
    }


def bare_batch(model: mujoco.MjModel, q0, nsim: int, n_steps: int, threads: int) -> None:
    """The baseline: mujoco.batch.Batch stepping nsim copies, ctrl written each step,
    at the stage the sweep uses (mjSTAGE_VEL after each step)."""
    from mujoco.batch import Batch

    b = Batch(model, nsim, nthread=threads)
    b.bind("qpos")[:, :2] = q0
    ctrl = b.bind("ctrl")
    u = np.tile([0.1, -0.1], (nsim, 1))
    stage = int(mujoco.mjtStage.mjSTAGE_VEL)
    b.forward(stage=stage)
    for _ in range(n_steps):
        ctrl[:] = u
        b.step(None, nstep=1, stage=stage)


def _sweep_file(tmp: Path, runs: int, duration: float) -> Path:
    path = tmp / "bench_sweep.yaml"
    path.write_text(
        f"name: bench\nbase: {SCENARIO}\nseed: 1\nn: {runs}\nbatch: {min(runs, 1000)}\n"
        f"set: {{duration: {duration}}}\nvary:\n  controller.phi_hat0: uniform([0.1, 0.1], [1.0, 1.0])\n"
    )
    return path


def bench_sweep(runs: int, duration: float, threads: int, repeat: int = 1) -> dict:
    from ppc_mujoco.cli import main
    from ppc_mujoco.engines import prepare
    from ppc_mujoco.scenario import load_scenario

    tmp = Path(tempfile.mkdtemp())
    s = dataclasses.replace(load_scenario(SCENARIO), duration=duration)
    ctx = prepare(s)
    path = _sweep_file(tmp, runs, duration)
    n = s.n_steps
    chunk = min(runs, 1000)
    bares, sweeps = [], []
    for _ in range(repeat):  # interleaved, so that a busy machine slows both alike
        bares.append(_timed(lambda: [bare_batch(ctx.arm.model, s.q0, min(chunk, runs - c), n, threads) for c in range(0, runs, chunk)]))
        sweeps.append(_timed(lambda: main(["sweep", str(path), "--out", str(tmp), "--threads", str(threads), "-q"])))
    t_bare, t_sweep = min(bares), min(sweeps)
    return {
        "runs": runs, "steps": n, "threads": threads, "bare_s": t_bare, "sweep_s": t_sweep,
        "throughput_ratio": t_bare / t_sweep, "sweep_steps_per_s": runs * n / t_sweep,
        "bare_steps_per_s": runs * n / t_bare, "peak_rss_MB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def _child(kind: str, value: float, threads: int) -> dict:
    """One scaling point in a fresh process, so that peak memory is its own."""
    if kind == "duration":
        from ppc_mujoco.engines import simulate
        from ppc_mujoco.recording.mcap import McapSink
        from ppc_mujoco.recording.rerun import RerunSink
        from ppc_mujoco.scenario import load_scenario

        s = dataclasses.replace(load_scenario(SCENARIO), duration=value)
        tmp = Path(tempfile.mkdtemp())
        t = _timed(lambda: simulate(s, sinks=[McapSink(tmp / "a.mcap"), RerunSink(tmp / "a.rrd")]))
    else:
        from ppc_mujoco.cli import main

        tmp = Path(tempfile.mkdtemp())
        path = _sweep_file(tmp, int(value), 2.0)
        t = _timed(lambda: main(["sweep", str(path), "--out", str(tmp), "--threads", str(threads), "-q"]))
    return {"kind": kind, "value": value, "wall_s": t, "peak_rss_MB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def bench_scaling(threads: int) -> list[dict]:
    points = [("duration", d) for d in (20.0, 50.0, 100.0, 200.0)] + [("runs", n) for n in (250, 500, 1000, 2000, 4000)]
    out = []
    for kind, value in points:
        r = subprocess.run([sys.executable, "-m", "benchmarks.run", "_child", kind, str(value), "--threads", str(threads)],
                           capture_output=True, text=True, cwd=ROOT, env=dict(os.environ, PYTHONPATH=str(ROOT)))
        if r.returncode:
            raise SystemExit(r.stderr)
        out.append(json.loads(r.stdout.strip().splitlines()[-1]))
    return out


def machine() -> str:
    cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), platform.processor())
    return (f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, MuJoCo {mujoco.__version__}, "
            f"NumPy {np.__version__}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.run")
    p.add_argument("what", nargs="?", default="all", choices=["single", "sweep", "scaling", "all", "_child"])
    p.add_argument("kind", nargs="?")
    p.add_argument("value", nargs="?", type=float)
    p.add_argument("--duration", type=float, default=200.0, help="single: simulated seconds (default 200)")
    p.add_argument("--runs", type=int, default=1000, help="sweep: number of runs (default 1000)")
    p.add_argument("--sweep-duration", type=float, default=20.0, help="sweep: seconds per run (default 20)")
    p.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    p.add_argument("--repeat", type=int, default=1, help="sweep: interleaved repetitions, best of each (default 1)")
    a = p.parse_args(argv)
    if a.what == "_child":
        print(json.dumps(_child(a.kind, a.value, a.threads)))
        return 0
    print(f"machine: {machine()}\n")
    if a.what in ("single", "all"):
        r = bench_single(a.duration)
        print(f"## single: paper.yaml, {a.duration:g} s = {r['steps']:,} control steps, MCAP + Rerun\n")
        print("| | µs / step | × bare |\n| --- | --- | --- |")
        print(f"| bare mj_step1/mj_step2 loop | {r['bare_us']:.2f} | 1.00 |")
        for label, key in (("controller (fused law)", "controller_us"), ("engine bookkeeping", "bookkeeping_us"),
                           ("MCAP sink", "mcap_us"), ("Rerun sink", "rerun_us")):
            print(f"| + {label} | {r[key]:.2f} | {r[key] / r['bare_us']:.2f} |")
        print(f"| **full run, both sinks** | **{r['full_us']:.2f}** | **{r['ratio']:.2f}** |")
        print(f"| general (NumPy laws.py) loop, no sinks | {r['plain_loop_us']:.1f} | {r['plain_ratio']:.1f} |")
        print(f"\nfiles: MCAP {r['mcap_MB']:.1f} MB, .rrd {r['rrd_MB']:.1f} MB\n")
    if a.what in ("sweep", "all"):
        r = bench_sweep(a.runs, a.sweep_duration, a.threads, a.repeat)
        print(f"## sweep: {r['runs']} paper runs × {r['steps']:,} control steps, {r['threads']} threads\n")
        print("| | wall [s] | control steps / s |\n| --- | --- | --- |")
        print(f"| bare mujoco.batch.Batch | {r['bare_s']:.2f} | {r['bare_steps_per_s']:,.0f} |")
        print(f"| ppc-mujoco sweep | {r['sweep_s']:.2f} | {r['sweep_steps_per_s']:,.0f} |")
        print(f"\nthroughput ratio sweep / bare: **{r['throughput_ratio']:.2f}**; peak RSS of the process {r['peak_rss_MB']:.0f} MB\n")
    if a.what in ("scaling", "all"):
        rows = bench_scaling(a.threads)
        print("## scaling (each point a fresh process)\n")
        print("| single run, duration [s] | wall [s] | wall / duration | peak RSS [MB] |\n| --- | --- | --- | --- |")
        for r in rows:
            if r["kind"] == "duration":
                print(f"| {r['value']:g} | {r['wall_s']:.2f} | {r['wall_s'] / r['value']:.4f} | {r['peak_rss_MB']:.0f} |")
        print("\n| sweep, runs of 2 s (batch 1000) | wall [s] | wall / run [ms] | peak RSS [MB] |\n| --- | --- | --- | --- |")
        for r in rows:
            if r["kind"] == "runs":
                print(f"| {r['value']:g} | {r['wall_s']:.2f} | {r['wall_s'] / r['value'] * 1e3:.2f} | {r['peak_rss_MB']:.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
