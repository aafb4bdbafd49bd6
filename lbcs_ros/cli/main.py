# SPDX-License-Identifier: Apache-2.0
"""The `lbcs` command line: offline simulation, bags, plots and sweeps."""

from __future__ import annotations

import argparse
import functools
import os
import sys
from collections.abc import Sequence
from typing import Any, TextIO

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


class StdoutError(OSError):
    """Standard output cannot be written (``lbcs ... > /dev/full``)."""


class _Stdout:
    """sys.stdout, with a failed write told apart from the command's own file errors."""

    def __init__(self, stream: TextIO) -> None:
        self._stream = stream

    def write(self, text: str) -> int:
        try:
            return self._stream.write(text)
        except BrokenPipeError:
            raise
        except OSError as exc:
            raise StdoutError(exc.errno, exc.strerror) from None

    def flush(self) -> None:
        try:
            self._stream.flush()
        except BrokenPipeError:
            raise
        except OSError as exc:
            raise StdoutError(exc.errno, exc.strerror) from None

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


def main(argv: Sequence[str] | None = None) -> int:
    # A name the terminal's encoding cannot show (PYTHONIOENCODING=ascii) is escaped.
    for stream in (sys.stdout, sys.stderr):
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure is not None:
            reconfigure(errors="backslashreplace")
    args = build_parser().parse_args(argv)
    stdout = sys.stdout
    sys.stdout = _Stdout(stdout)  # type: ignore[assignment]
    try:
        status = int(args.func(args))
        sys.stdout.flush()  # here, not at exit: a full disk is reported below
        return status
    except KeyboardInterrupt:
        print("lbcs: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (`lbcs ... | head`): stop quietly, as Unix tools do.
        _drop_stdout(stdout)
        return 141
    except StdoutError as exc:
        # `lbcs ... > /dev/full`: one line, and no second failure when Python exits.
        _drop_stdout(stdout)
        print(f"lbcs: cannot write the standard output: {exc.strerror or exc}",
              file=sys.stderr)
        return 2
    finally:
        sys.stdout = stdout


def _drop_stdout(stdout: TextIO) -> None:
    """Point stdout at /dev/null and drop what is buffered, so that the flush at exit
    cannot fail again."""
    os.dup2(os.open(os.devnull, os.O_WRONLY), stdout.fileno())


if __name__ == "__main__":
    sys.exit(main())
