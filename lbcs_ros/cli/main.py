# SPDX-License-Identifier: Apache-2.0
"""The `lbcs` command line: offline simulation, bags, plots and sweeps."""

from __future__ import annotations

import argparse
import functools
import os
import sys
from collections.abc import Sequence

from lbcs_ros.cli import bag, demo, plot, simulate, sweep


@functools.cache  # built once: parse_args leaves it as it was (in-process callers, the fuzz)
def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="lbcs", description="Lyapunov-based switched "
                                     "landmark navigation (lbcs_ros), without ROS.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    simulate.register(sub)
    demo.register(sub)
    plot.register(sub)
    bag.register(sub)
    sweep.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        print("lbcs: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (`lbcs ... | head`): stop quietly, as Unix tools do.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
