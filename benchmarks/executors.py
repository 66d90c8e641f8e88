"""Sweep executors: the shipped ``scenarios/sweeps/phi_hat0.yaml`` (1000 runs of 20 s) in this
process and through Ray on this machine, in runs per second, and what a batch costs.

    python -m benchmarks.run executors [--repeat R] [--ray-cpus N]

* ``sweep``: ``run_sweep`` of the whole sweep with the local executor (all CPUs as threads)
  and with the Ray executor (a private instance with ``--ray-cpus`` CPUs, default all, one
  thread per task; the sweep's batch cut so that every CPU has work). Rounds alternate
  local and Ray; the Ray instance stays up between rounds, so its start-up (``ray.init``)
  and the first round (each worker imports the package and loads the compiled loop once)
  are given apart from the later rounds.
* ``overhead``: 200 runs of 10 control steps (so that the runs cost next to nothing), once
  in batches of 200 (local) or 8 tasks (Ray: 200 runs cut for 2 CPUs), once in batches of 2
  (100 batches or tasks); the difference over the difference in batches is the cost of one
  batch: local, building and stepping a ``Batch`` and writing its rows; Ray, a task's
  scheduling, its arguments and result through the object store, and the rows written.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from ppc_mujoco.apps.executors import Executor, LocalExecutor, RayExecutor
from ppc_mujoco.apps.sweep import Sweep, load_sweep, run_sweep

ROOT = Path(__file__).resolve().parent.parent
PHI_HAT0 = ROOT / "scenarios" / "sweeps" / "phi_hat0.yaml"


def _timed_sweep(sweep: Sweep, executor: Executor, batch: int | None = None) -> float:
    out = Path(tempfile.mkdtemp(prefix="ppc-bench-"))
    try:
        t0 = time.perf_counter()
        res = run_sweep(sweep, rows_path=out / "rows.csv", out=out, executor=executor, batch=batch)
        wall = time.perf_counter() - t0
        assert len(res.rows) == sweep.n_runs and not res.interrupted
        return wall
    finally:
        shutil.rmtree(out, ignore_errors=True)


def _tiny(sweep_path: Path, runs: int, tmp: Path) -> Sweep:
    """The sweep at ``sweep_path`` cut to ``runs`` runs of 10 control steps (written in ``tmp``)."""
    doc = yaml.safe_load(sweep_path.read_text())
    doc.update(n=runs, base=str((sweep_path.parent / doc["base"]).resolve()))
    doc.setdefault("set", {})["duration"] = 0.01
    path = tmp / "tiny.yaml"
    path.write_text(yaml.safe_dump(doc))
    return load_sweep(path)


def bench_executors(repeat: int, ray_cpus: int | None) -> dict:
    sweep = load_sweep(PHI_HAT0)
    tmp = Path(tempfile.mkdtemp(prefix="ppc-bench-"))
    tiny = _tiny(PHI_HAT0, 200, tmp)
    local = LocalExecutor(threads=os.cpu_count() or 1)
    ray_ex = RayExecutor(cpus=ray_cpus)
    t0 = time.perf_counter()
    ray_ex.__enter__()
    startup = time.perf_counter() - t0
    try:
        _timed_sweep(tiny, local)  # the compiled loop loaded here
        first_ray = _timed_sweep(sweep, ray_ex)  # workers cold
        local_s, ray_s, over_local, over_ray = [], [], [], []
        for _ in range(repeat):
            local_s.append(_timed_sweep(sweep, local))
            ray_s.append(_timed_sweep(sweep, ray_ex))
            few, many = _timed_sweep(tiny, local, batch=200), _timed_sweep(tiny, local, batch=2)
            over_local.append((many - few) / (100 - 1))
            tasks_few = -(-200 // ray_ex.batch_size(200, 200))
            few, many = _timed_sweep(tiny, ray_ex), _timed_sweep(tiny, ray_ex, batch=2)
            over_ray.append((many - few) / (100 - tasks_few))
    finally:
        t1 = time.perf_counter()
        ray_ex.__exit__(None, None, None)
        shutdown = time.perf_counter() - t1
        shutil.rmtree(tmp, ignore_errors=True)
    n = sweep.n_runs
    return {
        "runs": n, "cpus": ray_ex.slots, "local_s": float(np.median(local_s)), "ray_s": float(np.median(ray_s)),
        "ray_first_s": first_ray, "ray_startup_s": startup, "ray_shutdown_s": shutdown,
        "local_runs_per_s": n / float(np.median(local_s)), "ray_runs_per_s": n / float(np.median(ray_s)),
        "ray_first_runs_per_s": n / first_ray,
        "overhead_local_ms": 1e3 * float(np.median(over_local)), "overhead_ray_ms": 1e3 * float(np.median(over_ray)),
        "ray_task_runs": ray_ex.batch_size(sweep.batch, n), "local_batch": sweep.batch,
    }


def print_executors(r: dict) -> None:
    print(f"## executors: scenarios/sweeps/phi_hat0.yaml ({r['runs']} runs x 20,000 control steps)\n")
    print("| | wall [s] | runs/s |\n| --- | --- | --- |")
    print(f"| local executor, {os.cpu_count()} threads, batches of {r['local_batch']} | {r['local_s']:.1f} | {r['local_runs_per_s']:.1f} |")
    print(f"| Ray, {r['cpus']} CPUs, tasks of {r['ray_task_runs']} runs, workers warm | {r['ray_s']:.1f} | {r['ray_runs_per_s']:.1f} |")
    print(f"| Ray, first sweep (each worker imports and loads the compiled loop) | {r['ray_first_s']:.1f} | "
          f"{r['ray_first_runs_per_s']:.1f} |")
    print(f"\nRay start-up (private instance, ray.init) {r['ray_startup_s']:.1f} s, shutdown {r['ray_shutdown_s']:.1f} s.\n")
    print("| overhead per batch | ms |\n| --- | --- |")
    print(f"| local (a Batch built and stepped, rows written) | {r['overhead_local_ms']:.1f} |")
    print(f"| Ray (a task scheduled, its arguments and rows through the object store, rows written) | {r['overhead_ray_ms']:.1f} |")
    print()
