# SPDX-License-Identifier: Apache-2.0
"""``lbcs plot``: draw a run (CSV, bag folder or ``.mcap``) as the paper's figures.

    lbcs plot RUN --out FIGURE [--panel NAME ...|all] [--at 10,40,80] [--title T]
              [--size WxH] [--dpi N] [--zoom X0,X1,Y0,Y1]

Panels: trajectory (Figs. 3a, 4a, 9a, 10a), detection (Figs. 6, 11), lyapunov (Figs. 3b,
4b), velocity (Figs. 9b-c, 10b-c). Exit 0 when written, 2 with one line
``lbcs plot: <message>`` on stderr for bad input. matplotlib is imported only when a
plot is drawn, so the rest of ``lbcs`` works without it.
"""

from __future__ import annotations

import argparse
import math
import sys
import warnings
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from lbcs_ros.core.record import Run

PANEL_NAMES = ("trajectory", "detection", "lyapunov", "velocity", "all")


class _BadArgument(ValueError):
    """An option value we parse ourselves (argparse's own errors print usage too)."""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``plot`` to the ``lbcs`` parser's `subparsers`."""
    p = subparsers.add_parser(
        "plot", help="plot a run: trajectory, detection, Lyapunov function, velocity",
        description="Draw a run (a CSV from `lbcs simulate --out`, a bag folder or an .mcap "
        "file) as the paper's figures: trajectory (Figs. 3a, 4a, 9a, 10a), detection "
        "snapshots (Figs. 6, 11), the Lyapunov function (Figs. 3b, 4b) and velocity and "
        "heading (Figs. 9b-c, 10b-c). Exit 0 when written, 2 for bad input.")
    p.add_argument("run", type=Path, help="run CSV, bag folder or .mcap file")
    p.add_argument("--out", "-o", type=Path, required=True,
                   help="figure to write: .png or .svg")
    p.add_argument("--panel", action="extend", nargs="+", metavar="NAME",
                   help=f"panels to draw ({', '.join(PANEL_NAMES)}); default: those that fit "
                   "the run")
    p.add_argument("--at", metavar="T1,T2,...",
                   help="times in seconds of the detection snapshots (default: 4, evenly "
                   "spaced along the path)")
    p.add_argument("--title", help="figure title (default: scenario, model, rule, outcome)")
    p.add_argument("--size", metavar="WxH", help="figure size in inches, e.g. 14x10")
    p.add_argument("--dpi", metavar="N", help="pixels per inch of a PNG (default 100)")
    p.add_argument("--zoom", metavar="X0,X1,Y0,Y1",
                   help="show only this box (metres) in the trajectory and detection panels")
    p.set_defaults(func=run)


def parse_times(text: str) -> list[float]:
    """``10,40,80`` -> [10.0, 40.0, 80.0]."""
    out = []
    for part in text.split(","):
        try:
            value = float(part)
        except ValueError:
            raise _BadArgument(f"--at: {part.strip()!r} is not a time in seconds "
                               "(give e.g. 10,40,80)") from None
        if not math.isfinite(value):
            raise _BadArgument(f"--at: {part.strip()!r} is not finite")
        out.append(value)
    return out


def parse_size(text: str) -> tuple[float, float]:
    """``14x10`` -> (14.0, 10.0) inches."""
    parts = text.lower().split("x")
    try:
        w, h = (float(v) for v in parts)
    except ValueError:
        raise _BadArgument(f"--size: {text!r} is not WxH in inches (give e.g. 14x10)") from None
    if not (0 < w <= 100 and 0 < h <= 100):
        raise _BadArgument(f"--size: {text!r}: each side must be in (0, 100] inches")
    return w, h


def parse_zoom(text: str) -> list[float]:
    """``15,27,13,27`` -> [15.0, 27.0, 13.0, 27.0] (checked further by the plot)."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 4:
        raise _BadArgument(f"--zoom: {text!r} is not X0,X1,Y0,Y1 in metres")
    return values


def parse_dpi(text: str) -> int:
    try:
        dpi = int(text)
    except ValueError:
        raise _BadArgument(f"--dpi: {text!r} is not a whole number") from None
    if not 10 <= dpi <= 1000:
        raise _BadArgument(f"--dpi: must be in 10..1000, got {dpi}")
    return dpi


def run(args: argparse.Namespace) -> int:
    """Draw the run; 0 when written, 2 (one stderr line) for bad input."""
    try:
        at = parse_times(args.at) if args.at is not None else None
        size = parse_size(args.size) if args.size is not None else None
        dpi = parse_dpi(args.dpi) if args.dpi is not None else None
        zoom = parse_zoom(args.zoom) if args.zoom is not None else None
    except _BadArgument as exc:
        return _fail(str(exc))
    try:
        from lbcs_ros.viz import PlotError, load_run, plot_run
        from lbcs_ros.viz.plot import DPI
    except ImportError as exc:
        return _fail(f"plotting needs matplotlib ({exc})")
    # The figure is the output: matplotlib's layout warnings ("axes sizes collapsed") and
    # numpy's are nothing a user can act on, and bad input gets one line, not three.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            result = load_run(args.run)
        except PlotError as exc:
            return _fail(str(exc))
        try:
            out = plot_run(result, args.out, panels=args.panel, at=at, title=args.title,
                           size=size, dpi=dpi or DPI, zoom=zoom)
        except PlotError as exc:
            # "run world: target: ..." is about the input file: say which.
            message = str(exc)
            return _fail(f"{args.run}: {message}" if message.startswith("run ") else message)
    print(f"wrote {out}")
    return 0


def plot_after_simulate(run: Run, out: Path) -> None:
    """The default figure of a fresh run, for ``lbcs simulate --plot FIGURE``.

    Raises `lbcs_ros.viz.PlotError` (a ValueError, one line) for a bad `out` (unknown
    extension, unwritable), and ImportError if matplotlib is missing.
    """
    from lbcs_ros.viz import plot_run

    plot_run(run, Path(out))


def _fail(message: str) -> int:
    print(f"lbcs plot: {' '.join(message.split())}", file=sys.stderr)
    return 2
