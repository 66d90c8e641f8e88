"""Command line: ``ppc-mujoco run SCENARIO``, ``check``, ``diff``, ``view``, ``plot``, ``validate``, ``schema``, ``sweep``;
``main(argv) -> exit code``.

Exit codes: 0 success; 1 drift (``check``, ``diff``: the recordings differ); 2 bad input
(scenario, model, recording); 3 the run did not complete as specified (stopped by a
bound or a fault), or the machine refused (out of memory, ``errors.ResourceError``); 4 an
output could not be written (disk full, file too large, no permission, its folder
removed: one line naming the file and the cause; the unfinished
files removed, earlier ones left as they were); 130 / 143 interrupted by SIGINT / SIGTERM
(the recordings hold every step up to the signal).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import tempfile
import threading
import time
import webbrowser
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn, Optional

from tqdm import tqdm

from .apps import estimate
from .apps.baseline import MATCHES, format_comparison, match_baseline, write_matched
from .apps.live import Pacer, both
from .apps.notices import compile_notice
from .apps.summary import format_summary
from .apps.viewer import (
    WebViewer,
    check_viewer_url,
    has_display,
    open_native,
    serve_web,
    spawn_native,
    verify_rrd,
    wait_for_stop,
)
from .errors import PpcError, RecordingError, ResourceError, ViewerError, WriteError
from .reading import kind_of
from .simulation.engine import simulate
from .simulation.prepare import prepare
from .sinks.compare import DEFAULT_ATOL, DEFAULT_RTOL, Tolerance, ToleranceError, Tolerances, compare_recordings, parse_tolerance
from .sinks.files import atomic_write, writing
from .sinks.foxglove_live import DEFAULT_PORT, HOST, FoxgloveSink
from .sinks.mcap import ROS2_MESSAGES, read_recording
from .sinks.outputs import run_sinks
from .spec import shipped
from .spec.scenario import load_scenario
from .spec.schema import schema_text
from .version import __version__, version_differences

if TYPE_CHECKING:
    from .apps.executors import Executor

# The modules of the other commands (studies, sweeps, the goldens, a recording's re-run, the
# plots) are imported by the command that uses them: ``run``'s start-up does not pay for
# their imports (the studies' and sweeps' pydantic models, matplotlib's set-up: about 0.1 s
# of CPU).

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


def _bar(total: Optional[int], desc: str, quiet: bool, force: bool = False, unit: str = "step"):
    """A tqdm bar on a terminal (or when forced), else None; control steps in SI units (1.2M),
    runs counted one by one; total None when unknown."""
    if (sys.stderr.isatty() and not quiet) or force:
        return tqdm(total=total, unit=unit, unit_scale=unit == "step", desc=desc, leave=False, smoothing=0.1)
    return None


def cmd_run(args: argparse.Namespace) -> int:
    asked = load_scenario(shipped.find(args.scenario))
    if args.engine:
        asked = asked.with_engine(args.engine)
    if args.every is not None:
        asked = asked.with_record_every(args.every)
    setup = prepare(asked)  # what comes from the model (timestep, q0, ...) filled in; bad input before any file or viewer
    scenario = setup.scenario
    out = Path(args.out) if args.out else Path(scenario.output.dir)
    estimate.check(estimate.of_run(scenario, out, mcap=scenario.output.mcap and not args.no_mcap,
                                   rrd=scenario.output.rrd and not args.no_rrd),
                   scenario.source_path or args.scenario, allow=args.allow_large)
    stem = f"{scenario.name}_{scenario.engine}" if args.suffix_engine else scenario.name
    live, viewer = _live_viewer(args)
    sinks, paths = run_sinks(out, stem, mcap=scenario.output.mcap and not args.no_mcap,
                             rrd=scenario.output.rrd and not args.no_rrd, live=live)
    if args.foxglove:
        sinks.append(_foxglove(args))
    pacer = Pacer(scenario.control_period, args.realtime) if args.realtime else None
    bar = _bar(scenario.n_steps, scenario.name, args.quiet)
    try:
        result = simulate(setup, sinks=sinks, progress=both(bar.update if bar is not None else None, pacer), keep_log=False,
                          compiling=None if args.quiet else compile_notice(bar=bar))
    except BaseException:
        if viewer is not None:
            viewer.stop()
        raise
    finally:
        if bar is not None:
            bar.close()
    if not args.quiet:
        print(format_summary(result, [_size(p) for p in paths if p.exists()]), flush=True)
    code = _exit_of(result)
    if viewer is not None:
        stopped = wait_for_stop(viewer, say=lambda line: print(line, flush=True))
        return code if code or not stopped else stopped
    return code


def _foxglove(args: argparse.Namespace) -> FoxgloveSink:
    """The Foxglove WebSocket server of ``--foxglove``, its URL printed."""
    try:
        sink = FoxgloveSink(args.foxglove_port, wait=args.foxglove_wait)
    except RuntimeError as exc:  # foxglove-sdk's FoxgloveError: the port taken, ...
        raise ViewerError(f"cannot serve Foxglove on {HOST}:{args.foxglove_port}: {exc}") from None
    print(f"streaming the run to Foxglove: {sink.url} (Foxglove: Open connection, Foxglove WebSocket)", flush=True)
    return sink


def _live_viewer(args: argparse.Namespace) -> tuple[list[str], Optional[WebViewer]]:
    """The viewers ``run`` streams to (``--spawn``, ``--connect``, ``--serve-web``): their
    gRPC URLs, and the web viewer this process serves (None if none)."""
    for url in args.connect:
        check_viewer_url(url)
    live = list(args.connect)
    if args.spawn:
        live.append(spawn_native())
    viewer = None
    if args.serve_web:
        viewer = WebViewer.start(None, bind=args.bind, web_port=args.port, grpc_port=args.grpc_port)
        live.append(viewer.grpc_url)
        print(f"streaming the run to the Rerun web viewer: {viewer.url}", flush=True)
        if not args.no_open and has_display():
            webbrowser.open(viewer.url)
    return live, viewer


def cmd_validate(args: argparse.Namespace) -> int:
    """Check scenario files as ``run`` would (schema, model compile, names, start)
    without running them: one line per file, every problem listed."""
    failed = 0
    starved = False  # the machine refused (memory): exit 3, not 2
    for name in args.scenarios:
        try:
            scenario = load_scenario(shipped.find(name))
            if args.engine:
                scenario = scenario.with_engine(args.engine)
            setup = prepare(scenario)
            work = estimate.of_run(setup.scenario, Path(scenario.output.dir), mcap=scenario.output.mcap,
                                   rrd=scenario.output.rrd)
            estimate.check(work, scenario.source_path or name, allow=args.allow_large)
        except PpcError as exc:
            failed += 1
            starved = starved or isinstance(exc, ResourceError)
            _say_error(exc)
            continue
        if not args.quiet:
            resolved = setup.scenario
            print(
                f"{name}: ok ({resolved.name}: {resolved.controller_name} controller, {resolved.engine} engine, "
                f"{resolved.n_steps} steps of {resolved.control_period:g} s, model {setup.arm.path.name}; "
                f"{work.describe()})"
            )
            for note in setup.notes:
                print(f"  {note}")
            for warning in setup.warnings:
                print(f"  warning: {warning}")
    return EXIT_RUN_FAILED if starved else EXIT_BAD_INPUT if failed else EXIT_OK


def cmd_schema(args: argparse.Namespace) -> int:
    """Print (or write) the scenario JSON Schema; with --ros2 DIR, write the ROS 2 message
    definitions of the MCAP channels instead (Step.msg, Event.msg)."""
    if args.ros2:
        folder = Path(args.ros2)
        folder.mkdir(parents=True, exist_ok=True)
        for name, text in ROS2_MESSAGES.items():
            with atomic_write(folder / name) as f:
                f.write(text)
            print(f"wrote {folder / name}")
        return EXIT_OK
    text = schema_text()
    if args.output:
        with atomic_write(args.output) as f:
            f.write(text)
        print(f"wrote {args.output}")
    else:
        sys.stdout.write(text)
    return EXIT_OK


def _sweep_executor(args: argparse.Namespace) -> Executor:
    from .apps.executors import LocalExecutor, RayExecutor  # noqa: PLC0415 -- the command's own modules, at its start

    if args.executor == "ray":
        return RayExecutor(address=args.address, threads=args.threads or 1)
    if args.address:
        raise PpcError("--address joins a Ray cluster: it needs --executor ray")
    return LocalExecutor(threads=args.threads)


def cmd_sweep(args: argparse.Namespace) -> int:
    from .apps.sweep import check_options, format_aggregate, load_sweep, resumable, run_sweep  # noqa: PLC0415 -- as above

    sweep = load_sweep(shipped.find(args.sweep, "sweep"))
    check_options(sweep, batch=args.batch, threads=args.threads, record=args.record)  # before a Ray cluster starts
    folder = Path(args.resume).parent if args.resume else Path(args.out or sweep.out_dir)
    estimate.check(estimate.of_sweep_runs(sweep.n_runs, sweep.n, sweep.run_steps, folder), sweep.path, allow=args.allow_large)
    if args.resume:
        rows_path = resumable(args.resume).csv
        for option, value in (("--rows", args.rows), ("--out", args.out)):
            if value and not (option == "--rows" and Path(value) == rows_path):
                raise PpcError(f"{option} {value} and --resume {args.resume}: a resumed sweep continues in the file "
                               "resumed (its recordings go beside it); give one of them")
        out = rows_path.parent
    else:
        out = Path(args.out) if args.out else Path(sweep.out_dir)
        rows_path = Path(args.rows) if args.rows else out / f"{sweep.name}.csv"
    executor = _sweep_executor(args)
    t0 = time.perf_counter()
    with executor:  # connected (a Ray cluster joined or started) before the bar's clock starts
        startup = time.perf_counter() - t0
        bar = _bar(sweep.n_runs, sweep.name, args.quiet, force=args.progress, unit="run")
        try:
            res = run_sweep(sweep, rows_path=rows_path, out=out, executor=executor, batch=args.batch, record=args.record,
                            progress=bar.update if bar is not None else None, resume=bool(args.resume))
        finally:
            if bar is not None:
                bar.close()
    if not args.quiet:
        print(format_aggregate(sweep, res.aggregate, res.rows))
        speed = f"{res.computed / res.wall if res.wall > 0 else 0:,.1f} runs/s"
        if not res.resumed:
            speed += f", {sum(r['steps'] for r in res.rows) / res.wall if res.wall > 0 else 0:,.0f} control steps/s"
        print(f"\n  {res.computed} runs in {res.wall:.1f} s wall ({speed})"
              + (f", {res.resumed} rows resumed from the file" if res.resumed else "")
              + (f"; Ray connected in {startup:.1f} s" if args.executor == "ray" else ""))
        print(f"  rows: {rows_path}" + (f", {res.parquet_path}" if res.parquet_path else ""))
        for path in res.recorded:
            print(f"  recorded {_size(path)}")
    if res.interrupted:
        print(f"ppc-mujoco: sweep interrupted: {len(res.rows)} of {sweep.n_runs} rows kept in {rows_path} "
              f"(ppc-mujoco sweep {args.sweep} --resume {rows_path} computes the rest)", file=sys.stderr)
        return EXIT_SIGTERM if res.signum == signal.SIGTERM or signal.SIGTERM in _SIGNALLED else EXIT_SIGINT
    return EXIT_OK


def _tolerances(args: argparse.Namespace) -> Tolerances:
    try:
        default = Tolerance(args.atol, args.rtol)
    except ValueError as exc:
        raise ToleranceError(f"--atol/--rtol: {exc}") from None
    return Tolerances(default, dict(parse_tolerance(spec, default) for spec in args.tol))


def cmd_check(args: argparse.Namespace) -> int:
    from .sinks.replay import check_recording, interrupted, steps_reached  # noqa: PLC0415 -- the command's own modules

    tol = _tolerances(args)
    res = check_recording(args.recording, against=args.against, tolerances=tol, compiling=compile_notice())
    rec, cmp = res.recording, res.comparison
    _print_versions(rec, "re-run")
    if interrupted(rec) and not rec.damage:
        planned = rec.info.get("planned_steps", "?")
        t_last = f"{rec.steps['t'][-1]:.3f} s" if rec.n_steps and "t" in rec.steps else "its start"
        verdict = "match" if cmp.ok else f"do not match ({cmp.first})"
        raise RecordingError(
            f"{args.recording}: the recorded run was interrupted at t = {t_last}, after "
            f"{steps_reached(rec, int(rec.info.get('record_every', '1')))} of {planned} planned steps; "
            f"these steps {verdict} a re-run of {res.source} as far, but an interrupted run cannot serve as a reference (re-record it)"
        )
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


def _print_versions(rec, what: str, other=None) -> None:
    """A line before the verdict when the recording was made with other versions of what
    decides its bits (MuJoCo, numba, NumPy): a drift may be theirs, not the code's."""
    differences = version_differences(rec.dependency_versions(), None if other is None else other.dependency_versions())
    if differences:
        print(f"note: {rec.path} was recorded with other versions than the {what}: {'; '.join(differences)}")


def _print_deviations(cmp, quiet: bool) -> None:
    if quiet:
        return
    if cmp.identical:
        print("  every compared value is bit-identical")
    else:
        print("  largest deviations:\n" + cmp.table(rows=6))


def cmd_diff(args: argparse.Namespace) -> int:
    tol = _tolerances(args)
    a, b = read_recording(args.a), read_recording(args.b)
    for rec in (a, b):
        if rec.damage:
            raise RecordingError(f"{rec.path}: {rec.damage}")
    _print_versions(a, "other recording", other=b)
    cmp = compare_recordings(a, b, tol)
    if cmp.ok:
        print(f"PASS: {args.b} matches {args.a} within {tol.default} |recorded| ({a.describe()})")
        _print_deviations(cmp, args.quiet)
        return EXIT_OK
    print(cmp.report())
    return EXIT_DRIFT


def cmd_view(args: argparse.Namespace) -> int:
    from .sinks.replay import write_rrd  # noqa: PLC0415 -- the command's own modules, at its start

    path = Path(args.recording)
    if not path.is_file():
        raise RecordingError(f"{path}: " + (f"it is {kind_of(path.stat().st_mode)}, not a recording file" if path.exists()
                                            else "no such file"))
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
        why = verify_rrd(path)
        if why is not None:
            raise RecordingError(f"{path}: not a readable .rrd file (rerun rrd verify: {why})")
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
        try:
            write_rrd(rec, rrd)
        except BaseException:
            if tmp is not None:
                tmp.cleanup()
            raise
        if args.save:
            print(f"wrote {_size(rrd)}")
            if not args.web:
                return EXIT_OK
    cleanup = tmp.cleanup if tmp is not None else (lambda: None)
    if args.web:
        return serve_web(rrd, bind=args.bind, web_port=args.port, grpc_port=args.grpc_port, open_browser=not args.no_open,
                         say=lambda line: print(line, flush=True), cleanup=cleanup)
    return open_native(rrd, cleanup=cleanup)


def cmd_plot(args: argparse.Namespace) -> int:
    from .apps.plots import plot_recordings  # noqa: PLC0415 -- the command's own modules, at its start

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
    v.add_argument("--port", type=int, default=0, help="web viewer (HTTP) port for --web (default 0: a free one)")
    v.add_argument("--grpc-port", type=int, default=0, help="port of the gRPC proxy that holds the data (default 0: a free one)")
    v.add_argument("--no-open", action="store_true", help="print the URL only, do not open a browser")
    v.set_defaults(func=cmd_view)

    pl = sub.add_parser("plot", help="the paper's figures (PNG and PDF) from one or two MCAP recordings")
    pl.add_argument("recordings", nargs="+", metavar="RECORDING",
                    help="MCAP recording(s); several: side by side, a column each (e.g. PPC and constant gain)")
    pl.add_argument("--out", default="runs/figures", metavar="DIR", help="output directory (default: runs/figures)")
    pl.set_defaults(func=cmd_plot)


def cmd_baseline(args: argparse.Namespace) -> int:
    """Run the reference scenario, find the matched constant gain, write and run it."""
    base = shipped.find(args.scenario)
    ref = load_scenario(base)  # bad input is reported before any run
    out = Path(args.out) if args.out else Path(ref.output.dir)
    say = (lambda line: None) if args.quiet else (lambda line: print(line, file=sys.stderr))
    b = match_baseline(base, args.match, engine=args.engine, log=say)
    target = Path(args.write) if args.write else out / f"{ref.name}_matched_{args.match}.yaml"
    matched = write_matched(b, base, target)
    sinks, paths = run_sinks(out, matched.name, mcap=not args.no_mcap, rrd=not args.no_rrd)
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
    from .apps.studies import OUT_DIR, draw_figure, load_study, read_tables, run_study, summarise  # noqa: PLC0415 -- as above

    say = (lambda s: None) if args.quiet else (lambda s: print(s, file=sys.stderr))
    if args.tables_from:
        sf, path = load_study(args.name)
        tables = read_tables(sf, path.stem, Path(args.tables_from))
        print("\n".join(summarise(sf, tables)))
        if args.figure:
            print(f"  wrote {draw_figure(sf, path, tables, Path(args.figure), threads=args.threads, say=say)}")
        return EXIT_OK
    draws = [int(v) for v in args.draws.split(",")] if args.draws else None
    out = Path(args.out) if args.out else OUT_DIR
    res = run_study(args.name, out, draws=draws, threads=args.threads, figure=not args.no_figure, say=say)
    print("\n".join(res.summary))
    print(f"  wrote {', '.join(str(f) for f in res.files)}")
    return EXIT_OK


def cmd_init(args: argparse.Namespace) -> int:
    """Copy the shipped scenarios (with studies and sweeps) and models into DIR, to edit."""
    with writing(args.dir):
        written = shipped.copy_out(Path(args.dir), force=args.force)
    print(f"copied {len(written)} files into {args.dir}/scenarios and {args.dir}/models; "
          f"run one with: cd {args.dir} && ppc-mujoco run scenarios/paper.yaml (or: ppc-mujoco run paper)")
    return EXIT_OK


def cmd_golden(args: argparse.Namespace) -> int:
    """List or rewrite the committed references of a checkout."""
    from .apps.golden import RECORDINGS, goldens, study_references, update_recordings, update_studies  # noqa: PLC0415

    root = Path(args.root)
    if not (root / RECORDINGS).is_dir():
        raise RecordingError(f"{root / RECORDINGS}: no such folder (golden works in a checkout of ppc-mujoco; --root DIR)")
    if args.action == "list":
        if args.studies:
            for ref in study_references(root, args.names):
                n = len(ref.tables)
                print(f"{ref.name}: {n} table{'s' if n != 1 else ''} ({ref.tables[0].parent}/{ref.name}_*.csv) and {ref.figure}, "
                      f"from {ref.study}")
        else:
            for g in goldens(root, args.names):
                print(f"{g.path}: from {g.scenario} ({g.engine} engine)")
            print("(the study tables: golden list --studies)")
        return EXIT_OK
    if args.studies:
        update_studies(root, args.names)
    else:
        update_recordings(root, args.names)
    return EXIT_OK


class _Parser(argparse.ArgumentParser):
    """argparse with the tool's one-line errors: ``ppc-mujoco run: error: argument --engine:
    invalid choice: 'mujuco' (choose from mujoco, kinematic); see ppc-mujoco run --help``."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}; see {self.prog} --help\n")


def _say_error(exc: Exception) -> None:
    """``ppc-mujoco: error: ...`` on stderr, on every line of a message that lists several problems."""
    for line in str(exc).splitlines() or [""]:
        print(f"ppc-mujoco: error: {line}", file=sys.stderr)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="ppc-mujoco",
        description="Kinematic (joint-velocity) controllers with MuJoCo in the loop, logged to MCAP and Rerun.",
    )
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    r = sub.add_parser("run", help="simulate a scenario, write MCAP and .rrd, print a summary")
    r.add_argument("scenario", help="scenario YAML file, or the name of a shipped one (paper, funnel, three_dof, ...)")
    r.add_argument("--engine", choices=["mujoco", "kinematic"], help="override the scenario's engine")
    r.add_argument("--out", metavar="DIR", help="output directory (default: the scenario's output.dir, 'runs')")
    r.add_argument("--suffix-engine", action="store_true", help="name outputs <name>_<engine>.{mcap,rrd}")
    r.add_argument("--no-mcap", action="store_true", help="do not write the MCAP file")
    r.add_argument("--no-rrd", action="store_true", help="do not write the Rerun file")
    r.add_argument("--every", type=_positive_int, metavar="N",
                   help="record every N-th control step (overrides output.every; the summary and metrics cover every step)")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress bar, no summary")
    r.add_argument(estimate.ALLOW, action="store_true",
                   help=f"run even if it takes more than {estimate.RUN_STEPS:.0e} control steps or more than the "
                        "free disk space (estimated before it starts)")
    live = r.add_argument_group("live viewing (the run streamed to a Rerun viewer in blocks of 1000 steps as it goes)")
    live.add_argument("--spawn", action="store_true", help="open the native viewer and stream to it")
    live.add_argument("--connect", action="append", default=[], metavar="URL",
                      help="stream to a running viewer or server, e.g. rerun+http://127.0.0.1:9876/proxy (repeatable)")
    live.add_argument("--serve-web", action="store_true",
                      help="serve the web viewer (its URL printed); it keeps serving after the run until Ctrl-C")
    live.add_argument("--bind", default="127.0.0.1", help="address for --serve-web (default 127.0.0.1)")
    live.add_argument("--port", type=int, default=0, help="web viewer port for --serve-web (default 0: a free one)")
    live.add_argument("--grpc-port", type=int, default=0, help="gRPC port for --serve-web (default 0: a free one)")
    live.add_argument("--no-open", action="store_true", help="do not open a browser for --serve-web")
    live.add_argument("--realtime", nargs="?", const=1.0, type=_positive_float, metavar="FACTOR",
                      help="pace the run: FACTOR simulated seconds per second (default 1), for a live view")
    live.add_argument("--foxglove", action="store_true",
                      help="stream the run to Foxglove over a WebSocket on 127.0.0.1 (the MCAP's topics; its URL printed)")
    live.add_argument("--foxglove-port", type=int, default=DEFAULT_PORT, metavar="PORT",
                      help=f"port for --foxglove (default {DEFAULT_PORT}; 0: a free one)")
    live.add_argument("--foxglove-wait", type=float, default=0.0, metavar="S",
                      help="with --foxglove, wait up to S seconds for a client to subscribe before the first step")
    r.set_defaults(func=cmd_run)

    v = sub.add_parser("validate", help="check scenario files (model, names, start) without running them")
    v.add_argument("scenarios", nargs="+", metavar="SCENARIO", help="scenario YAML files (or names of shipped ones)")
    v.add_argument("--engine", choices=["mujoco", "kinematic"], help="check with this engine instead of the scenario's")
    v.add_argument("-q", "--quiet", action="store_true", help="print only problems")
    v.add_argument(estimate.ALLOW, action="store_true", help="accept files over the limits run would refuse")
    v.set_defaults(func=cmd_validate)

    sc = sub.add_parser("schema", help="print the scenario files' JSON Schema (for editors)")
    sc.add_argument("-o", "--output", metavar="FILE", help="write it to FILE instead")
    sc.add_argument("--ros2", metavar="DIR", help="write the ROS 2 .msg files of /ppc/step and /ppc/events into DIR instead "
                                                  "(the repository's: ros2/ppc_mujoco/msg)")
    sc.set_defaults(func=cmd_schema)

    w = sub.add_parser("sweep", help="run many variations of a scenario together, one row per run")
    w.add_argument("sweep", help="sweep YAML file (base scenario + what varies), or a shipped one's name (phi_hat0, kv_period)")
    w.add_argument("--out", metavar="DIR", help="output directory (default: the sweep's output.dir, 'runs')")
    w.add_argument("--rows", metavar="FILE", help="the per-run table (default: <out>/<name>.csv)")
    w.add_argument(estimate.ALLOW, action="store_true",
                   help=f"run even if it has more than {estimate.RUNS:.0e} runs or {estimate.SWEEP_STEPS:.0e} control "
                        "steps, or its rows more than the free disk space (estimated before it starts)")
    w.add_argument("--threads", type=int, default=0,
                   help="threads stepping a batch (default 0: all CPUs; with --executor ray: per task, default 1)")
    w.add_argument("--batch", type=int,
                   help="runs in flight at once, and the unit of saving rows (default: the sweep's batch, 1000; "
                        "on Ray the runs of one task, cut smaller so that every CPU has work)")
    w.add_argument("--executor", choices=["local", "ray"], default="local",
                   help="local: this process; ray: batches as Ray tasks (pip install 'ppc-mujoco[ray]')")
    w.add_argument("--address", metavar="ADDR",
                   help="Ray cluster to join: auto, HOST:PORT or ray://HOST:PORT (default: $RAY_ADDRESS, else a "
                        "private Ray instance on this machine)")
    w.add_argument("--resume", metavar="ROWS",
                   help="continue the sweep whose rows are in the CSV file ROWS (written by an earlier run of it): only "
                        "the missing runs are computed, in that file, --record's MCAPs beside it; refused if the sweep's "
                        "files changed since, and with --out or --rows")
    w.add_argument("--record", metavar="WHICH", help="also write the full MCAP of runs: worst, worst:K, or I,J,...")
    w.add_argument("--progress", action="store_true", help="show the progress bar even when stderr is not a terminal")
    w.add_argument("-q", "--quiet", action="store_true", help="no progress bar, no table")
    w.set_defaults(func=cmd_sweep)
    _add_recording_commands(sub)

    b = sub.add_parser("baseline", help="constant-gain baseline matched to a reference run (same peak kappa or same effort)")
    b.add_argument("scenario", help="reference scenario YAML file or shipped name (normally a ppc scenario)")
    b.add_argument("--match", choices=list(MATCHES), default="effort",
                   help="peak_kappa: kappa_i = max_t kappa_i of the reference; effort (default): same int |u|^2 dt; "
                   "feedback_effort: same int |u - J^-1 xdot_d|^2 dt; peak_kappa_e: same max |kappa_i e_i| (the last three by "
                   "bisection)")
    b.add_argument("--engine", choices=["mujoco", "kinematic"], help="override the scenario's engine")
    b.add_argument("--out", metavar="DIR", help="output directory (default: the scenario's output.dir)")
    b.add_argument("--write", metavar="FILE", help="where to write the matched scenario (default: DIR/<name>_matched_<match>.yaml)")
    b.add_argument("--no-mcap", action="store_true", help="do not write the matched run's MCAP file")
    b.add_argument("--no-rrd", action="store_true", help="do not write the matched run's Rerun file")
    b.add_argument("-q", "--quiet", action="store_true", help="no output")
    b.set_defaults(func=cmd_baseline)

    st = sub.add_parser("study", help="run a study (scenarios/studies/NAME.yaml) on the batched engine: tables, a figure, a summary")
    st.add_argument("name", help="study name (" + ", ".join(shipped.study_names()) + ") or a study file")
    st.add_argument("--out", metavar="DIR", help="write NAME_BLOCK.csv and NAME.png into DIR (default: runs/studies; the "
                    "committed tables and figures: golden update --studies)")
    st.add_argument("--from", dest="tables_from", metavar="DIR", help="run nothing: print the summary of the tables in DIR")
    st.add_argument("--figure", metavar="PNG", help="with --from: draw the study's figure from those tables")
    st.add_argument("--draws", metavar="I,J,...", help="only these draws of the population (their rows are the full study's)")
    st.add_argument("--threads", type=int, default=2, help="threads stepping the runs (default 2)")
    st.add_argument("--no-figure", action="store_true", help="tables and summary only")
    st.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    st.set_defaults(func=cmd_study)

    i = sub.add_parser("init", help="copy the shipped scenarios and models into DIR, to edit them")
    i.add_argument("dir", metavar="DIR", help="target folder (created; existing files are kept unless --force)")
    i.add_argument("--force", action="store_true", help="overwrite files already there")
    i.set_defaults(func=cmd_init)

    g = sub.add_parser("golden", help="list or rewrite the committed references (recordings/*.mcap, study tables)")
    g.add_argument("action", choices=["list", "update"], help="list: the goldens and their scenarios; update: re-run and rewrite them")
    g.add_argument("names", nargs="*", metavar="NAME", help="only these (recording or study names; default: all)")
    g.add_argument("--studies", action="store_true", help="the study tables and figures instead of the recordings")
    g.add_argument("--root", default=".", metavar="DIR", help="the checkout (default: the working directory)")
    g.set_defaults(func=cmd_golden)
    return p


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
    return value


def _positive_int(text: str) -> int:
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return int(text)


def _parse(argv: list[str] | None) -> argparse.Namespace:
    """The command line, with ``golden update --studies NAME``: argparse (before Python 3.12)
    gives an optional positional list (``names``) nothing when an option comes between it and
    the positional before, and refuses the names after the option as unrecognized."""
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra and getattr(args, "func", None) is cmd_golden and not any(e.startswith("-") for e in extra):
        args.names = [*args.names, *extra]
    elif extra:
        parser.parse_args(argv)  # argparse's own one line for what it does not know
    return args


def main(argv: list[str] | None = None) -> int:
    args = _parse(argv)
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.getsignal(signal.SIGTERM)
    _SIGNALLED.clear()
    if main_thread:  # SIGTERM outside a run (which notes it itself) ends the command as Ctrl-C does
        signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return args.func(args)
    except WriteError as exc:  # disk full, file too large, no permission, folder removed
        _say_error(exc)
        return EXIT_WRITE_FAILED
    except ResourceError as exc:  # the machine refused (memory, address space), not the input
        _say_error(exc)
        return EXIT_RUN_FAILED
    except PpcError as exc:
        _say_error(exc)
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
