# SPDX-License-Identifier: Apache-2.0
"""The four panels: trajectory (Figs. 3a, 4a, 9a, 10a), detection (Figs. 6, 11),
Lyapunov function (Figs. 3b, 4b) and velocity/heading (Figs. 9b-c, 10b-c).

Each panel draws into axes it is given and decimates every line to the pixel width the
caller says the axes have (`Canvas`), so a panel costs the same for 1,000 or 1,000,000
steps.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import EllipseCollection
from matplotlib.colors import to_rgba
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Polygon, Wedge
from matplotlib.patheffects import withStroke
from matplotlib.transforms import Affine2D

from lbcs_ros.core.record import Run
from lbcs_ros.io.files import InputError
from lbcs_ros.maps.grid import read_map
from lbcs_ros.viz.decimate import (
    boundary_indices,
    join_runs,
    minmax_indices,
    path_indices,
    runs_by_subsystem,
)
from lbcs_ros.viz.errors import PlotError
from lbcs_ros.viz.style import (
    LIMIT_COLOR,
    MARGIN_COLOR,
    MOVING_COLOR,
    OBSTACLE_COLOR,
    PLAN_COLOR,
    REPLAN_COLOR,
    SCAN_COLOR,
    SNAPSHOT_COLORS,
    TARGET_COLOR,
    UNKNOWN_COLOR,
    Color,
    subsystem_colors,
    subsystem_names,
)
from lbcs_ros.viz.world import World, world_of

FOOTPRINTS = 10  # car outlines drawn along the path (Figs. 9a, 10a)
DEFAULT_SNAPSHOTS = 4  # detection sectors when no times are given (Figs. 6, 11)
LEGEND_FONT = 7.5
HALO = [withStroke(linewidth=2.2, foreground="white")]  # labels stay legible over lines


@dataclass
class Canvas:
    """What the panels share: the run, its world, colours and the axes' size in pixels."""

    run: Run
    world: World
    width_px: int
    height_px: int
    colors: dict[int, Color] = field(default_factory=dict)
    names: dict[int, str] = field(default_factory=dict)
    zoom: tuple[float, float, float, float] | None = None

    @classmethod
    def of(cls, run: Run, width_px: int, height_px: int,
           zoom: tuple[float, float, float, float] | None = None) -> Canvas:
        world = world_of(run)
        return cls(run, world, width_px, height_px,
                   subsystem_colors(np.unique(run["subsystem"])), subsystem_names(run, world),
                   zoom)

    @property
    def is_car(self) -> bool:
        return self.world.model == "car"

    def switch_starts(self) -> np.ndarray:
        """Indices of the first sample of every interval after the first."""
        return np.flatnonzero(np.diff(self.run["subsystem"])) + 1

    def series_kept(self, subsystem: np.ndarray, *series: np.ndarray) -> np.ndarray:
        """Min/max-decimated samples plus the ends of every switching interval, unless
        there are so many switches that keeping them all would exceed the budget."""
        kept = minmax_indices(list(series), self.width_px)
        edges = boundary_indices(subsystem)
        if len(edges) <= self.width_px:
            kept = np.union1d(kept, edges)
        return kept


# --- the world (shared by the trajectory and detection panels) ---------------------------


def world_limits(canvas: Canvas) -> tuple[float, float, float, float]:
    """The zoom box if given, else a box around the path, landmarks, obstacles (with
    margin) and target."""
    if canvas.zoom is not None:
        return canvas.zoom
    run, w = canvas.run, canvas.world
    xs = [np.asarray(run["x"], dtype=float)]
    ys = [np.asarray(run["y"], dtype=float)]
    reach = 0.0
    if canvas.is_car and w.car is not None:
        reach = 0.5 * math.hypot(w.car.eta, w.car.l)  # the footprint's corners
    reach = max(reach, w.robot_radius)
    for disks, extra in ((w.landmarks, 0.0), (w.obstacles, w.robot_radius),
                         (w.unknown_obstacles, 0.0)):
        if len(disks):
            r = disks[:, 2] + extra
            xs += [disks[:, 0] - r, disks[:, 0] + r]
            ys += [disks[:, 1] - r, disks[:, 1] + r]
    if w.target is not None:
        tx, ty, tr = w.target
        xs.append(np.array([tx - tr, tx + tr]))
        ys.append(np.array([ty - tr, ty + tr]))
    x = np.concatenate(xs)
    y = np.concatenate(ys)
    x0, x1 = float(np.nanmin(x)) - reach, float(np.nanmax(x)) + reach
    y0, y1 = float(np.nanmin(y)) - reach, float(np.nanmax(y)) + reach
    span = max(x1 - x0, y1 - y0, 1e-9)
    pad = 0.04 * span
    if x1 - x0 < 1e-9 * span + 1e-12:  # a single point: give it a box
        x0, x1 = x0 - 0.5 * span, x1 + 0.5 * span
    if y1 - y0 < 1e-9 * span + 1e-12:
        y0, y1 = y0 - 0.5 * span, y1 + 0.5 * span
    return x0 - pad, x1 + pad, y0 - pad, y1 + pad


def draw_world(ax: Axes, canvas: Canvas,
               fill: dict[int, Color] | None = None) -> list[Patch | Line2D]:
    """Obstacles with their robot-radius margin, the planned path(s), numbered landmarks,
    the target and start.

    `fill` colours landmark ids (e.g. by the subsystem they drive). Returns legend proxies.
    """
    w = canvas.world
    fill = fill or {}
    handles: list[Patch | Line2D] = []
    if w.map_file is not None:
        handles += draw_map(ax, w.map_file)
    if len(w.obstacles):
        # One collection per layer, not a patch per obstacle: a world of 100,000 obstacles
        # draws in about the time of a few.
        centres = w.obstacles[:, :2]
        # The margin r_ok + r_a is where the robot's centre may not go (W_k <= 0, (24)).
        margin = 2.0 * (w.obstacles[:, 2] + w.robot_radius)
        ax.add_collection(EllipseCollection(
            margin, margin, np.zeros(len(margin)), units="xy", offsets=centres,
            offset_transform=ax.transData, facecolors=[MARGIN_COLOR],
            edgecolors=[(0.8, 0.4, 0.35, 0.5)], linewidths=0.6, linestyles="--", zorder=1),
            autolim=False)
        body = 2.0 * w.obstacles[:, 2]
        ax.add_collection(EllipseCollection(
            body, body, np.zeros(len(body)), units="xy", offsets=centres,
            offset_transform=ax.transData, facecolors=[OBSTACLE_COLOR], edgecolors="none",
            zorder=2), autolim=False)
        handles += [Patch(facecolor=OBSTACLE_COLOR, label="obstacle"),
                    Patch(facecolor=MARGIN_COLOR, edgecolor=(0.8, 0.4, 0.35, 0.5),
                          linestyle="--", label=f"+ robot radius {w.robot_radius:.3g} m")]
    handles += draw_moving(ax, canvas)
    handles += draw_scan(ax, w)
    handles += draw_plans(ax, canvas)
    numbers = w.numbers()
    for i, (lx, ly, r) in enumerate(w.landmarks):
        face = fill.get(i, (1.0, 1.0, 1.0, 1.0))
        ax.add_patch(Circle((lx, ly), r, facecolor=face, edgecolor="0.15", linewidth=0.8,
                            zorder=3))
        # The number sits just outside the disk's upper right edge, not on the fill.
        ax.annotate(str(numbers[i]), (lx + 0.7 * r, ly + 0.7 * r), xytext=(1.5, 1.5),
                    textcoords="offset points", fontsize=7, color="0.1", zorder=6,
                    path_effects=HALO)
    if len(w.landmarks):
        how = {"hierarchical": "rank p", "planned": "path order p"}.get(w.rule, "id + 1 = p")
        handles.append(Patch(facecolor="white", edgecolor="0.15",
                             label=f"landmark (numbered by {how})"))
    if w.target is not None:
        tx, ty, tr = w.target
        ax.add_patch(Circle((tx, ty), tr, facecolor=(*TARGET_COLOR[:3], 0.25),
                            edgecolor=TARGET_COLOR, linewidth=1.0, zorder=3))
        ax.plot([tx], [ty], marker="*", color=TARGET_COLOR, markersize=9, linestyle="none",
                zorder=7)
        handles.append(Patch(facecolor=(*TARGET_COLOR[:3], 0.25), edgecolor=TARGET_COLOR,
                             label="target"))
    return handles


def draw_moving(ax: Axes, canvas: Canvas) -> list[Patch | Line2D]:
    """Each moving obstacle's track (dotted), and its disk and margin where the run ended."""
    w = canvas.world
    for track, r in zip(w.moving_tracks, w.moving_radii, strict=True):
        if not len(track):
            continue
        ax.plot(track[:, 0], track[:, 1], color=MOVING_COLOR, linestyle=":", linewidth=1.0,
                zorder=2)
        x, y = track[-1]
        ax.add_patch(Circle((x, y), r + w.robot_radius, facecolor="none",
                            edgecolor=MOVING_COLOR, linestyle="--", linewidth=0.6, zorder=2))
        ax.add_patch(Circle((x, y), r, facecolor=(*MOVING_COLOR[:3], 0.5), edgecolor="none",
                            zorder=2))
    if not w.moving_tracks:
        return []
    return [Line2D([], [], color=MOVING_COLOR, linestyle=":",
                   label="moving obstacle: track, and where it is at the end")]


def draw_scan(ax: Axes, w: World) -> list[Patch | Line2D]:
    """The unknown obstacles (hatched outlines: the planner knew them only once found) and
    the last scan's returns."""
    handles: list[Patch | Line2D] = []
    for x, y, r in w.unknown_obstacles:
        ax.add_patch(Circle((x, y), r, facecolor="none", edgecolor=UNKNOWN_COLOR, hatch="////",
                            linewidth=1.0, zorder=2, gid="unknown obstacle"))
    if len(w.unknown_obstacles):
        handles.append(Patch(facecolor="none", edgecolor=UNKNOWN_COLOR, hatch="////",
                             label="unknown obstacle (found by the scan)"))
    if len(w.scan_points):
        ax.plot(w.scan_points[:, 0], w.scan_points[:, 1], linestyle="none", marker=".",
                markersize=2.0, color=SCAN_COLOR, zorder=5, gid="scan")
        handles.append(Line2D([], [], linestyle="none", marker=".", color=SCAN_COLOR,
                              label="last scan's returns"))
    return handles


def draw_map(ax: Axes, map_file: str) -> list[Patch]:
    """The occupancy grid under everything: free white, occupied black, unknown gray."""
    try:
        grid = read_map(map_file)
    except InputError as exc:
        raise PlotError(f"run world: map: {exc}") from None
    shade = np.where(grid.data < 0, 0.75, 1.0 - np.clip(grid.data, 0, 100) / 100.0)
    w, h = grid.width * grid.resolution, grid.height * grid.resolution
    x0, y0, yaw = grid.origin
    image = ax.imshow(shade, origin="lower", cmap="gray", vmin=0.0, vmax=1.0,
                      extent=(0.0, w, 0.0, h), interpolation="nearest", zorder=0)
    image.set_transform(Affine2D().rotate(yaw).translate(x0, y0) + ax.transData)
    return [Patch(facecolor="0.0", label="occupied cell"),
            Patch(facecolor="0.75", label="unknown cell")]


def draw_plans(ax: Axes, canvas: Canvas) -> list[Line2D]:
    """The planned path (and each replan's, from where the robot stalled), dashed, with the
    landmarks of the replans as small rings (the first plan's are the world's landmarks)."""
    handles: list[Line2D] = []
    k = 0
    for plan in canvas.world.plans:
        color = PLAN_COLOR if plan.at is None else REPLAN_COLOR
        k += plan.at is not None
        (line,) = ax.plot(plan.path[:, 0], plan.path[:, 1], color=color, linewidth=1.1,
                          linestyle=(0, (4, 2)), zorder=4, gid=f"plan:{k}",
                          label="planned path" if plan.at is None else
                          f"replan {k} from ({plan.at[0]:.3g}, {plan.at[1]:.3g})")
        handles.append(line)
        if plan.at is not None and len(plan.landmarks):
            ax.plot(plan.landmarks[:, 0], plan.landmarks[:, 1], marker="o", markersize=3.5,
                    markerfacecolor="none", markeredgecolor=color, linestyle="none", zorder=4)
    return handles


def _setup_spatial(ax: Axes, canvas: Canvas, title: str) -> None:
    x0, x1, y0, y1 = world_limits(canvas)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal", adjustable="box")  # the workspace to scale
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title, fontsize=10)
    ax.grid(True, linewidth=0.3, alpha=0.5)


def footprint(x: float, y: float, theta: float, eta: float, width: float) -> np.ndarray:
    """Corners of the car's eta x l rectangle about its centre, rotated by theta (Fig. 7)."""
    c, s = math.cos(theta), math.sin(theta)
    local = np.array([[0.5 * eta, 0.5 * width], [-0.5 * eta, 0.5 * width],
                      [-0.5 * eta, -0.5 * width], [0.5 * eta, -0.5 * width]])
    return np.column_stack([x + local[:, 0] * c - local[:, 1] * s,
                            y + local[:, 0] * s + local[:, 1] * c])


def _draw_car(ax: Axes, canvas: Canvas, rows: np.ndarray, color: Color | str,
              alpha: float) -> None:
    car = canvas.world.car
    if car is None:
        return
    run = canvas.run
    x, y, th = run["x"][rows], run["y"][rows], run["theta"][rows]
    for xi, yi, ti in zip(x, y, th, strict=True):
        ax.add_patch(Polygon(footprint(xi, yi, ti, car.eta, car.l), closed=True, fill=False,
                             edgecolor=color, linewidth=0.9, alpha=alpha, zorder=5))
    # The heading arrow reaches the front axle (eta/2 ahead of the centre) and a bit more.
    length = 0.75 * car.eta
    ax.quiver(x, y, length * np.cos(th), length * np.sin(th), angles="xy", scale_units="xy",
              scale=1.0, color=color, alpha=alpha, width=0.004, zorder=6)


def _path_lines(ax: Axes, canvas: Canvas, kept: np.ndarray, colors: dict[int, Color],
                names: dict[int, str], gid: str, linewidth: float = 1.8) -> list[Line2D]:
    """The path as one line per subsystem p (NaN between its intervals)."""
    run = canvas.run
    lines = []
    for p, runs in sorted(runs_by_subsystem(kept, run["subsystem"], connect=True).items()):
        xs = join_runs(runs, run["x"])
        ys = join_runs(runs, run["y"])
        (line,) = ax.plot(xs, ys, color=colors.get(p, "k"), linewidth=linewidth,
                          label=names.get(p, f"p = {p}"), zorder=4,
                          marker="o" if len(kept) == 1 else None, markersize=4)
        line.set_gid(f"{gid}:{p}")
        lines.append(line)
    return lines


def _path_kept(canvas: Canvas) -> np.ndarray:
    run = canvas.run
    x0, x1, y0, y1 = world_limits(canvas)
    kept = path_indices(run["x"], run["y"], canvas.width_px, canvas.height_px, (x0, x1, y0, y1))
    edges = boundary_indices(run["subsystem"])
    # Keep the switching points exactly unless they alone would swamp the budget (flicker).
    if len(kept) < len(run) and len(edges) <= canvas.width_px:
        kept = np.union1d(kept, edges)
    return kept


def _ends(ax: Axes, canvas: Canvas) -> list[Line2D]:
    run = canvas.run
    handles = []
    (h,) = ax.plot([run["x"][0]], [run["y"][0]], marker="s", markersize=7, color="k",
                   markerfacecolor="white", linestyle="none", zorder=8,
                   label=f"start ({run['x'][0]:.3g}, {run['y'][0]:.3g})")
    handles.append(h)
    (h,) = ax.plot([run["x"][-1]], [run["y"][-1]], marker="o", markersize=6, color="k",
                   linestyle="none", zorder=8,
                   label=f"end, t = {run['t'][-1]:g} s ({run.status})")
    handles.append(h)
    if run.collision is not None:
        c = run.collision
        (h,) = ax.plot([c.x], [c.y], marker="X", markersize=11, color=LIMIT_COLOR,
                       markeredgecolor="k", linestyle="none", zorder=9,
                       label=f"collision with obstacle {c.obstacle + 1}, t = {c.t:g} s")
        h.set_gid("collision")
        handles.append(h)
    elif run.status == "collision":  # a CSV keeps the status, not the point
        (h,) = ax.plot([run["x"][-1]], [run["y"][-1]], marker="X", markersize=11,
                       color=LIMIT_COLOR, markeredgecolor="k", linestyle="none", zorder=9,
                       label="collision (after the last recorded pose)")
        h.set_gid("collision")
        handles.append(h)
    return handles


def _legend_below(ax: Axes, handles: Sequence[Line2D | Patch], ncol: int = 2) -> None:
    ax.legend(handles=list(handles), loc="upper center", bbox_to_anchor=(0.5, -0.11),
              ncol=ncol, fontsize=LEGEND_FONT, frameon=False, handlelength=1.6,
              columnspacing=1.2)


def trajectory(ax: Axes, canvas: Canvas) -> None:
    """Figs. 3a, 4a, 9a, 10a: the path to scale, coloured by the active subsystem p."""
    run, w = canvas.run, canvas.world
    lm = np.asarray(run["landmark"])
    sub = np.asarray(run["subsystem"])
    # A landmark that drove some subsystem is filled with that subsystem's colour.
    fill = {int(i): canvas.colors[int(p)] for i, p in zip(lm, sub, strict=True)
            if 0 <= int(i) < w.n}
    handles: list[Line2D | Patch] = list(draw_world(ax, canvas, fill))
    _setup_spatial(ax, canvas, "Trajectory, coloured by active subsystem p "
                   "(cf. Figs. 3a, 4a, 9a, 10a)")
    handles += _path_lines(ax, canvas, _path_kept(canvas), canvas.colors, canvas.names,
                           "path")
    if canvas.is_car and w.car is not None:
        rows = np.unique(np.linspace(0, len(run) - 1, FOOTPRINTS).round().astype(int))
        _draw_car(ax, canvas, rows, "0.15", 0.55)
        handles.append(Patch(facecolor="none", edgecolor="0.15",
                             label=f"car {w.car.eta:g} x {w.car.l:g} m, every "
                             f"{_every(run, len(rows))}"))
    handles += _ends(ax, canvas)
    _legend_below(ax, handles, ncol=2)


def _every(run: Run, count: int) -> str:
    span = float(run["t"][-1] - run["t"][0])
    return f"{span / max(count - 1, 1):.3g} s"


# --- detection (Figs. 6, 11) -------------------------------------------------------------


def snapshot_rows(run: Run, at: Sequence[float] | None) -> np.ndarray:
    """Rows nearest to the times `at`; by default DEFAULT_SNAPSHOTS rows evenly spaced in
    distance travelled (in time they would bunch up where the robot crawls, near the
    target), inside the run."""
    t = np.asarray(run["t"], dtype=float)
    if at is None:
        frac = np.arange(1, DEFAULT_SNAPSHOTS + 1) / (DEFAULT_SNAPSHOTS + 1)
        s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(run["x"]), np.diff(run["y"])))])
        if s[-1] > 0.0:
            return np.unique(np.clip(np.searchsorted(s, s[-1] * frac), 0, len(t) - 1))
        times = t[0] + (t[-1] - t[0]) * frac
    else:
        times = np.asarray(list(at), dtype=float)
        if len(times) == 0:
            raise PlotError("at: give at least one time")
        if len(times) > len(SNAPSHOT_COLORS):
            raise PlotError(f"at: at most {len(SNAPSHOT_COLORS)} snapshot times, "
                            f"got {len(times)}")
        slack = 0.5 * float(np.median(np.diff(t))) if len(t) > 1 else 0.0
        for v in times:
            if not math.isfinite(v) or v < t[0] - slack or v > t[-1] + slack:
                raise PlotError(f"at: {v:g} s is outside the run ({t[0]:g} to {t[-1]:g} s)")
    idx = np.clip(np.searchsorted(t, times), 0, len(t) - 1)
    prev = np.clip(idx - 1, 0, len(t) - 1)
    idx = np.where(np.abs(t[prev] - times) <= np.abs(t[idx] - times), prev, idx)
    return np.unique(idx)


def require_detection(world: World) -> None:
    """The detection panel needs a run under the detection rule (Def. 8.1, (39))."""
    if world.rule != "detection":
        raise PlotError("panel detection: only for the detection rule (this run's rule is "
                        f"{world.rule or 'not recorded'})")
    world.detection_rule()  # raises if the region or target is missing


def detection(ax: Axes, canvas: Canvas, at: Sequence[float] | None = None) -> None:
    """Figs. 6, 11: the path with the detection region of Def. 8.1 at a few times.

    At each snapshot the sector of range r and half angle psi is aimed at the target; the
    detected set M is ringed in the snapshot's colour and the action landmark of (39) (the
    run's own choice at that step) is joined to the robot by a dashed line and starred.
    """
    run, w = canvas.run, canvas.world
    require_detection(w)
    rule = w.detection_rule()
    assert w.detection is not None and w.target is not None
    rng, psi = w.detection
    handles: list[Line2D | Patch] = list(draw_world(ax, canvas))
    _setup_spatial(ax, canvas, "Detection region at chosen times (cf. Figs. 6, 11)")
    grey = {p: (0.45, 0.45, 0.45, 1.0) for p in canvas.colors}
    _path_lines(ax, canvas, _path_kept(canvas), grey, {}, "detection-path", linewidth=1.2)
    handles.append(Line2D([], [], color="0.45", linewidth=1.2, label="path"))
    x0, x1, y0, y1 = world_limits(canvas)
    ring = 0.012 * max(x1 - x0, y1 - y0)  # rings visible at any scale, one per snapshot
    numbers = w.numbers()

    def number(i: int) -> str:
        return "T" if i == w.n else str(numbers[i])

    for k, row in enumerate(snapshot_rows(run, at)):
        color = SNAPSHOT_COLORS[k % len(SNAPSHOT_COLORS)]
        x, y, t = float(run["x"][row]), float(run["y"][row]), float(run["t"][row])
        phi = math.degrees(math.atan2(w.target[1] - y, w.target[0] - x))
        ax.add_patch(Wedge((x, y), rng, phi - math.degrees(psi), phi + math.degrees(psi),
                           facecolor=color, alpha=0.13, edgecolor="none", zorder=2))
        ax.add_patch(Wedge((x, y), rng, phi - math.degrees(psi), phi + math.degrees(psi),
                           fill=False, edgecolor=color, linewidth=1.0, zorder=6))
        detected = np.flatnonzero(rule.detected(x, y))
        candidates = np.vstack([w.landmarks[:, :3], np.asarray([w.target])])
        for i in detected:
            cx, cy, cr = candidates[i]
            ax.add_patch(Circle((cx, cy), max(1.6 * cr, ring) + 0.45 * k * ring, fill=False,
                                edgecolor=color, linewidth=1.4, zorder=6))
        action = int(run["landmark"][row])
        if 0 <= action <= w.n:
            ax.plot([x, candidates[action, 0]], [y, candidates[action, 1]], color=color,
                    linestyle="--", linewidth=1.2, zorder=7)
            ax.plot([candidates[action, 0]], [candidates[action, 1]], marker="*",
                    markersize=13, color=color, markeredgecolor="k", markeredgewidth=0.5,
                    linestyle="none", zorder=8)
        if canvas.is_car:
            _draw_car(ax, canvas, np.array([row]), color, 0.95)
        else:
            ax.plot([x], [y], marker="o", color=color, markeredgecolor="k", markersize=6,
                    linestyle="none", zorder=8)
        ax.annotate(f"t={t:g}", (x, y), xytext=(-6, -11), textcoords="offset points",
                    fontsize=7, color=color, fontweight="bold", zorder=9, ha="right",
                    path_effects=HALO)
        found = "{" + ", ".join(number(int(i)) for i in detected) + "}"
        act = number(action) if 0 <= action <= w.n else "none"
        handles.append(Patch(facecolor=to_rgba(color, 0.3), edgecolor=color, linewidth=1.2,
                             label=f"t = {t:g} s: M = {found}, action {act}"))
    handles.append(Line2D([], [], marker="*", color="0.3", markersize=10, linestyle="none",
                          label=f"action landmark (39); sector r = {rng:g} m, "
                          f"psi = {math.degrees(psi):g} deg; T = target"))
    handles += _ends(ax, canvas)
    _legend_below(ax, handles, ncol=1)


# --- time series: Lyapunov function (Figs. 3b, 4b), velocity (Figs. 9b-c, 10b-c) ---------


def _switch_lines(ax: Axes, canvas: Canvas, label: bool) -> None:
    """Vertical lines at the switching times, one per pixel column at most."""
    t = np.asarray(canvas.run["t"], dtype=float)
    starts = canvas.switch_starts()
    if len(starts) == 0:
        return
    times = t[starts]
    span = max(float(t[-1] - t[0]), 1e-300)
    cols = np.unique(np.round((times - t[0]) / span * canvas.width_px), return_index=True)[1]
    times = times[cols]
    lines = ax.vlines(times, 0.0, 1.0, transform=ax.get_xaxis_transform(), colors="0.35",
                      linestyles=":", linewidth=0.8, zorder=1,
                      label=f"switch ({len(starts)})" if label else None)
    lines.set_gid("switches")


def _time_axes(ax: Axes, ylabel: str) -> None:
    ax.set_ylabel(ylabel)
    ax.grid(True, linewidth=0.3, alpha=0.5)


def _legend_right(ax: Axes) -> None:
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=LEGEND_FONT,
              frameon=False, handlelength=1.6, borderaxespad=0.0)


def lyapunov(ax: Axes, canvas: Canvas) -> None:
    """Figs. 3b, 4b: the active L_p against time, one colour per subsystem p.

    Each interval is drawn on its own samples only (L_p jumps at a switch); log scale
    when the values span more than two decades.
    """
    run = canvas.run
    t = np.asarray(run["t"], dtype=float)
    lyap = np.asarray(run["lyapunov"], dtype=float)
    sub = np.asarray(run["subsystem"])
    kept = canvas.series_kept(sub, lyap)
    for p, runs in sorted(runs_by_subsystem(kept, sub, connect=False).items()):
        color = canvas.colors.get(p, "k")
        (line,) = ax.plot(join_runs(runs, t), join_runs(runs, lyap), color=color,
                          linewidth=1.6, label=canvas.names.get(p, f"p = {p}"))
        line.set_gid(f"lyapunov:{p}")
        # An interval of a single sample has no segment to draw: mark it.
        single = [r[0] for r in runs if len(r) == 1]
        if single:
            ax.plot(t[single], lyap[single], marker=".", markersize=4, color=color,
                    linestyle="none")
    _switch_lines(ax, canvas, label=True)
    finite = lyap[np.isfinite(lyap)]
    if len(finite) and finite.min() > 0 and finite.max() / finite.min() > 100.0:
        ax.set_yscale("log")
    _time_axes(ax, r"active $L_p$ [a.u.]")
    ax.set_title("Lyapunov-like function of the active subsystem (cf. Figs. 3b, 4b)",
                 fontsize=10)
    _legend_right(ax)


def velocity_axes_count(canvas: Canvas) -> int:
    """Car: v, w, steering angle, heading; point mass: one axes of speed and components."""
    return 4 if canvas.is_car else 1


def _series(ax: Axes, canvas: Canvas, values: np.ndarray, gid: str, **style: object) -> Line2D:
    t = np.asarray(canvas.run["t"], dtype=float)
    values = np.asarray(values, dtype=float)
    kept = minmax_indices(values, canvas.width_px)
    (line,) = ax.plot(t[kept], values[kept], **style)  # type: ignore[arg-type]
    line.set_gid(gid)
    return line


def velocity(axes: Sequence[Axes], canvas: Canvas) -> None:
    """Figs. 9b-c, 10b-c: speed, yaw rate, steering angle against +-phi_max, heading.

    For the point mass (v, w) are the velocity components x', y' of (16)/(27); it is
    drawn as the speed |(v, w)| and the two components.
    """
    run, w = canvas.run, canvas.world
    v = np.asarray(run["v"], dtype=float)
    om = np.asarray(run["w"], dtype=float)
    if not canvas.is_car:
        ax = axes[0]
        _series(ax, canvas, np.hypot(v, om), "speed", color="k", linewidth=1.5,
                label="speed |(v, w)|")
        _series(ax, canvas, v, "v", color="tab:blue", linewidth=1.0, label="v = x'")
        _series(ax, canvas, om, "w", color="tab:orange", linewidth=1.0, label="w = y'")
        _switch_lines(ax, canvas, label=True)
        _time_axes(ax, "velocity [m/s]")
        ax.set_title("Velocity of the point mass, (16)/(27)", fontsize=10)
        _legend_right(ax)
        return
    ax_v, ax_w, ax_phi, ax_th = axes[:4]
    _series(ax_v, canvas, v, "v", color="k", linewidth=1.4, label="v")
    if w.car is not None and math.isfinite(w.car.v_max):
        for s in (1.0, -1.0):
            ax_v.axhline(s * w.car.v_max, color=LIMIT_COLOR, linestyle="--", linewidth=0.8,
                         label=r"$\pm v_{max}$" if s > 0 else None)
    _time_axes(ax_v, "v [m/s]")
    ax_v.set_title("Speed, yaw rate, steering angle and heading (cf. Figs. 9b-c, 10b-c)",
                   fontsize=10)
    _series(ax_w, canvas, om, "w", color="tab:blue", linewidth=1.2, label=r"$\omega$ = w")
    _time_axes(ax_w, r"$\omega$ [rad/s]")
    phi = np.asarray(run["steering_angle"], dtype=float)
    _series(ax_phi, canvas, phi, "steering", color="tab:purple", linewidth=1.2,
            label=r"$\phi$, tan $\phi$ = $\eta\,\omega / v$")
    if w.car is not None:
        lim = w.car.phi_max
        over = float(np.mean(np.abs(phi) > lim + 1e-12)) if len(phi) else 0.0
        ax_phi.axhline(lim, color=LIMIT_COLOR, linestyle="--", linewidth=0.9,
                       label=rf"$\pm\phi_{{max}}$ = $\pm${lim:.3f} rad")
        ax_phi.axhline(-lim, color=LIMIT_COLOR, linestyle="--", linewidth=0.9)
        # Shade what the steering cannot do (47); the laws (43) do not enforce it.
        ax_phi.axhspan(lim, 0.5 * math.pi + 0.1, color=LIMIT_COLOR, alpha=0.07, linewidth=0)
        ax_phi.axhspan(-0.5 * math.pi - 0.1, -lim, color=LIMIT_COLOR, alpha=0.07,
                       linewidth=0)
        ax_phi.plot([], [], linestyle="none",
                    label=rf"|$\phi$| > $\phi_{{max}}$ on {100 * over:.1f}% of steps")
    ax_phi.set_ylim(-0.5 * math.pi - 0.1, 0.5 * math.pi + 0.1)
    _time_axes(ax_phi, r"$\phi$ [rad]")
    _series(ax_th, canvas, np.asarray(run["theta"], dtype=float), "theta", color="tab:green",
            linewidth=1.2, label=r"heading $\theta$")
    _time_axes(ax_th, r"$\theta$ [rad]")
    for i, ax in enumerate(axes[:4]):
        _switch_lines(ax, canvas, label=i == 0)
        _legend_right(ax)
