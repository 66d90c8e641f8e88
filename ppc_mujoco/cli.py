"""Command line: ``ppc-mujoco run SCENARIO``, ``check``, ``diff``, ``view``, ``plot``, ``validate``, ``schema``, ``sweep``;
``main(argv) -> exit code``.

Exit codes: 0 success; 1 drift (``check``, ``diff``: the recordings differ); 2 bad input
(scenario, model, recording); 3 the run did not complete as specified (stopped by a
bound or a fault); 4 an output could not be written (disk full, file too large, no
permission, its folder removed: one line naming the file and the cause; the unfinished
files removed, earlier ones left as they were); 130 / 143 interrupted by SIGINT / SIGTERM
(the recordings hold every step up to the signal).

This module imports only the standard library at its top: each command imports the heavy
parts (numba, MuJoCo, Rerun: about a second) itself, after ``entry()`` has taken over
SIGINT and SIGTERM, so that a signal at any moment, start-up included, ends the command
with one line and never a traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
from pathlib import Path
from typing import TYPE_CHECKING

from . import __version__
from .errors import PpcError, RecordingError, WriteError
from .sinks.files import atomic_write

if TYPE_CHECKING:  # pragma: no cover
    from .sinks.compare import Tolerances

# The heavy imports are made by each command: see the module's docstring.
# ruff: noqa: PLC0415

EXIT_OK, EXIT_DRIFT, EXIT_BAD_INPUT, EXIT_RUN_FAILED, EXIT_WRITE_FAILED = 0, 1, 2, 3, 4
EXIT_SIGINT, EXIT_SIGTERM = 130, 143


_SIGNALLED: list[int] = []


def _on_sigterm(signum, frame):
    """SIGTERM, delivered as an interrupt so the run finalises its recordings."""
    _SIGNALLED.append(signum)
    raise KeyboardInterrupt


def _size(path: Path) -> str:
    return f"{path} ({path.stat().st_size / 1e6:.1f} MB)"


def _exit_of(result) -> int:
    """130 / 143 for a run that a signal ended (or that ended in the block the signal came in), else 0 or 3."""
    if result.signum is not None:
        return EXIT_SIGTERM if result.signum == signal.SIGTERM else EXIT_SIGINT
    return EXIT_OK if result.success else EXIT_RUN_FAILED


def _bar(total: int, desc: str, quiet: bool, force: bool = False):
    """A tqdm bar on a terminal (or when forced), else None."""
    from tqdm import tqdm

    if (sys.stderr.isatty() and not quiet) or force:
        return tqdm(total=total, unit="step", unit_scale=True, desc=desc, leave=False, smoothing=0.1)
    return None


def cmd_run(args: argparse.Namespace) -> int:
    from .apps.summary import format_summary
    from .run.engine import Sink, simulate
    from .sinks.mcap import McapSink
    from .sinks.rerun import RerunSink
    from .spec.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    if args.engine:
        scenario = scenario.with_engine(args.engine)
    if args.every is not None:
        scenario = scenario.with_record_every(args.every)
    out = Path(args.out) if args.out else Path(scenario.output.dir)
    stem = f"{scenario.name}_{scenario.engine}" if args.suffix_engine else scenario.name
    sinks: list[Sink] = []
    paths: list[Path] = []
    if scenario.output.mcap and not args.no_mcap:
        paths.append(out / f"{stem}.mcap")
        sinks.append(McapSink(paths[-1]))
    if scenario.output.rrd and not args.no_rrd:
        paths.append(out / f"{stem}.rrd")
        sinks.append(RerunSink(paths[-1]))
    bar = _bar(scenario.n_steps, scenario.name, args.quiet)
    try:
        result = simulate(scenario, sinks=sinks, progress=bar.update if bar is not None else None, keep_log=False)
    finally:
        if bar is not None:
            bar.close()
    if not args.quiet:
        print(format_summary(result, [_size(p) for p in paths if p.exists()]))
    return _exit_of(result)


def cmd_validate(args: argparse.Namespace) -> int:
    """Check scenario files as ``run`` would (schema, model compile, names, start)
    without running them: one line per file, every problem listed."""
    from .run.prepare import prepare
    from .spec.scenario import load_scenario

    failed = 0
    for name in args.scenarios:
        try:
            scenario = load_scenario(name)
            if args.engine:
                scenario = scenario.with_engine(args.engine)
            setup = prepare(scenario)
        except PpcError as exc:
            failed += 1
            print(f"ppc-mujoco: error: {exc}", file=sys.stderr)
            continue
        if not args.quiet:
            print(
                f"{name}: ok ({scenario.name}: {scenario.controller_name} controller, {scenario.engine} engine, "
                f"{scenario.n_steps} steps of {scenario.control_period:g} s, model {setup.arm.path.name})"
            )
    return EXIT_BAD_INPUT if failed else EXIT_OK


def cmd_schema(args: argparse.Namespace) -> int:
    """Print (or write) the scenario JSON Schema."""
    from .spec.schema import schema_text

    text = schema_text()
    if args.output:
        with atomic_write(args.output) as f:
            f.write(text)
    else:
        sys.stdout.write(text)
    return EXIT_OK


def cmd_sweep(args: argparse.Namespace) -> int:
    from .apps.sweep import format_aggregate, load_sweep, run_sweep, scenarios

    if args.record and not (args.record.startswith("worst") or all(v.strip().isdigit() for v in args.record.split(","))):
        raise PpcError(f"--record: expected worst, worst:K or run numbers like 0,5, got {args.record!r}")
    sweep = load_sweep(args.sweep)
    out = Path(args.out) if args.out else Path(sweep.out_dir)
    rows_path = Path(args.rows) if args.rows else out / f"{sweep.name}.csv"
    total = sum(s.n_steps for _, _, s in scenarios(sweep))
    bar = _bar(total, sweep.name, args.quiet, force=args.progress)
    try:
        res = run_sweep(sweep, rows_path=rows_path, out=out, threads=args.threads, batch=args.batch, record=args.record,
                        progress=bar.update if bar is not None else None)
    finally:
        if bar is not None:
            bar.close()
    if not args.quiet:
        steps = sum(r["steps"] for r in res.rows)
        print(format_aggregate(sweep, res.aggregate, res.rows))
        print(f"\n  {res.wall:.1f} s wall, {steps / res.wall if res.wall > 0 else 0:,.0f} control steps/s; rows: {rows_path}")
        for path in res.recorded:
            print(f"  recorded {_size(path)}")
    if res.interrupted:
        print(f"ppc-mujoco: sweep interrupted: {len(res.rows)} finished rows kept in {rows_path}", file=sys.stderr)
        return EXIT_SIGTERM if res.signum == signal.SIGTERM or signal.SIGTERM in _SIGNALLED else EXIT_SIGINT
    return EXIT_OK


def _tolerances(args: argparse.Namespace) -> Tolerances:
    from .sinks.compare import Tolerance, ToleranceError, Tolerances, parse_tolerance

    try:
        default = Tolerance(args.atol, args.rtol)
    except ValueError as exc:
        raise ToleranceError(f"--atol/--rtol: {exc}") from None
    return Tolerances(default, dict(parse_tolerance(spec, default) for spec in args.tol))


def cmd_check(args: argparse.Namespace) -> int:
    from .sinks.replay import check_recording

    tol = _tolerances(args)
    res = check_recording(args.recording, against=args.against, tolerances=tol)
    rec, cmp = res.recording, res.comparison
    if rec.damage:
        verdict = "match" if cmp.ok else f"do not match ({cmp.first})"
        raise RecordingError(
            f"{args.recording}: {rec.damage}; these steps {verdict} a re-run of {res.source}, "
            "but a damaged file cannot serve as a reference (re-record it)"
        )
    if cmp.ok:
        print(f"PASS {args.recording}: {rec.describe()} match a re-run of {res.source} within {tol.default} |recorded|"
              + (f" (overrides: {', '.join(f'{k}: {v}' for k, v in tol.fields.items())})" if tol.fields else ""))
        _print_deviations(cmp, args.quiet)
        return EXIT_OK
    print(cmp.report())
    return EXIT_DRIFT


def _print_deviations(cmp, quiet: bool) -> None:
    if quiet:
        return
    if cmp.identical:
        print("  every compared value is bit-identical")
    else:
        print("  largest deviations:\n" + cmp.table(rows=6))


def cmd_diff(args: argparse.Namespace) -> int:
    from .sinks.compare import compare_recordings
    from .sinks.mcap import read_recording

    tol = _tolerances(args)
    a, b = read_recording(args.a), read_recording(args.b)
    for rec in (a, b):
        if rec.damage:
            raise RecordingError(f"{rec.path}: {rec.damage}")
    cmp = compare_recordings(a, b, tol)
    if cmp.ok:
        print(f"PASS: {args.b} matches {args.a} within {tol.default} |recorded| ({a.describe()})")
        _print_deviations(cmp, args.quiet)
        return EXIT_OK
    print(cmp.report())
    return EXIT_DRIFT


def _rerun_cli() -> list[str]:
    exe = shutil.which("rerun")
    return [exe] if exe else [sys.executable, "-m", "rerun"]


def cmd_view(args: argparse.Namespace) -> int:
    from .sinks.mcap import read_recording
    from .sinks.replay import write_rrd

    path = Path(args.recording)
    if not path.is_file():
        raise RecordingError(f"{path}: no such file")
    tmp = None
    if path.suffix == ".rrd":
        if args.save:
            raise RecordingError(f"{path}: --save rebuilds an .rrd from an .mcap recording; this is already an .rrd")
        with open(path, "rb") as f:
            magic = f.read(4)
        if not magic:
            raise RecordingError(f"{path}: empty file, not a Rerun recording")
        if not magic.startswith(b"RRF"):
            raise RecordingError(f"{path}: not a Rerun .rrd file (it does not start with the RRF magic bytes)")
        verify = subprocess.run(_rerun_cli() + ["rrd", "verify", str(path)], capture_output=True, text=True)
        if verify.returncode != 0 or "1 file verified" not in verify.stdout + verify.stderr:
            why = [line for line in (verify.stderr + verify.stdout).splitlines()
                   if line.strip() and not line.startswith("Error: Verification failed")]
            raise RecordingError(f"{path}: not a readable .rrd file (rerun rrd verify: {why[-1].strip() if why else 'failed'})")
        rrd = path
    else:
        rec = read_recording(path)
        if rec.damage:
            print(f"ppc-mujoco: warning: {path}: {rec.damage}; showing what was recovered", file=sys.stderr)
        if args.save:
            rrd = Path(args.save)
        else:
            tmp = tempfile.TemporaryDirectory(prefix="ppc-view-")
            rrd = Path(tmp.name) / (path.stem + ".rrd")
        write_rrd(rec, rrd)
        if args.save:
            print(f"wrote {_size(rrd)}")
            if not args.web:
                return EXIT_OK
    cmd = _rerun_cli() + (["--serve-web", "--bind", args.bind, "--web-viewer-port", str(args.port)] if args.web else []) + [str(rrd)]
    if args.web:
        print(f"serving the web viewer at http://{args.bind}:{args.port} (Ctrl-C to stop)", flush=True)
    try:
        return subprocess.call(cmd)
    except KeyboardInterrupt:
        return EXIT_OK
    finally:
        if tmp is not None:
            tmp.cleanup()


def cmd_plot(args: argparse.Namespace) -> int:
    from .apps.plots import plot_recordings
    from .sinks.mcap import read_recording

    recs = [read_recording(p) for p in args.recordings]
    for rec in recs:
        if rec.damage:
            print(f"ppc-mujoco: warning: {rec.path}: {rec.damage}; plotting what was recovered", file=sys.stderr)
        if not rec.n_steps:
            raise RecordingError(f"{rec.path}: no steps to plot")
    written = plot_recordings(recs, Path(args.out))
    print("wrote " + ", ".join(str(p) for p in written))
    return EXIT_OK


def _add_tolerance_options(p: argparse.ArgumentParser) -> None:
    from .sinks.compare import DEFAULT_ATOL, DEFAULT_RTOL

    p.add_argument("--atol", type=float, default=DEFAULT_ATOL, help=f"absolute tolerance (default {DEFAULT_ATOL:g})")
    p.add_argument("--rtol", type=float, default=DEFAULT_RTOL, help=f"relative tolerance (default {DEFAULT_RTOL:g})")
    p.add_argument("--tol", action="append", default=[], metavar="FIELD=ATOL[,RTOL]",
                   help="tolerance for one field, e.g. --tol e=1e-8 or --tol phi_hat=1e-7,1e-5 (repeatable)")
    p.add_argument("-q", "--quiet", action="store_true", help="on a match, print only the PASS line")


def _add_recording_commands(sub) -> None:
    c = sub.add_parser("check", help="re-run a recording's scenario with this code and compare; exit 1 on drift")
    c.add_argument("recording", help="MCAP recording (the reference)")
    c.add_argument("--against", metavar="SCENARIO", help="re-run this scenario file instead of the recorded one")
    _add_tolerance_options(c)
    c.set_defaults(func=cmd_check)

    d = sub.add_parser("diff", help="compare two MCAP recordings (no re-run); exit 1 if they differ")
    d.add_argument("a", help="reference recording")
    d.add_argument("b", help="recording compared against it")
    _add_tolerance_options(d)
    d.set_defaults(func=cmd_diff)

    v = sub.add_parser("view", help="open a recording in the Rerun viewer (an .mcap is rebuilt into an .rrd first)")
    v.add_argument("recording", help=".rrd or .mcap file")
    v.add_argument("--save", metavar="OUT.rrd", help="only write the rebuilt .rrd (from an .mcap), do not open a viewer")
    v.add_argument("--web", action="store_true", help="serve the web viewer (for a machine without a display)")
    v.add_argument("--bind", default="127.0.0.1", help="address for --web (default 127.0.0.1)")
    v.add_argument("--port", type=int, default=9090, help="web viewer port for --web (default 9090)")
    v.set_defaults(func=cmd_view)

    pl = sub.add_parser("plot", help="the paper's figures (PNG and PDF) from one or two MCAP recordings")
    pl.add_argument("recordings", nargs="+", metavar="RECORDING", help="MCAP recording(s); two: side by side (e.g. PPC and constant gain)")
    pl.add_argument("--out", required=True, metavar="DIR", help="output directory")
    pl.set_defaults(func=cmd_plot)


def cmd_baseline(args: argparse.Namespace) -> int:
    """Run the reference scenario, find the matched constant gain, write and run it."""
    from .apps.baseline import format_comparison, match_baseline, write_matched
    from .apps.summary import format_summary
    from .run.engine import Sink, simulate
    from .sinks.mcap import McapSink
    from .sinks.rerun import RerunSink
    from .spec.scenario import load_scenario

    base = Path(args.scenario)
    ref = load_scenario(base)  # bad input is reported before any run
    out = Path(args.out) if args.out else Path(ref.output.dir)
    say = (lambda line: None) if args.quiet else (lambda line: print(line, file=sys.stderr))
    b = match_baseline(base, args.match, engine=args.engine, log=say)
    target = Path(args.write) if args.write else out / f"{ref.name}_matched_{args.match}.yaml"
    matched = write_matched(b, base, target)
    sinks: list[Sink] = []
    paths: list[Path] = []
    if not args.no_mcap:
        paths.append(out / f"{matched.name}.mcap")
        sinks.append(McapSink(paths[-1]))
    if not args.no_rrd:
        paths.append(out / f"{matched.name}.rrd")
        sinks.append(RerunSink(paths[-1]))
    result = simulate(matched.with_engine(args.engine) if args.engine else matched, sinks=sinks, keep_log=False)
    if not args.quiet:
        print(format_summary(result, [_size(p) for p in paths if p.exists()] + [str(target)]))
        print()
        print(f"{ref.name} against its constant-gain baseline matched by {args.match} "
              f"(kappa = {', '.join(f'{v:.4f}' for v in b.kappa)}; {b.evaluations} runs to find it):")
        print(format_comparison(b))
    return EXIT_OK


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {_fmt(x)}" for k, x in v.items()) + "}"
    return str(v)


def cmd_study(args: argparse.Namespace) -> int:
    from .apps.studies import run_study

    say = (lambda s: None) if args.quiet else (lambda s: print(s, file=sys.stderr))
    res = run_study(args.name, figure=args.figure, table=args.table, say=say)
    print(f"study {res.name}: {len(res.rows)} runs")
    for k, v in res.findings.items():
        print(f"  {k}: {_fmt(v)}")
    print(f"  wrote {res.figure}, {res.table}")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    from .apps.studies import STUDIES

    p = argparse.ArgumentParser(
        prog="ppc-mujoco",
        description="Kinematic (joint-velocity) controllers with MuJoCo in the loop, logged to MCAP and Rerun.",
    )
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    r = sub.add_parser("run", help="simulate a scenario, write MCAP and .rrd, print a summary")
    r.add_argument("scenario", help="scenario YAML file")
    r.add_argument("--engine", choices=["mujoco", "kinematic"], help="override the scenario's engine")
    r.add_argument("--out", metavar="DIR", help="output directory (default: the scenario's output.dir, 'recordings')")
    r.add_argument("--suffix-engine", action="store_true", help="name outputs <name>_<engine>.{mcap,rrd}")
    r.add_argument("--no-mcap", action="store_true", help="do not write the MCAP file")
    r.add_argument("--no-rrd", action="store_true", help="do not write the Rerun file")
    r.add_argument("--every", type=_positive_int, metavar="N",
                   help="record every N-th control step (overrides output.every; the summary and metrics cover every step)")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress bar, no summary")
    r.set_defaults(func=cmd_run)

    v = sub.add_parser("validate", help="check scenario files (model, names, start) without running them")
    v.add_argument("scenarios", nargs="+", metavar="SCENARIO", help="scenario YAML files")
    v.add_argument("--engine", choices=["mujoco", "kinematic"], help="check with this engine instead of the scenario's")
    v.add_argument("-q", "--quiet", action="store_true", help="print only problems")
    v.set_defaults(func=cmd_validate)

    sc = sub.add_parser("schema", help="print the scenario files' JSON Schema (for editors)")
    sc.add_argument("-o", "--output", metavar="FILE", help="write it to FILE instead")
    sc.set_defaults(func=cmd_schema)

    w = sub.add_parser("sweep", help="run many variations of a scenario together, one row per run")
    w.add_argument("sweep", help="sweep YAML file (base scenario + what varies)")
    w.add_argument("--out", metavar="DIR", help="output directory (default: the sweep's output.dir)")
    w.add_argument("--rows", metavar="FILE", help="the per-run table (default: <out>/<name>.csv)")
    w.add_argument("--threads", type=int, default=0, help="threads for mujoco.batch (default 0: all CPUs)")
    w.add_argument("--batch", type=int, help="runs in flight at once (default: the sweep's batch, 1000)")
    w.add_argument("--record", metavar="WHICH", help="also write the full MCAP of runs: worst, worst:K, or I,J,...")
    w.add_argument("--progress", action="store_true", help="show the progress bar even when stderr is not a terminal")
    w.add_argument("-q", "--quiet", action="store_true", help="no progress bar, no table")
    w.set_defaults(func=cmd_sweep)
    _add_recording_commands(sub)

    b = sub.add_parser("baseline", help="constant-gain baseline matched to a reference run (same peak kappa or same effort)")
    b.add_argument("scenario", help="reference scenario YAML file (normally a ppc scenario)")
    b.add_argument("--match", choices=["peak_kappa", "effort"], default="effort",
                   help="peak_kappa: kappa_i = max_t kappa_i of the reference; effort: same int |u|^2 dt (bisection)")
    b.add_argument("--engine", choices=["mujoco", "kinematic"], help="override the scenario's engine")
    b.add_argument("--out", metavar="DIR", help="output directory (default: the scenario's output.dir)")
    b.add_argument("--write", metavar="FILE", help="where to write the matched scenario (default: DIR/<name>_matched_<match>.yaml)")
    b.add_argument("--no-mcap", action="store_true", help="do not write the matched run's MCAP file")
    b.add_argument("--no-rrd", action="store_true", help="do not write the matched run's Rerun file")
    b.add_argument("-q", "--quiet", action="store_true", help="no output")
    b.set_defaults(func=cmd_baseline)

    st = sub.add_parser("study", help="run a study (scenarios/studies/NAME.yaml): a loop of runs, a table and a figure")
    st.add_argument("name", help="study name (" + ", ".join(STUDIES) + ") or a study file")
    st.add_argument("--figure", metavar="PNG", help="figure path (default: docs/figures/NAME.png)")
    st.add_argument("--table", metavar="CSV", help="rows path (default: recordings/studies/NAME.csv)")
    st.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    st.set_defaults(func=cmd_study)
    return p


def _positive_int(text: str) -> int:
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return int(text)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.getsignal(signal.SIGTERM)
    _SIGNALLED.clear()
    if main_thread:  # SIGTERM outside a run (which notes it itself) ends the command as Ctrl-C does
        signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return args.func(args)
    except WriteError as exc:  # disk full, file too large, no permission, folder removed
        print(f"ppc-mujoco: error: {exc}", file=sys.stderr)
        return EXIT_WRITE_FAILED
    except PpcError as exc:
        print(f"ppc-mujoco: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:  # before or after the run's loop (which handles its own)
        print("ppc-mujoco: interrupted", file=sys.stderr)
        return EXIT_SIGTERM if signal.SIGTERM in _SIGNALLED else EXIT_SIGINT
    except BrokenPipeError:  # output piped into `head` and the like: not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, previous if previous is not None else signal.SIG_DFL)


def _interrupt(signum, frame):
    """SIGINT or SIGTERM outside a run (which notes them itself, ``run.signals``): the command
    ends as on Ctrl-C. Both are then ignored, so that a second one cannot land in the code
    that reports the first."""
    _SIGNALLED.append(signum)
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, signal.SIG_IGN)
    raise KeyboardInterrupt


def entry() -> None:
    """The ``ppc-mujoco`` command: ``main()``, then exit without the interpreter's teardown.

    It takes over SIGINT and SIGTERM before anything heavy is imported (this module imports
    only the standard library; each command imports the rest), so that a signal at any moment,
    start-up included, ends the command with ``ppc-mujoco: interrupted`` and exit code 130
    (SIGTERM: 143), never a traceback.

    Every file has been closed and every thread joined when ``main`` returns, so tearing the
    interpreter down (numba's LLVM, Rerun's and MuJoCo's libraries) only costs time: about
    0.3 s measured after a run, a quarter of a short run's wall time."""
    try:
        for s in (signal.SIGINT, signal.SIGTERM):
            signal.signal(s, _interrupt)
        try:
            code = main()
        except SystemExit as exc:  # argparse: --help, --version, a bad option
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else EXIT_BAD_INPUT)
            if exc.code is not None and not isinstance(exc.code, int):
                print(exc.code, file=sys.stderr)
    except BaseException as exc:
        # The interrupt itself, or what became of it: raised inside a C extension's import
        # (MuJoCo's), it comes out as "ImportError: initialization failed".
        if not (isinstance(exc, KeyboardInterrupt) or _SIGNALLED):
            raise
        with contextlib.suppress(OSError):
            print("ppc-mujoco: interrupted", file=sys.stderr)
        code = EXIT_SIGTERM if signal.SIGTERM in _SIGNALLED else EXIT_SIGINT
    for s in (signal.SIGINT, signal.SIGTERM):  # from here on, only the exit is left
        signal.signal(s, signal.SIG_IGN)
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError):
            stream.flush()
    os._exit(code)


if __name__ == "__main__":
    entry()
