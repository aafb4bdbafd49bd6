# SPDX-License-Identifier: Apache-2.0
"""``lbcs bag``: look at and repair MCAP bags, without ROS.

    lbcs bag info BAG              what ``ros2 bag info`` shows
    lbcs bag recover SRC [-o DST]  rebuild an indexed bag from a file cut short
    lbcs bag export BAG -o RUN.csv the run as the CSV of ``lbcs simulate``
    lbcs bag check-controller BAG  the recorded commands against this code's controller

Every subcommand prints ``lbcs bag: <one line>`` on stderr and returns 2 on a BagError.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

from lbcs_ros.bag import BagError, read_info, recover
from lbcs_ros.bag.export import bag_to_run, check_controller
from lbcs_ros.bag.reader import resolve_bag
from lbcs_ros.bag.writer import COMPRESSIONS
from lbcs_ros.core import ScenarioError
from lbcs_ros.io.files import parse_yaml
from lbcs_ros.io.outputs import input_named, write_text_atomically
from lbcs_ros.scenario import Scenario, load_scenario

Command = Callable[[argparse.Namespace], int]


def _guarded(command: Command) -> Command:
    """Turn a BagError into one stderr line and exit code 2."""

    def run(args: argparse.Namespace) -> int:
        try:
            return command(args)
        except BagError as exc:
            print(f"lbcs bag: {exc}", file=sys.stderr)
            return 2

    run.__name__ = command.__name__
    run.__doc__ = command.__doc__
    return run


def cmd_info(args: argparse.Namespace) -> int:
    """Print the bag's files, size, duration, message counts and topics."""
    info = read_info(args.bag, tolerant=args.tolerant)
    print(info.format())
    return 0


def cmd_recover(args: argparse.Namespace) -> int:
    """Write what is readable of SRC to a new bag and say how much was kept (1: none)."""
    report = recover(args.src, args.output, compression=args.compression)
    print(report.summary())
    for topic, count in sorted(report.kept.items()):
        print(f"  {topic}: {count}")
    return 0 if report.messages_kept or not report.problems else 1


def _scenario(path: Path | None, overrides: dict[str, object]) -> Scenario | None:
    if path is None:
        return None
    try:
        return load_scenario(path, overrides)
    except ScenarioError as exc:
        raise BagError(str(path), str(exc)) from None


def _overrides(items: list[str]) -> dict[str, object]:
    out: dict[str, object] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise BagError("--set", f"expected KEY=VALUE, got {item!r}")
        out[key] = parse_yaml(value, f"--set {key}", BagError)  # bounded, as files are
    return out


def cmd_export(args: argparse.Namespace) -> int:
    """Write the recorded run as the CSV `lbcs simulate --out` writes."""
    bag, meta, files = resolve_bag(args.bag)
    inputs = [bag, *files, *([meta] if meta is not None else []),
              *([args.scenario] if args.scenario is not None else [])]
    taken = input_named(args.out, inputs)
    if taken is not None:
        raise BagError(f"-o {args.out}", f"is {taken}, an input of the export; name another "
                       "file")
    run = bag_to_run(args.bag, _scenario(args.scenario, {}), tolerant=args.tolerant)
    try:
        write_text_atomically(args.out, run.to_csv)
    except OSError as exc:
        raise BagError(str(args.out), exc.strerror or str(exc)) from None
    print(f"{args.out}: {len(run)} steps, {run.status}")
    return 0


def cmd_check_controller(args: argparse.Namespace) -> int:
    """Replay the recorded inputs through the controller; 1 above the tolerance."""
    overrides = _overrides(args.set)
    check = check_controller(args.bag, _scenario(args.scenario, overrides), overrides,
                             args.tolerance)
    verdict = "PASS" if check.passed else "FAIL"
    where = f" at step {check.worst_step}" if check.worst_step >= 0 else " (all equal)"
    print(f"{verdict}: {check.steps} commands compared, largest difference "
          f"{check.worst_difference:.3g}{where} (tolerance {check.tolerance:g})")
    return 0 if check.passed else 1


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``bag`` and its subcommands to the ``lbcs`` parser's `subparsers`."""
    parser = subparsers.add_parser(
        "bag", help="inspect and repair MCAP bags", description="Inspect and repair MCAP bags."
    )
    sub = parser.add_subparsers(dest="bag_command", required=True, metavar="SUBCOMMAND")

    info = sub.add_parser("info", help="summarize a bag (like `ros2 bag info`)")
    info.add_argument("bag", help="bag folder or .mcap file")
    info.add_argument(
        "--tolerant",
        action="store_true",
        help="summarize the readable part of a damaged bag instead of failing",
    )
    info.set_defaults(func=_guarded(cmd_info))

    rec = sub.add_parser("recover", help="rebuild an indexed bag from a file cut short")
    rec.add_argument("src", help="bag folder or .mcap file to recover")
    rec.add_argument(
        "-o", "--output", default=None, help="new bag folder or .mcap (default: SRC_recovered)"
    )
    rec.add_argument("--compression", choices=sorted(COMPRESSIONS), default="zstd")
    rec.set_defaults(func=_guarded(cmd_recover))

    exp = sub.add_parser("export", help="write the run as the CSV of `lbcs simulate`")
    exp.add_argument("bag", help="bag folder or .mcap file")
    exp.add_argument("-o", "--out", type=Path, required=True, help="CSV to write")
    exp.add_argument("--scenario", type=Path,
                     help="scenario file (default: the one recorded on /lbcs/scenario)")
    exp.add_argument("--tolerant", action="store_true",
                     help="export the readable part of a damaged bag")
    exp.set_defaults(func=_guarded(cmd_export))

    chk = sub.add_parser("check-controller",
                         help="replay recorded odom and action landmarks through this code's "
                         "controller and compare with the recorded cmd_vel")
    chk.add_argument("bag", help="bag folder or .mcap file (a lockstep recording)")
    chk.add_argument("--scenario", type=Path,
                     help="scenario file (default: the one recorded on /lbcs/scenario)")
    chk.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="change a scenario value first, e.g. --set gains.lambda=0.06")
    chk.add_argument("--tolerance", type=float, default=1e-9,
                     help="largest difference allowed (default 1e-9)")
    chk.set_defaults(func=_guarded(cmd_check_controller))
