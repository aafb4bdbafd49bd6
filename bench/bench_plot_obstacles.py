# SPDX-License-Identifier: Apache-2.0
"""Drawing a world of many obstacles: two collections against a patch per obstacle.

The world layer of the trajectory panel (`lbcs_ros.viz.panels.draw_world`) is drawn and
written to PNG for worlds of 2,000 and 100,000 obstacles. The baseline, measured in the same
run, is the drawing as it was: two `Circle` patches per obstacle (the body and its margin
r_ok + r_a), on the 2,000-obstacle world only (100,000 took more than 120 s).

Target (a ratio): the collections at least 10x faster than the patches at 2,000 obstacles.
For information: what 100,000 obstacles cost against 2,000 (Agg still paints each disk, so
the cost stays about linear in the obstacles, with a much smaller constant).

    python bench/bench_plot_obstacles.py     # writes bench/results/plot_obstacles.json
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle

from lbcs_ros.core.record import Run
from lbcs_ros.viz.panels import Canvas, draw_world
from lbcs_ros.viz.style import MARGIN_COLOR, OBSTACLE_COLOR

RESULTS = Path(__file__).resolve().parent / "results" / "plot_obstacles.json"
REPEATS = 3


def world_run(n: int) -> Run:
    rng = np.random.default_rng(7)
    obstacles = [[float(x), float(y), 0.05] for x, y in rng.uniform(0, 100, (n, 2))]
    world = {"model": "point_mass", "rule": "detection", "start": [0.0, 0.0, 0.0],
             "target": [100.0, 100.0, 0.5], "robot_radius": 0.5, "landmarks": [],
             "obstacles": obstacles}
    cols = {name: np.zeros(2) for name in ("t", "x", "y", "theta", "v", "w", "steering_angle",
                                           "subsystem", "landmark", "lyapunov", "clearance")}
    return Run(cols, "timeout", "safe", 0.1, world=world)


def patches(ax: plt.Axes, canvas: Canvas) -> None:
    """The baseline: the world's obstacles as they were drawn, two patches each."""
    w = canvas.world
    for ox, oy, r in w.obstacles:
        ax.add_patch(Circle((ox, oy), r + w.robot_radius, facecolor=MARGIN_COLOR,
                            edgecolor=(0.8, 0.4, 0.35, 0.5), linewidth=0.6, linestyle="--",
                            zorder=1))
        ax.add_patch(Circle((ox, oy), r, facecolor=OBSTACLE_COLOR, edgecolor="none", zorder=2))


def timed(draw: object, run: Run, out: Path) -> float:
    times = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        fig, ax = plt.subplots(figsize=(6, 6))
        canvas = Canvas.of(run, 600, 600)
        draw(ax, canvas)  # type: ignore[operator]
        ax.set_xlim(0, 100)
        ax.set_ylim(0, 100)
        fig.savefig(out, dpi=100)
        plt.close(fig)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> int:
    small, large = world_run(2_000), world_run(100_000)
    with tempfile.TemporaryDirectory() as d:
        png = Path(d) / "w.png"
        old_small = timed(patches, small, png)
        new_small = timed(draw_world, small, png)
        new_large = timed(draw_world, large, png)
    speedup = old_small / new_small
    scaling = new_large / new_small
    results = {
        "median_s": {"patches_2000": round(old_small, 3), "collections_2000": round(new_small, 3),
                     "collections_100000": round(new_large, 3)},
        "speedup_at_2000": round(speedup, 1), "cost_100000_over_2000": round(scaling, 2),
        "target": {"speedup_at_2000": ">= 10"}, "met": speedup >= 10, "repeats": REPEATS,
        "load_average": os.getloadavg(), "python": platform.python_version(),
        "matplotlib": matplotlib.__version__,
    }
    print(json.dumps(results, indent=1))
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")
    return 0 if results["met"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
