"""Whole processes: ``ppc-mujoco run`` against a bare process of the same model, and the
start-up by part (``python -m benchmarks.run process`` / ``startup``; ``benchmarks/README.md``).

Every process is timed from outside: wall (``time.perf_counter`` around ``subprocess.run``)
and CPU (user + system of the child, from the kernel's rusage: every thread of it). Each
command runs in the interpreter given (``--python``: e.g. a virtualenv that holds only
ppc-mujoco's dependencies, as a user's ``pip install .`` does), from the repository root
(``-m ppc_mujoco``: this tree's sources), with Python's bytecode cache on (``child_env``).
"""

from __future__ import annotations

import json
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

from ppc_mujoco.arm.replay import held_controls
from ppc_mujoco.errors import PpcError
from ppc_mujoco.simulation.engine import STATE_SPEC, simulate
from ppc_mujoco.simulation.prepare import prepare
from ppc_mujoco.spec.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
#: Every shipped scenario (``scenarios/*.yaml``), run at its own duration by ``process --all-scenarios``.
ALL_SHIPPED = ("paper", "paper_constant_gain", "funnel", "soft_servo", "three_dof", "three_link_redundant", "ur5e", "panda",
               "jaco_arm", "reacher")

#: Where the measured processes keep Python's compiled modules (``child_env``).
PYCACHE = Path(tempfile.gettempdir()) / "ppc-mujoco-benchmarks-pycache"


def child_env() -> dict[str, str]:
    """The measured processes' environment: Python's bytecode cache on, in ``PYCACHE`` (a user's
    installed package has its modules compiled once; ``PYTHONDONTWRITEBYTECODE=1``, as set on
    this machine, would compile every module of the tree at every start, and writing
    ``__pycache__`` into the tree is not wanted)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPYCACHEPREFIX"] = str(PYCACHE)
    return env


#: The bare process: MuJoCo imported, the run's own compiled model loaded (saved by ``prepare``
#: here: the same servos, integrator and timestep), the run's start state and its own ctrl of
#: every control step (``arm.replay``: from a run of the scenario without sinks, made here, not
#: timed; ``.npy`` files), its control steps of ``mj_step1`` / ``ctrl`` / ``mj_step2`` and
#: ``substeps - 1`` ``mj_step`` each.
_BARE = """
import sys
import mujoco
import numpy as np
m = mujoco.MjModel.from_binary_path(sys.argv[1])
d = mujoco.MjData(m)
mujoco.mj_setState(m, d, np.load(sys.argv[2]), mujoco.mjtState.mjSTATE_INTEGRATION)  # the engine's start (STATE_SPEC)
s1, s2, step = mujoco.mj_step1, mujoco.mj_step2, mujoco.mj_step
for held in np.load(sys.argv[3]):
    s1(m, d); d.ctrl[:] = held; s2(m, d)
    for _ in range({substeps} - 1):
        step(m, d)
"""


def timed_process(cmd: list[str], ok: tuple[int, ...] = (0,), cwd: Path = ROOT, env: dict[str, str] | None = None) -> dict:
    """Wall and CPU seconds of one process (CPU: user + system from the kernel's rusage of the
    child, every thread), its exit code (one of ``ok``, else ``CalledProcessError``) and output."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, env={**child_env(), **(env or {})})
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode not in ok:
        raise subprocess.CalledProcessError(proc.returncode, cmd, proc.stdout, proc.stderr)
    return {"wall": wall, "cpu": (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime),
            "code": proc.returncode, "stdout": proc.stdout, "stderr": proc.stderr, "ended": t0 + wall}


def _steps_run(stdout: str, fallback: int) -> int:
    """The control steps a run made, from its summary's first line (``... (20,000 steps, ...``)."""
    found = re.search(r"\(([0-9,]+) steps,", stdout)
    return int(found.group(1).replace(",", "")) if found else fallback


def _case(name: str, scenario: Path, python: str, tmp: Path, before: Path | None) -> dict | str:
    """The commands of one scenario (its bare process, ours, and ``before``'s: the same command
    run from another tree, e.g. a worktree of the commit before), or why it cannot run here."""
    try:
        setup = prepare(load_scenario(scenario))
    except PpcError as exc:  # a model from a package this environment does not have
        return str(exc).splitlines()[0]
    out = tmp / name
    ours = [python, "-m", "ppc_mujoco", "run", str(scenario), "--out", str(out)]
    try:  # the compilation cache filled, the steps it makes (a run that stops at a bound exits 3)
        first = timed_process(ours, ok=(0, 3))
    except subprocess.CalledProcessError as exc:
        return (exc.stderr or exc.stdout).strip().splitlines()[-1]
    ran = _steps_run(first["stdout"], setup.scenario.n_steps)
    mjb, start, control = tmp / f"{name}.mjb", tmp / f"{name}_start.npy", tmp / f"{name}_ctrl.npy"
    mujoco.mj_saveModel(setup.arm.model, str(mjb), None)
    substeps = setup.scenario.substeps
    u = simulate(setup, keep_log=True).kept_log().column("u")[:ran]  # the same run, in this process, untimed
    steps = len(u)
    start_data = mujoco.MjData(setup.arm.model)  # the engine's start state: physics, warm start and user inputs (mocap)
    setup.arm.reset(start_data, setup.scenario.q0)
    start_state = np.empty(mujoco.mj_stateSize(setup.arm.model, STATE_SPEC))
    mujoco.mj_getState(setup.arm.model, start_data, start_state, STATE_SPEC)
    np.save(start, start_state)
    np.save(control, held_controls(setup.arm, u, 1, start_data.ctrl))  # the ctrl of each control step, held over its substeps
    commands = {"bare": ([python, "-c", _BARE.format(substeps=substeps), str(mjb), str(start), str(control)], ROOT),
                "ours": ([*ours, "-q"], ROOT)}
    if before is not None:
        before_out = tmp / f"{name}_before"
        commands["before"] = ([python, "-m", "ppc_mujoco", "run", str(scenario), "--out", str(before_out), "-q"], before)
        timed_process(commands["before"][0], ok=(0, 3), cwd=before)  # its cache filled too
    timed_process(commands["bare"][0])  # its modules compiled (``child_env``)
    return {"name": name, "steps": steps, "substeps": setup.scenario.substeps, "commands": commands,
            "mcap_MB": _size(out / f"{setup.scenario.name}.mcap"), "rrd_MB": _size(out / f"{setup.scenario.name}.rrd")}


def _size(path: Path) -> float:
    return path.stat().st_size / 1e6 if path.exists() else float("nan")


def paper_200s(tmp: Path) -> Path:
    """The paper scenario lengthened to 200 s (200,000 control steps), its model by absolute path."""
    text = (SCENARIOS / "paper.yaml").read_text().replace("duration: 20.0", "duration: 200.0")
    text = text.replace("model: ../models/two_link.xml", f"model: {ROOT / 'models' / 'two_link.xml'}")
    path = tmp / "paper200.yaml"
    path.write_text(text)
    return path


def bench_process(repeat: int, python: str = sys.executable, all_scenarios: bool = False, before: Path | None = None) -> dict:
    """``ppc-mujoco run`` (MCAP + ``.rrd``) against a bare process of the same model, steps and
    substeps, in rounds (each round: each case's bare process, ours, and ``before``'s if given:
    the same command from another tree), the 200 s paper run, and with ``all_scenarios`` every
    shipped scenario at its own duration. Medians of wall, CPU and the per-round ratios to the
    bare process; ``skipped``: the scenarios this environment cannot run (a model from a
    package it does not have), with the reason."""
    tmp = Path(tempfile.mkdtemp())
    cases, skipped = [], {}
    for name, path in [("paper, 200 s", paper_200s(tmp)),
                       *((n, SCENARIOS / f"{n}.yaml") for n in (ALL_SHIPPED if all_scenarios else ()))]:
        case = _case(name.replace(", ", "_").replace(" ", ""), path, python, tmp, before)
        if isinstance(case, str):
            skipped[name] = case
        else:
            cases.append({**case, "name": name})
    times: dict[str, dict[str, list]] = {c["name"]: {side: [] for side in c["commands"]} for c in cases}
    for _ in range(repeat):
        for c in cases:
            for side, (cmd, cwd) in c["commands"].items():
                r = timed_process(cmd, ok=(0, 3), cwd=cwd)
                times[c["name"]][side].append((r["wall"], r["cpu"]))
    rows = []
    for c in cases:
        t = {side: np.asarray(v) for side, v in times[c["name"]].items()}
        row = {k: c[k] for k in ("name", "steps", "substeps", "mcap_MB", "rrd_MB")}
        for side, v in t.items():
            ratio = np.median(v / t["bare"], axis=0)
            row.update({f"{side}_wall": float(np.median(v[:, 0])), f"{side}_cpu": float(np.median(v[:, 1])),
                        f"{side}_wall_x": float(ratio[0]), f"{side}_cpu_x": float(ratio[1])})
        rows.append(row)
    return {"rows": rows, "skipped": skipped}


def print_process(r: dict, python: str, repeat: int, load: tuple[float, float]) -> None:
    before = any("before_wall" in x for x in r["rows"])
    print(f"## process: `ppc-mujoco run` (MCAP + .rrd), whole process, against a bare process of the same model ({python})\n")
    extra = " before: wall [s] | before: CPU [s] | before: wall × bare | before: CPU × bare |" if before else ""
    print("| scenario | control steps × substeps | bare wall [s] | bare CPU [s] | ppc-mujoco wall [s] | ppc-mujoco CPU [s] | "
          f"**wall × bare** | **CPU × bare** |{extra} MCAP [MB] | .rrd [MB] |\n"
          "|" + " --- |" * (10 + 4 * before))
    for x in r["rows"]:
        cols = (f" {x['before_wall']:.2f} | {x['before_cpu']:.2f} | {x['before_wall_x']:.2f} | {x['before_cpu_x']:.2f} |"
                if before else "")
        print(f"| {x['name']} | {x['steps']:,} × {x['substeps']} | {x['bare_wall']:.2f} | {x['bare_cpu']:.2f} | "
              f"{x['ours_wall']:.2f} | {x['ours_cpu']:.2f} | **{x['ours_wall_x']:.2f}** | **{x['ours_cpu_x']:.2f}** |{cols} "
              f"{x['mcap_MB']:.1f} | {x['rrd_MB']:.1f} |")
    for name, why in r["skipped"].items():
        print(f"| {name} | not run here: {why} |" + " |" * (8 + 4 * before))
    print(f"\n(bare: `python -c` importing MuJoCo and NumPy, loading the run's compiled model (`.mjb`), its start state "
          f"and its own ctrl of every control step (`.npy`, from a run without sinks in the benchmark's process) and "
          f"stepping it as many control steps and substeps; CPU: user + system of the child, every thread; medians of {repeat} rounds and "
          f"of the per-round ratios; load {load[0]:.2f} at the start, {load[1]:.2f} at the end)\n")


def bench_startup(python: str, repeat: int = 3, cold: bool = True) -> dict:
    """``ppc-mujoco run`` of the paper scenario (MCAP and ``.rrd``) with an empty compilation
    cache (``cold``; else the user's cache, filled by a first run), then ``repeat`` times with
    it filled: wall, CPU, the compilation and the steps."""
    cache, out = Path(tempfile.mkdtemp()), Path(tempfile.mkdtemp())
    env = ["env", f"PPC_MUJOCO_CACHE_DIR={cache}"] if cold else []
    cmd = [*env, python, "-m", "ppc_mujoco", "run", str(SCENARIOS / "paper.yaml"), "--out", str(out)]

    def one() -> dict:
        r = timed_process(cmd)
        found = re.search(r"the control loop was compiled in ([0-9.]+) s", r["stdout"])
        ran = re.search(r", ([0-9.]+) s wall,", r["stdout"])
        return {**r, "compile": float(found.group(1)) if found else 0.0, "steps": float(ran.group(1)) if ran else float("nan"),
                "first_line": (r["stderr"] or r["stdout"]).splitlines()[0]}

    first = one()
    later = [one() for _ in range(repeat)]
    return {"first": first, "later": min(later, key=lambda r: r["wall"])}


def import_tops(stderr: str, top: int = 15) -> list[tuple[str, float]]:
    """From ``python -X importtime``'s lines: the cumulative import time of each package where
    it is first entered from another package (nested packages inside their importer's),
    summed by package, the ``top`` largest."""
    lines = []
    for line in stderr.splitlines():
        found = re.match(r"import time:\s+(\d+) \|\s+(\d+) \|( *)(\S+)", line)
        if found:
            lines.append((len(found.group(3)), found.group(4), int(found.group(2)) / 1e6))
    totals: dict[str, float] = {}
    parents: list[str] = []  # the package of the importer at each depth (the lines reversed are in import order)
    for depth, name, cumulative in reversed(lines):
        package = name.split(".")[0]
        del parents[depth - 1:]
        if not parents or parents[-1] != package:
            totals[package] = totals.get(package, 0.0) + cumulative
        parents.append(package)
    return sorted(totals.items(), key=lambda kv: -kv[1])[:top]


#: The parts of ``startup_driver``'s marks, in the command's order, and what the steps are:
#: ``simulate`` less the parts of it.
_IN_SIMULATE = ("the sinks' begin", "numba loads the cached loop", "the sinks' end (queue drained, MCAP footer, Rerun's flush)",
                "the files moved into place")
_IN_MAIN = ("scenario load and validation", "prepare (the arm, the model's values)", "the sinks made (Rerun's import)", "simulate")


def _parts_of(times: dict, spawned: float, ended: float, cpu: float) -> dict[str, tuple[float, float]]:
    marks = {k: tuple(v) for k, v in times["marks"].items()}
    zero = (0.0, 0.0)
    started, last = times["started"], times["ended"]

    def less(total: tuple, names: tuple) -> tuple[float, float]:
        return (total[0] - sum(marks.get(n, zero)[0] for n in names), total[1] - sum(marks.get(n, zero)[1] for n in names))

    parts = {"the interpreter's start (to the first line)": (started[0] - spawned, started[1]),
             "import ppc_mujoco.cli": marks["import ppc_mujoco.cli"]}
    parts.update({n: marks.get(n, zero) for n in _IN_MAIN[:3]})
    parts.update({n: marks.get(n, zero) for n in _IN_SIMULATE[:2]})
    parts["the steps (simulate less its other parts)"] = less(marks["simulate"], _IN_SIMULATE)
    parts.update({n: marks.get(n, zero) for n in _IN_SIMULATE[2:]})
    parts["the rest of the command (arguments, estimate, summary)"] = less(marks["main"], _IN_MAIN)
    parts["exit (flush, os._exit)"] = (ended - last[0], cpu - last[1])
    parts["whole process"] = (ended - spawned, cpu)
    return parts


def bench_startup_parts(python: str, repeat: int = 3, scenario: Path = SCENARIOS / "paper.yaml",
                        trees: tuple[Path, ...] = (ROOT,)) -> dict[Path, dict]:
    """Where the whole process of ``ppc-mujoco run SCENARIO`` (cache filled, MCAP + ``.rrd``)
    goes, wall and CPU, medians of ``repeat``: the command's parts timed inside it
    (``benchmarks/startup_driver.py``), the interpreter's start and the exit from outside; and
    the imports by package, from ``python -X importtime`` of the command itself. Each of
    ``trees`` (the sources measured: this one, another tree, e.g. a worktree of the commit
    before) once per round, in the same rounds."""
    out = Path(tempfile.mkdtemp())
    args = ["run", str(scenario), "--out", str(out), "-q"]
    runs: dict[Path, list[dict[str, tuple[float, float]]]] = {t: [] for t in trees}
    imports: dict[Path, list[list[tuple[str, float]]]] = {t: [] for t in trees}
    for tree in trees:
        timed_process([python, "-m", "ppc_mujoco", *args], cwd=tree)  # the caches filled
    for _ in range(repeat):
        for tree in trees:
            marks = out / "marks.json"
            r = timed_process([python, str(ROOT / "benchmarks" / "startup_driver.py"), str(marks), *args],
                              env={"PPC_MUJOCO_TREE": str(tree)})
            runs[tree].append(_parts_of(json.loads(marks.read_text()), r["ended"] - r["wall"], r["ended"], r["cpu"]))
            imports[tree].append(import_tops(timed_process([python, "-X", "importtime", "-m", "ppc_mujoco", *args],
                                                           cwd=tree)["stderr"]))
    result = {}
    for tree in trees:
        parts = {k: (float(np.median([p[k][0] for p in runs[tree]])), float(np.median([p[k][1] for p in runs[tree]])))
                 for k in runs[tree][0]}
        names = [name for name, _ in imports[tree][0]]
        tops = [(n, float(np.median([dict(i).get(n, 0.0) for i in imports[tree]]))) for n in names]
        result[tree] = {"parts": parts, "imports": tops}
    return result


def print_startup(r: dict, parts: dict[Path, dict], python: str, repeat: int, warm_only: bool,
                  load: tuple[float, float]) -> None:
    print(f"## startup: `ppc-mujoco run scenarios/paper.yaml` (MCAP + .rrd), whole process ({python})\n")
    print("| | wall [s] | CPU [s] | loop compiled [s] | 20,000 steps [s] |\n| --- | --- | --- | --- | --- |")
    first = "first run, cache filled" if warm_only else "first run, empty cache"
    for label, key in ((first, "first"), (f"later run (best of {repeat})", "later")):
        x = r[key]
        print(f"| {label} | {x['wall']:.2f} | {x['cpu']:.2f} | {x['compile']:.1f} | {x['steps']:.2f} |")
    print(f"\nthe first line a user sees: `{r['first']['first_line']}`\n")
    trees = list(parts)
    print(f"### startup by part (cache filled, medians of {repeat}, in the same rounds; wall and CPU of the whole process, "
          "every thread)\n")
    print("| part |" + "".join(f" {t} wall [s] | {t} CPU [s] |" for t in trees) + "\n|" + " --- |" * (1 + 2 * len(trees)))
    for k in parts[trees[0]]["parts"]:
        cells = "".join(f" {parts[t]['parts'][k][0]:.3f} | {parts[t]['parts'][k][1]:.3f} |" for t in trees)
        print(f"| {'**' + k + '**' if k == 'whole process' else k} |{cells}")
    print("\n(the command's parts timed inside it by `benchmarks/startup_driver.py`; the interpreter's start and the "
          "exit from outside)\n")
    for t in trees:
        print(f"| import, by package ({t}; `-X importtime`, cumulative where first entered from another package) | s |\n"
              "| --- | --- |")
        for name, sec in parts[t]["imports"]:
            print(f"| {name} | {sec:.3f} |")
        print()
    print(f"(load {load[0]:.2f} at the start, {load[1]:.2f} at the end)\n")


def bench_rrd_process(repeat: int, python: str = sys.executable) -> dict:
    """The 200 s paper run (MCAP + ``.rrd``): today's command (the Rerun sink in a thread)
    against the prototype with the Rerun sink in a process of its own, started first
    (``benchmarks/rrd_process.py``), in rounds, wall and CPU of the whole process (the child's
    included: it is waited for); and whether the two ``.rrd`` hold the same data (``rerun rrd
    compare``, which ignores the ``log_time`` timeline)."""
    tmp = Path(tempfile.mkdtemp())
    scenario = paper_200s(tmp)
    commands = {"thread": [python, "-m", "ppc_mujoco", "run", str(scenario), "--out", str(tmp / "thread"), "-q"],
                "process": [python, str(ROOT / "benchmarks" / "rrd_process.py"), "run", str(scenario), "--out",
                            str(tmp / "process"), "-q"]}
    for cmd in commands.values():
        timed_process(cmd)  # the cache filled
    times: dict[str, list[tuple[float, float]]] = {k: [] for k in commands}
    for _ in range(repeat):
        for k, cmd in commands.items():
            r = timed_process(cmd)
            times[k].append((r["wall"], r["cpu"]))
    rerun = Path(python).parent / "rerun"
    same = subprocess.run([str(rerun) if rerun.exists() else "rerun", "rrd", "compare", str(tmp / "thread" / "paper.rrd"),
                           str(tmp / "process" / "paper.rrd")], capture_output=True, text=True)
    t = {k: np.asarray(v) for k, v in times.items()}
    ratio = np.median(t["process"] / t["thread"], axis=0)
    return {"rows": {k: (float(np.median(v[:, 0])), float(np.median(v[:, 1]))) for k, v in t.items()},
            "wall_x": float(ratio[0]), "cpu_x": float(ratio[1]), "same": same.returncode == 0,
            "compare": (same.stdout + same.stderr).strip().splitlines()[-3:]}


def print_rrd_process(r: dict, python: str, repeat: int, load: tuple[float, float]) -> None:
    print(f"## rrdprocess: the 200 s paper run, the Rerun sink in a thread (today) or in a process of its own ({python})\n")
    print("| Rerun sink | wall [s] | CPU [s] |\n| --- | --- | --- |")
    for k, (wall, cpu) in r["rows"].items():
        print(f"| in a {k} | {wall:.2f} | {cpu:.2f} |")
    print(f"\nprocess / thread: wall **{r['wall_x']:.2f}**, CPU **{r['cpu_x']:.2f}** (medians of {repeat} rounds' ratios); "
          f"the .rrd files {'hold the same data' if r['same'] else 'DIFFER: ' + ' '.join(r['compare'])} (`rerun rrd compare`); "
          f"load {load[0]:.2f} at the start, {load[1]:.2f} at the end\n")
