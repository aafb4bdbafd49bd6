"""``lbcs bag``: look at and repair MCAP bags, without ROS.

    lbcs bag info BAG              what ``ros2 bag info`` shows
    lbcs bag recover SRC [-o DST]  rebuild an indexed bag from a file cut short

Every subcommand prints ``lbcs bag: <one line>`` on stderr and returns 2 on a BagError.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

from lbcs_ros.bag import BagError, read_info, recover
from lbcs_ros.bag.writer import COMPRESSIONS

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

    # More subcommands (`export`, `check-controller`) register on `sub` here, each with
    # set_defaults(func=_guarded(<callable(args) -> int>)).
