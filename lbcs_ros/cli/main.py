# SPDX-License-Identifier: Apache-2.0
"""The `lbcs` command line: offline simulation, bags, plots and sweeps."""

from __future__ import annotations

import argparse
import functools
import os
import sys
from collections.abc import Sequence

from lbcs_ros.cli import bag, demo, plot, simulate, sweep, warm
from lbcs_ros.cli.args import OneLineParser


@functools.cache  # built once: parse_args leaves it as it was (in-process callers, the fuzz)
def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="lbcs", description="Lyapunov-based switched "
                           "landmark navigation (lbcs_ros), without ROS.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    simulate.register(sub)
    demo.register(sub)
    plot.register(sub)
    bag.register(sub)
    sweep.register(sub)
    warm.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    # A name the terminal's encoding cannot show (PYTHONIOENCODING=ascii) is escaped.
    for stream in (sys.stdout, sys.stderr):
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure is not None:
            reconfigure(errors="backslashreplace")
    args = build_parser().parse_args(argv)
    try:
        status = int(args.func(args))
        sys.stdout.flush()  # here, not at exit: a full disk is reported below
        return status
    except KeyboardInterrupt:
        print("lbcs: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (`lbcs ... | head`): stop quietly, as Unix tools do.
        _drop_stdout()
        return 141
    except OSError as exc:
        if exc.filename is not None or not _is_stdout_error():
            raise
        # `lbcs ... > /dev/full`: one line, and no second failure when Python exits.
        _drop_stdout()
        print(f"lbcs: cannot write the standard output: {exc.strerror or exc}",
              file=sys.stderr)
        return 2


def _drop_stdout() -> None:
    """Point stdout at /dev/null, so that the flush at exit cannot fail again."""
    os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())


def _is_stdout_error() -> bool:
    """Whether standard output cannot be written (checked with an empty flush)."""
    try:
        sys.stdout.flush()
    except OSError:
        return True
    return False


if __name__ == "__main__":
    sys.exit(main())
