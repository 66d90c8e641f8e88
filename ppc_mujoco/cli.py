"""Command line: ``ppc-mujoco run SCENARIO``; ``main(argv) -> exit code``.

Exit codes: 0 success; 2 bad input (scenario, model, recording); 3 the run did not
complete as specified (stopped by a bound or a fault); 130 / 143 interrupted by
SIGINT / SIGTERM (the recordings hold every step up to the signal).
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from . import __version__
from .errors import PpcError

EXIT_OK, EXIT_BAD_INPUT, EXIT_RUN_FAILED = 0, 2, 3
EXIT_SIGINT, EXIT_SIGTERM = 130, 143


_SIGNALLED: list[int] = []


def _on_sigterm(signum, frame):
    """SIGTERM, delivered as an interrupt so the run finalises its recordings."""
    _SIGNALLED.append(signum)
    raise KeyboardInterrupt


def _size(path: Path) -> str:
    return f"{path} ({path.stat().st_size / 1e6:.1f} MB)"


def cmd_run(args: argparse.Namespace) -> int:
    from .engines import simulate
    from .recording.mcap import McapSink
    from .recording.rerun import RerunSink
    from .scenario import load_scenario
    from .summary import format_summary

    scenario = load_scenario(args.scenario)
    if args.engine:
        scenario = scenario.with_engine(args.engine)
    out = Path(args.out) if args.out else Path(scenario.output.dir)
    stem = f"{scenario.name}_{scenario.engine}" if args.suffix_engine else scenario.name
    sinks, paths = [], []
    if scenario.output.mcap and not args.no_mcap:
        paths.append(out / f"{stem}.mcap")
        sinks.append(McapSink(paths[-1]))
    if scenario.output.rrd and not args.no_rrd:
        paths.append(out / f"{stem}.rrd")
        sinks.append(RerunSink(paths[-1]))

    progress = None
    bar = None
    if sys.stderr.isatty() and not args.quiet:
        from tqdm import tqdm

        bar = tqdm(total=scenario.n_steps, unit="step", desc=scenario.name, leave=False)
        done = [0]

        def progress(n: int) -> None:
            bar.update(n - done[0])
            done[0] = n

    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    _SIGNALLED.clear()
    try:
        result = simulate(scenario, sinks=sinks, progress=progress)
    finally:
        signal.signal(signal.SIGTERM, previous)
        if bar is not None:
            bar.close()
    if not args.quiet:
        print(format_summary(result, [_size(p) for p in paths if p.exists()]))
    if result.status == "interrupted":
        return EXIT_SIGTERM if _SIGNALLED else EXIT_SIGINT
    return EXIT_OK if result.success else EXIT_RUN_FAILED


def cmd_baseline(args: argparse.Namespace) -> int:
    """Run the reference scenario, find the matched constant gain, write and run it."""
    from .baseline import format_comparison, match_baseline, write_matched
    from .engines import simulate
    from .recording.mcap import McapSink
    from .recording.rerun import RerunSink
    from .scenario import load_scenario
    from .summary import format_summary

    base = Path(args.scenario)
    ref = load_scenario(base)  # bad input is reported before any run
    out = Path(args.out) if args.out else Path(ref.output.dir)
    say = (lambda line: None) if args.quiet else (lambda line: print(line, file=sys.stderr))
    b = match_baseline(base, args.match, engine=args.engine, log=say)
    target = Path(args.write) if args.write else out / f"{ref.name}_matched_{args.match}.yaml"
    matched = write_matched(b, base, target)
    sinks, paths = [], []
    if not args.no_mcap:
        paths.append(out / f"{matched.name}.mcap")
        sinks.append(McapSink(paths[-1]))
    if not args.no_rrd:
        paths.append(out / f"{matched.name}.rrd")
        sinks.append(RerunSink(paths[-1]))
    result = simulate(matched.with_engine(args.engine) if args.engine else matched, sinks=sinks)
    if not args.quiet:
        print(format_summary(result, [_size(p) for p in paths if p.exists()] + [str(target)]))
        print()
        print(f"{ref.name} against its constant-gain baseline matched by {args.match} "
              f"(kappa = {', '.join(f'{v:.4f}' for v in b.kappa)}; {b.evaluations} runs to find it):")
        print(format_comparison(b))
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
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
    r.add_argument("-q", "--quiet", action="store_true", help="no progress bar, no summary")
    r.set_defaults(func=cmd_run)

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

    from .studies import add_parser as add_study_parser

    add_study_parser(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except PpcError as exc:
        print(f"ppc-mujoco: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
