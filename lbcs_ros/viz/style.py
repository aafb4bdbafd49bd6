# SPDX-License-Identifier: Apache-2.0
"""Colours and names shared by the panels, so subsystem p looks the same in every panel."""

from __future__ import annotations

from collections.abc import Iterable

import matplotlib as mpl
import numpy as np

from lbcs_ros.core.record import Run
from lbcs_ros.viz.world import World

Color = tuple[float, float, float, float]

NO_LANDMARK_COLOR: Color = (0.55, 0.55, 0.55, 1.0)
OBSTACLE_COLOR: Color = (0.30, 0.30, 0.33, 1.0)
MARGIN_COLOR: Color = (0.85, 0.45, 0.40, 0.18)
TARGET_COLOR: Color = (0.10, 0.60, 0.20, 1.0)
LIMIT_COLOR: Color = (0.80, 0.10, 0.10, 1.0)
PLAN_COLOR: Color = (0.15, 0.35, 0.75, 0.9)    # the planned path
REPLAN_COLOR: Color = (0.60, 0.25, 0.70, 0.9)  # a replan's path
MOVING_COLOR: Color = (0.85, 0.50, 0.05, 1.0)  # a moving obstacle and its track
UNKNOWN_COLOR: Color = (0.55, 0.35, 0.15, 1.0)  # obstacles only the scan could find
SCAN_COLOR: Color = (0.90, 0.15, 0.15, 0.8)     # the last scan's returns
# Dark2: distinct from the subsystem palette, one colour per detection snapshot.
SNAPSHOT_COLORS: tuple[str, ...] = ("#1b9e77", "#d95f02", "#7570b3", "#e7298a", "#66a61e",
                                    "#a6761d", "#e6ab02", "#666666")


def _palette(count: int) -> list[Color]:
    """tab10 without its grey (grey means p = 0, no landmark), then Dark2 without its
    grey: 16 saturated colours (tab20's pale halves vanish on a white page)."""
    tab10 = mpl.colormaps["tab10"]
    colors = [tab10(i) for i in range(10) if i != 7]
    if count > len(colors):
        dark2 = mpl.colormaps["Dark2"]
        colors += [dark2(i) for i in range(7)]
    return colors


def subsystem_colors(ps: Iterable[int]) -> dict[int, Color]:
    """A colour per subsystem p (sorted); p = 0 (no action landmark, rule (39)) is grey."""
    others = sorted({int(p) for p in ps} - {0})
    pal = _palette(len(others))
    colors = {p: pal[i % len(pal)] for i, p in enumerate(others)}
    colors[0] = NO_LANDMARK_COLOR
    return colors


def subsystem_names(run: Run, world: World) -> dict[int, str]:
    """Legend text per subsystem p: which landmark attracts while p is active."""
    sub = np.asarray(run["subsystem"])
    lm = np.asarray(run["landmark"])
    ps, first = np.unique(sub, return_index=True)
    named = world.n > 0 or world.target is not None
    out = {}
    for p, i in zip(ps, first, strict=True):
        if int(p) == 0:
            out[0] = "p = 0: none detected"
        elif named:
            out[int(p)] = f"p = {int(p)}: {world.landmark_name(int(lm[i]), int(p))}"
        else:
            out[int(p)] = f"p = {int(p)}"
    return out
