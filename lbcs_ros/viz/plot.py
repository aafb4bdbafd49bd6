# SPDX-License-Identifier: Apache-2.0
"""`plot_run`: a run's figure, in the layout of the paper's Figs. 3-4, 6, 9-11.

Spatial panels (trajectory, detection) are stacked in a left column drawn to scale; the
time panels (Lyapunov function, velocity) share one time axis in a right column. The
figure is built with matplotlib's object API (no pyplot, no global state), so it works
without a display and from threads.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure, SubFigure
from matplotlib.lines import Line2D

from lbcs_ros.core.record import COLUMNS, Run
from lbcs_ros.viz import panels as P
from lbcs_ros.viz.errors import PlotError
from lbcs_ros.viz.world import world_of

PANELS: tuple[str, ...] = ("trajectory", "detection", "lyapunov", "velocity")
ALL = "all"
FORMATS: tuple[str, ...] = (".png", ".svg")
SPATIAL = ("trajectory", "detection")
DPI = 100

# Inches: a spatial panel with its legend below; one time axes (the Lyapunov panel is
# 1.4 of them); the time column; the title.
_SPATIAL_W, _SPATIAL_H = 6.6, 7.1
_TIME_W, _TIME_H = 7.8, 2.2
_LYAP = 1.4
_TITLE_H = 0.5


def default_panels(run: Run) -> tuple[str, ...]:
    """The panels that fit the run: trajectory, Lyapunov function and velocity, and the
    detection snapshots under the detection rule (Figs. 6, 11)."""
    rule = run.world.get("rule") if isinstance(run.world, dict) else None
    if rule == "detection":
        return PANELS
    return ("trajectory", "lyapunov", "velocity")


def resolve_panels(run: Run, panels: Sequence[str] | None) -> tuple[str, ...]:
    """Check panel names; `all` (or None) becomes the run's default set. Canonical order."""
    if panels is None:
        return default_panels(run)
    if isinstance(panels, str):
        panels = [panels]
    wanted: set[str] = set()
    for name in panels:
        if name == ALL:
            wanted.update(default_panels(run))
        elif name in PANELS:
            wanted.add(name)
        else:
            raise PlotError(f"unknown panel {name!r} (choose from {', '.join(PANELS)}, {ALL})")
    if not wanted:
        raise PlotError(f"no panel given (choose from {', '.join(PANELS)}, {ALL})")
    return tuple(p for p in PANELS if p in wanted)


def check_run(run: Run) -> None:
    """A run the panels can draw: every column, equal lengths, at least one row."""
    if not isinstance(run, Run):
        raise PlotError(f"not a run: {type(run).__name__}")
    missing = [c for c in COLUMNS if c not in run.columns]
    if missing:
        raise PlotError(f"run lacks the column(s) {', '.join(missing)}")
    lengths = {len(np.asarray(run.columns[c])) for c in COLUMNS}
    if len(lengths) != 1:
        raise PlotError("run columns differ in length")
    if len(run) == 0:
        raise PlotError("run has no rows: nothing to plot")
    for c in ("t", "x", "y"):
        if not np.all(np.isfinite(np.asarray(run[c], dtype=float))):
            raise PlotError(f"run column {c} holds non-finite values")


def _default_title(run: Run) -> str:
    w = run.world if isinstance(run.world, dict) else {}
    name = w.get("name") or "run"
    model = {"car": "car-like vehicle", "point_mass": "point mass"}.get(
        str(w.get("model", "")), str(w.get("model", "")) or "robot")
    rule = f", {w['rule']} rule" if w.get("rule") else ""
    mode = f", {run.mode} mode" if run.mode else ""
    return (f"{name}: {model}{rule}{mode}, dt {run.dt:g} s; {run.status}, run ends at "
            f"t = {float(run['t'][-1]):g} s")


def _arrangement(n_space: int, n_time: int) -> str:
    """``columns``: spatial panels stacked left of the stacked time axes (Figs. 9-10);
    ``rows``: two spatial panels side by side above the time panels side by side (a
    point mass under the detection rule, whose two time axes would be stretched tall)."""
    if n_space and n_time:
        return "rows" if n_space == 2 and n_time <= 2 else "columns"
    return "spatial" if n_space else "time"


def _time_height(run: Run, panels: Sequence[str]) -> float:
    n_time = _time_axes_count(run, panels)
    return _TIME_H * (n_time + (_LYAP - 1.0) * ("lyapunov" in panels))


def figure_size(run: Run, panels: Sequence[str]) -> tuple[float, float]:
    """Default size in inches for these panels."""
    n_space = sum(p in SPATIAL for p in panels)
    how = _arrangement(n_space, _time_axes_count(run, panels))
    if how == "columns":
        return (_SPATIAL_W + _TIME_W,
                max(_SPATIAL_H * n_space, _time_height(run, panels)) + _TITLE_H)
    if how == "rows":
        return _SPATIAL_W * n_space, _SPATIAL_H + 1.6 * _TIME_H + _TITLE_H
    if how == "spatial":
        return _SPATIAL_W * n_space, _SPATIAL_H + _TITLE_H
    return _TIME_W + 1.5, _time_height(run, panels) + _TITLE_H


def _time_axes_count(run: Run, panels: Sequence[str]) -> int:
    car = world_of(run).model == "car"
    return ("lyapunov" in panels) + ("velocity" in panels) * (4 if car else 1)


def render(run: Run, panels: Sequence[str] | None = None, at: Sequence[float] | None = None,
           title: str | None = None, size: tuple[float, float] | None = None,
           dpi: int = DPI, zoom: Sequence[float] | None = None) -> Figure:
    """The figure of `run` (see `plot_run`), not yet saved; for tests and notebooks."""
    check_run(run)
    box = check_zoom(zoom)
    chosen = resolve_panels(run, panels)
    if at is not None and "detection" not in chosen:
        raise PlotError("at: snapshot times are for the detection panel (detection rule)")
    if "detection" in chosen:
        P.require_detection(world_of(run))
    width, height = size if size is not None else figure_size(run, chosen)
    if not (math.isfinite(width) and math.isfinite(height) and width > 0 and height > 0):
        raise PlotError(f"size: must be positive inches, got {width:g} x {height:g}")
    if not (isinstance(dpi, int) and 10 <= dpi <= 1000):
        raise PlotError(f"dpi: must be a whole number in 10..1000, got {dpi!r}")
    fig = Figure(figsize=(width, height), dpi=dpi, layout="constrained")
    fig.suptitle(title if title is not None else _default_title(run), fontsize=12)
    spatial = [p for p in chosen if p in SPATIAL]
    timed = [p for p in chosen if p not in SPATIAL]
    how = _arrangement(len(spatial), _time_axes_count(run, chosen))
    if how == "columns":
        share = _SPATIAL_W / (_SPATIAL_W + _TIME_W)
        left, right = fig.subfigures(1, 2, width_ratios=[share, 1.0 - share], wspace=0.02)
        _draw_spatial(left, run, spatial, at, (share * width, height), True, dpi, box)
        _draw_time(right, run, timed, ((1.0 - share) * width, height), stacked=True, dpi=dpi)
    elif how == "rows":
        share = _SPATIAL_H / (_SPATIAL_H + 1.6 * _TIME_H)
        top, bottom = fig.subfigures(2, 1, height_ratios=[share, 1.0 - share], hspace=0.02)
        _draw_spatial(top, run, spatial, at, (width, share * height), False, dpi, box)
        _draw_time(bottom, run, timed, (width, (1.0 - share) * height), stacked=False,
                   dpi=dpi)
    elif how == "spatial":
        _draw_spatial(fig, run, spatial, at, (width, height), False, dpi, box)
    else:
        _draw_time(fig, run, timed, (width, height), stacked=True, dpi=dpi)
    return fig


def _draw_spatial(parent: Figure | SubFigure, run: Run, names: Sequence[str],
                  at: Sequence[float] | None, size: tuple[float, float], stacked: bool,
                  dpi: int, zoom: tuple[float, float, float, float] | None) -> None:
    rows, cols = (len(names), 1) if stacked else (1, len(names))
    axes = parent.subplots(rows, cols, squeeze=False).ravel()
    # An equal-aspect axes is at most its cell's smaller side, less labels and legend.
    px = int(0.8 * min(size[0] / cols, size[1] / rows) * dpi)
    canvas = P.Canvas.of(run, px, px, zoom)
    for ax, name in zip(axes, names, strict=True):
        if name == "trajectory":
            P.trajectory(ax, canvas)
        else:
            P.detection(ax, canvas, at)


def _draw_time(parent: Figure | SubFigure, run: Run, names: Sequence[str],
               size: tuple[float, float], stacked: bool, dpi: int) -> None:
    """Stacked: one column, shared time axis (Figs. 9b-c); else the panels side by side."""
    n_vel = _time_axes_count(run, ["velocity"])
    groups = [1 if name == "lyapunov" else n_vel for name in names]
    if stacked:
        ratios = [r for name in names
                  for r in ([_LYAP] if name == "lyapunov" else [1.0] * n_vel)]
        column = list(parent.subplots(sum(groups), 1, sharex=True, height_ratios=ratios,
                                      squeeze=False).ravel())
        cells = [column[sum(groups[:i]):sum(groups[:i + 1])] for i in range(len(names))]
        # The legends sit right of the axes: about 70% of the column is plot.
        px_w = int(0.7 * size[0] * dpi)
    else:
        grid = parent.subplots(max(groups), len(names), squeeze=False, sharex=True)
        cells = [list(grid[:g, i]) for i, g in enumerate(groups)]
        for i, g in enumerate(groups):
            for ax in grid[g:, i]:
                ax.remove()
        px_w = int(0.7 * size[0] / len(names) * dpi)
    canvas = P.Canvas.of(run, px_w, int(size[1] * dpi / max(sum(groups), 1)))
    t = np.asarray(run["t"], dtype=float)
    for name, axes in zip(names, cells, strict=True):
        if name == "lyapunov":
            P.lyapunov(axes[0], canvas)
        else:
            P.velocity(axes, canvas)
        if not stacked or axes is cells[-1]:  # stacked axes share the bottom one's label
            axes[-1].set_xlabel("t [s]")
        if t[-1] > t[0]:  # a 1% margin keeps a spike at t0 off the spine
            pad = 0.01 * (t[-1] - t[0])
            axes[-1].set_xlim(t[0] - pad, t[-1] + pad)


def check_zoom(zoom: Sequence[float] | None) -> tuple[float, float, float, float] | None:
    """A zoom box (xmin, xmax, ymin, ymax) in metres for the spatial panels."""
    if zoom is None:
        return None
    try:
        values = [float(v) for v in zoom]
    except (TypeError, ValueError):
        raise PlotError(f"zoom: must be four numbers xmin, xmax, ymin, ymax, got {zoom!r}") \
            from None
    if len(values) != 4 or not all(math.isfinite(v) for v in values) or not (
            values[0] < values[1] and values[2] < values[3]):
        raise PlotError(f"zoom: must be xmin, xmax, ymin, ymax with min < max, got {values}")
    return values[0], values[1], values[2], values[3]


def _check_out(out: Path) -> str:
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        got = f"'{out.suffix}'" if out.suffix else "no extension"
        raise PlotError(f"{out}: unknown figure format {got} (use {' or '.join(FORMATS)})")
    if out.is_dir():
        raise PlotError(f"{out}: is a folder")
    if not out.parent.is_dir():
        raise PlotError(f"{out}: cannot write: no folder {out.parent}")
    return suffix[1:]


def save(fig: Figure, out: Path) -> Path:
    """Write `fig` as PNG or SVG (by extension); PlotError if the path is unwritable."""
    out = Path(out)
    fmt = _check_out(out)
    try:
        fig.savefig(out, format=fmt, dpi=fig.dpi)
    except OSError as exc:
        raise PlotError(f"{out}: cannot write: {exc.strerror or exc}") from None
    return out


def plot_run(run: Run, out: Path, panels: Sequence[str] | None = None,
             at: Sequence[float] | None = None, title: str | None = None,
             size: tuple[float, float] | None = None, dpi: int = DPI,
             zoom: Sequence[float] | None = None) -> Path:
    """Draw `run` and write it to `out` (``.png`` or ``.svg``); return `out`.

    `panels` are names from `PANELS` or ``all`` (default: `default_panels(run)`):
    ``trajectory`` (Figs. 3a, 4a, 9a, 10a), ``detection`` (Figs. 6, 11; detection rule
    only; snapshots at the times `at`, default 4 evenly spaced along the path),
    ``lyapunov`` (Figs. 3b, 4b) and ``velocity`` (Figs. 9b-c, 10b-c). `size` is in
    inches (default: fitted to the panels); a PNG is `size` x `dpi` pixels. `zoom`
    (xmin, xmax, ymin, ymax, metres) narrows the trajectory and detection panels.
    Raises PlotError (one line) for an unknown panel, a bad extension, an unwritable
    path, an empty run or one whose values matplotlib cannot lay out.
    """
    out = Path(out)
    _check_out(out)  # before the work of drawing
    try:
        return save(render(run, panels, at, title, size, dpi, zoom), out)
    except PlotError:
        raise
    except (ArithmeticError, ValueError) as exc:
        # Finite values near the float range (1e300 in a recorded run) overflow in
        # matplotlib's limits, ticks and transforms: bad input, not a crash.
        raise PlotError(f"run cannot be drawn: {type(exc).__name__}: {exc} (a value too "
                        "large to draw?)") from None


def points_drawn(fig: Figure) -> tuple[int, int]:
    """(total, most in one line) of the data points in the figure's Line2D artists."""
    counts = [len(line.get_xdata()) for ax in fig.get_axes() for line in ax.get_lines()
              if isinstance(line, Line2D)]
    return sum(counts), max(counts, default=0)
