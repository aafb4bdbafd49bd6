# SPDX-License-Identifier: Apache-2.0
"""`lbcs sweep`: run a sweep spec (random worlds x gain sets) and print the summary table.

Also runnable on its own: ``python -m lbcs_ros.cli.sweep SPEC.yaml ...``.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from types import FrameType

from lbcs_ros.cli.args import OneLineParser
from lbcs_ros.io.limits import MAX_RUNS_PER_SWEEP
from lbcs_ros.io.outputs import input_named
from lbcs_ros.sweep import (
    SweepError,
    SweepSpec,
    format_table,
    load_spec,
    plan_sweep,
    run_sweep,
    spec_record_path,
    summary_path,
)

EPILOG = """\
Rows are appended as chunks finish; Ctrl-C or SIGTERM keeps every finished run, and the
same command resumes. The spec's hash is kept in OUT.spec.json: a changed spec refuses to
resume unless --restart. Exit 0 when done, 2 for bad input, 130 when interrupted."""


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("sweep", help="random worlds x gain sets, in parallel",
                              description="Run every (world, gain set) of a sweep spec "
                              "(see config/sweeps/README.md), write one row per run and a "
                              "summary per gain set.", epilog=EPILOG,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    add_arguments(p)
    p.set_defaults(func=run)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", type=Path, help="sweep spec YAML (see config/sweeps/)")
    p.add_argument("--out", type=Path, help="results file, .csv or .parquet "
                   "(default: NAME.csv, NAME the spec's name)")
    p.add_argument("--workers", type=_positive, metavar="N",
                   help="local worker processes (default: all cores; 1 runs in this process)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on this Dask scheduler (tcp://host:port) instead of locally")
    p.add_argument("--chunk", type=_positive, metavar="K",
                   help="runs per chunk (default: about 8 chunks per worker, at most 16)")
    p.add_argument("--limit-worlds", type=_positive, metavar="N",
                   help="only the first N worlds (resume later without it for the rest)")
    p.add_argument("--restart", action="store_true",
                   help="discard existing results for OUT and start over")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.add_argument("--dry-run", action="store_true",
                   help="check the spec and OUT (can it be resumed?) and say what would run; "
                   "run and write nothing")
    p.add_argument("--max-runs", type=_positive, metavar="N", default=MAX_RUNS_PER_SWEEP,
                   help="refuse a spec of more than N runs (worlds x gain sets) up front; "
                   f"the runner holds every run's task in memory, 3-4 kB each (default "
                   f"{MAX_RUNS_PER_SWEEP:,})")


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        try:  # 1e15: a whole number in exponent form
            number = float(text)
        except ValueError:
            number = math.nan
        if not (number.is_integer() and abs(number) < 2.0**63):
            raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
        value = int(number)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


@contextmanager
def interrupt_once() -> Iterator[None]:
    """Ctrl-C or SIGTERM stops the sweep once: finished chunks are kept.

    The first SIGINT or SIGTERM raises KeyboardInterrupt; later ones are ignored, so a
    second Ctrl-C cannot cut the runner's cleanup (a traceback from a lock half released
    in concurrent.futures, or from the pool's exit hook) or the "interrupted" line. Once
    a signal came, they stay ignored until the process exits: the pool's exit hook still
    runs after this block.
    """
    signals = (signal.SIGINT, signal.SIGTERM)
    seen = False

    def handler(signum: int, frame: FrameType | None) -> None:
        nonlocal seen
        if not seen:
            seen = True
            raise KeyboardInterrupt

    try:
        previous = {s: signal.signal(s, handler) for s in signals}
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        for s in signals:
            signal.signal(s, signal.SIG_IGN if seen else previous[s])


def run(args: argparse.Namespace) -> int:
    try:
        spec = load_spec(args.spec, max_runs=args.max_runs)
    except SweepError as exc:
        print(f"lbcs sweep: {exc}", file=sys.stderr)
        return 2
    out = args.out if args.out is not None else Path(f"{spec.name}.csv")
    inputs = [args.spec, spec.base_path]
    for written in (out, spec_record_path(out), summary_path(out)):
        taken = input_named(written, inputs)
        if taken is not None:  # --restart would delete it
            print(f"lbcs sweep: --out {out}: {written} is {taken}, an input of the sweep; "
                  "name another file", file=sys.stderr)
            return 2
    if args.scheduler is not None and args.workers is not None:
        print("lbcs sweep: --workers is ignored with --scheduler (the cluster's threads "
              "run the chunks)", file=sys.stderr)
    if args.dry_run:
        return _dry_run(args, spec, out)
    try:
        with interrupt_once():
            result = run_sweep(spec, out, workers=args.workers, scheduler=args.scheduler,
                               chunk=args.chunk, limit_worlds=args.limit_worlds,
                               restart=args.restart, progress=not args.no_progress)
    except (SweepError, OSError) as exc:
        return _refused(args, out, exc)
    if result.ran:
        print(f"lbcs sweep: ran {result.ran} runs in {result.elapsed:.1f} s "
              f"({result.rate:.2f} runs/s on {result.workers} workers)", file=sys.stderr)
    if result.interrupted:
        print(f"lbcs sweep: interrupted: {result.done_before + result.ran} of {result.total} "
              f"runs are in {result.out}; run the same command again to resume",
              file=sys.stderr)
        return 130
    print(f"{spec.name}: {result.total} runs, results in {result.out}")
    print(format_table(result.summary))
    print(f"summary in {summary_path(result.out)}")
    return 0


def _dry_run(args: argparse.Namespace, spec: SweepSpec, out: Path) -> int:
    try:
        path, total, done = plan_sweep(spec, out, limit_worlds=args.limit_worlds,
                                       restart=args.restart)
    except (SweepError, OSError) as exc:
        return _refused(args, out, exc)
    print(f"{spec.name}: {total} runs ({spec.n_worlds(args.limit_worlds)} worlds x "
          f"{len(spec.gain_sets)} gain sets), {done} already in {path}, {total - done} to "
          "run (dry run: nothing ran)")
    return 0


def _refused(args: argparse.Namespace, out: Path, exc: SweepError | OSError) -> int:
    """Exit 2 with one line: a spec or results problem, or a file that cannot be written."""
    if isinstance(exc, SweepError):
        print(f"lbcs sweep: {args.spec}: {exc}", file=sys.stderr)
    else:
        print(f"lbcs sweep: {exc.filename or out}: {exc.strerror or exc}", file=sys.stderr)
    return 2


def main(argv: Sequence[str] | None = None) -> int:
    parser = OneLineParser(prog="lbcs sweep", description=__doc__, epilog=EPILOG,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
    add_arguments(parser)
    try:
        return run(parser.parse_args(argv))
    except KeyboardInterrupt:  # before or after the runner's own handling
        print("lbcs sweep: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
