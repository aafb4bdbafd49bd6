#!/usr/bin/env python
# SPDX-License-Identifier: Apache-2.0
"""Scan benchmark: one 360-beam scan -> obstacles -> plan check, and the simulated lidar,
compiled against the same functions interpreted (LBCS_JIT=0), in one run.

Run as ``python bench/bench_scan.py [--quick]``; writes ``bench/results/scan.json``.

The depot map (Nav2's depot, 604 x 307 cells of 0.05 m) is read from ``$LBCS_MAPS`` or
``../shared/maps`` beside the clone; where it is absent a synthetic grid of the same size
(outer walls, shelves, pillars) stands in, and the results say which.

- **pipeline**: a TurtleBot in the depot (laser 0.1 m ahead of base_link), 8 obstacles of
  radius 0.15-0.35 m that the map does not have, 360 beams to 12 m; timed: the points in
  odom (`scan_points`, odometry interpolated per beam), the obstacle layer's update (a
  layer aligned with the map, the map's occupied cells known), the new cells' disks and
  the check of a planned path against them (`planning.blocked`). The layer starts empty
  for each repeat (the first sight of the obstacles: every cell new). Also with a layer of
  its own (24 x 24 m around the robot). Target (issue 19): < 2 ms.
- **lidar**: `Lidar.scan` with 360 beams against 15 paper-like disks (the 8.2/9.4 world's
  density, 30 x 30 m), and against the depot grid (12 m), over 20 poses.

Each figure is the median over the poses of the min of `--repeats` calls (process CPU and
wall); the interpreted baseline runs the same inputs in a subprocess with LBCS_JIT=0 (fewer
repeats: it is about 1,000 times slower), and both must give the same numbers.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from machine_info import cpu_model, git_commit
from timing import interpreted_worker

from lbcs_ros.core import jit
from lbcs_ros.perception.lidar import Grid, Lidar
from lbcs_ros.perception.obstacle_layer import ObstacleLayer
from lbcs_ros.perception.scan import LaserScan, Mounting, scan_points
from lbcs_ros.perception.transforms import NS, Pose2D
from lbcs_ros.planning.blocked import blocked_pieces
from lbcs_ros.planning.paths import PlannedPath, plan_path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results" / "scan.json"
MAPS = Path(os.environ.get("LBCS_MAPS", ROOT.parent / "shared" / "maps"))
TARGET_PIPELINE_S = 0.002
MOUNT = Pose2D(0.1, 0.0, 0.0)
RADIUS = 0.2


def read_pgm(path: Path) -> np.ndarray:
    """A binary PGM (P5, 8 bit) as a (rows, cols) uint8 array, image row 0 first."""
    data = path.read_bytes()
    fields: list[bytes] = []
    i = 0
    while len(fields) < 4:
        while data[i:i + 1].isspace():
            i += 1
        if data[i:i + 1] == b"#":
            i = data.index(b"\n", i) + 1
            continue
        j = i
        while not data[j:j + 1].isspace():
            j += 1
        fields.append(data[i:j])
        i = j
    if fields[0] != b"P5" or int(fields[3]) > 255:
        raise SystemExit(f"{path}: not an 8-bit binary PGM")
    cols, rows = int(fields[1]), int(fields[2])
    return np.frombuffer(data, dtype=np.uint8, count=rows * cols, offset=i + 1).reshape(rows,
                                                                                       cols)


def depot() -> tuple[np.ndarray, str]:
    """The depot's occupied cells (row 0 at the bottom, trinary at 0.65) and their source."""
    pgm = MAPS / "depot.pgm"
    if pgm.is_file():
        image = read_pgm(pgm)
        occupied = (255.0 - image) / 255.0 > 0.65
        return np.ascontiguousarray(occupied[::-1]), "nav2_bringup depot.pgm"
    grid = np.zeros((307, 604), dtype=bool)
    grid[:4], grid[-4:], grid[:, :4], grid[:, -4:] = True, True, True, True
    for x in range(60, 560, 70):
        grid[40:120, x:x + 20] = True
        grid[180:270, x:x + 20] = True
    for x in range(100, 560, 100):
        grid[145:153, x:x + 8] = True
    return grid, "synthetic 604 x 307 depot-sized grid (the depot map was not found)"


def free_poses(occupied: np.ndarray, count: int, rng: np.random.Generator) -> list[Pose2D]:
    """Poses 0.6 m or more from every occupied cell."""
    rows, cols = occupied.shape
    cells = np.argwhere(occupied) * 0.05 + 0.025
    out: list[Pose2D] = []
    while len(out) < count:
        x, y = rng.uniform(1.0, cols * 0.05 - 1.0), rng.uniform(1.0, rows * 0.05 - 1.0)
        if np.hypot(cells[:, 1] - x, cells[:, 0] - y).min() > 0.6:
            out.append(Pose2D(float(x), float(y), float(rng.uniform(-math.pi, math.pi))))
    return out


def unknown_disks(pose: Pose2D, occupied: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """8 disks 1-6 m from the robot, off the map's walls."""
    cells = np.argwhere(occupied) * 0.05 + 0.025
    disks: list[list[float]] = []
    while len(disks) < 8:
        d, a = rng.uniform(1.0, 6.0), rng.uniform(-math.pi, math.pi)
        x, y, r = pose.x + d * math.cos(a), pose.y + d * math.sin(a), rng.uniform(0.15, 0.35)
        if cells.size and np.hypot(cells[:, 1] - x, cells[:, 0] - y).min() < r + 0.1:
            continue
        disks.append([x, y, r])
    return np.array(disks)


def paper_disks(rng: np.random.Generator) -> np.ndarray:
    """15 disks of radius 0.5-1.5 m in a 30 m square, 3 m apart (the 9.4 world's kind)."""
    disks = np.zeros((0, 3))
    while len(disks) < 15:
        x, y, r = *rng.uniform(0.0, 30.0, 2), rng.uniform(0.5, 1.5)
        if (np.hypot(disks[:, 0] - x, disks[:, 1] - y) <= r + disks[:, 2] + 3.0).any() \
                or math.hypot(x - 3.0, y - 2.0) <= r + 3.0:  # clear of the start (3, 2)
            continue
        disks = np.vstack((disks, [x, y, r]))
    return disks


def best_of(fn: Callable[[], Any], repeats: int, reset: Callable[[], None] | None = None
            ) -> tuple[float, float, Any]:
    """(min wall s, min CPU s, last result) over `repeats` calls, `reset` before each."""
    walls, cpus, out = [], [], None
    for _ in range(repeats):
        if reset is not None:
            reset()
        w, c = time.perf_counter(), time.process_time()
        out = fn()
        walls.append(time.perf_counter() - w)
        cpus.append(time.process_time() - c)
    return min(walls), min(cpus), out


def pipeline(scan: LaserScan, stamps: np.ndarray, odometry: np.ndarray, mounting: Mounting,
             layer: ObstacleLayer, path: PlannedPath) -> tuple[int, int]:
    """One scan: points in odom, the layer's update, the new disks, the plan check."""
    points = scan_points(scan, stamps, odometry, mounting)
    update = layer.update(points)
    new = layer.disks(update.added)
    return len(new), int(blocked_pieces(path, new, RADIUS).size)


def measure(repeats: int, poses_count: int) -> dict[str, Any]:
    """Every workload on this process's kernels (compiled, or LBCS_JIT=0)."""
    rng = np.random.default_rng(19)
    occupied, source = depot()
    map_grid = Grid(occupied, 0.05)
    lidar = Lidar(beams=360, range_max=12.0, noise_std=0.0, mounting=MOUNT)
    mounting = Mounting.of(MOUNT)
    aligned = ObstacleLayer(occupied.shape, 0.05, (0.0, 0.0), known=occupied)
    poses = free_poses(occupied, poses_count, rng)
    paper = [paper_disks(rng) for _ in range(poses_count)]
    rows: dict[str, list[dict[str, Any]]] = {"pipeline_map": [], "pipeline_own": [],
                                             "lidar_disks": [], "lidar_grid": []}
    for k, pose in enumerate(poses):
        disks = unknown_disks(pose, occupied, rng)
        ranges = lidar.scan(pose, disks, map_grid)
        scan = LaserScan(lidar.angle_min, lidar.angle_increment, 0.1 / 360, lidar.range_min,
                         lidar.range_max, ranges, NS)
        stamps = np.array([NS - NS // 50, NS + NS // 5])
        odometry = np.array([pose, pose])
        goal = (pose.x + 5.0 * math.cos(pose.yaw), pose.y + 5.0 * math.sin(pose.yaw))
        path = plan_path((pose.x, pose.y), goal, np.zeros((0, 3)), RADIUS)
        assert isinstance(path, PlannedPath)
        own = ObstacleLayer.around((pose.x, pose.y), 12.0, 0.05)

        for name, layer in (("pipeline_map", aligned), ("pipeline_own", own)):
            wall, cpu, (added, blocked) = best_of(
                partial(pipeline, scan, stamps, odometry, mounting, layer, path), repeats,
                partial(layer.marked.fill, False))
            rows[name].append({"pose": k, "wall_s": wall, "cpu_s": cpu, "added_disks": added,
                               "blocked_pieces": blocked})
        wall, cpu, out = best_of(partial(lidar.scan, Pose2D(3.0, 2.0, 0.0), paper[k]), repeats)
        rows["lidar_disks"].append({"pose": k, "wall_s": wall, "cpu_s": cpu,
                                    "returns": int(np.isfinite(out).sum()),
                                    "sum": float(np.where(np.isfinite(out), out, 0.0).sum())})
        wall, cpu, out = best_of(partial(lidar.scan, pose, np.zeros((0, 3)), map_grid), repeats)
        rows["lidar_grid"].append({"pose": k, "wall_s": wall, "cpu_s": cpu,
                                   "returns": int(np.isfinite(out).sum()),
                                   "sum": float(np.where(np.isfinite(out), out, 0.0).sum())})
    return {"jit": jit.ENABLED, "map": source, "rows": rows}


def interpreted(repeats: int, poses_count: int) -> dict[str, Any]:
    return interpreted_worker(__file__, ["--repeats", str(repeats), "--poses",
                                         str(poses_count)])


def summary(rows: list[dict[str, Any]]) -> dict[str, float]:
    return {"wall_s_median": statistics.median(r["wall_s"] for r in rows),
            "cpu_s_median": statistics.median(r["cpu_s"] for r in rows),
            "wall_s_max": max(r["wall_s"] for r in rows)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="5 poses, fewer repeats")
    ap.add_argument("--repeats", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--poses", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        print(json.dumps(measure(args.repeats, args.poses)))
        return 0
    if not jit.ENABLED:
        raise SystemExit("run without LBCS_JIT=0: this process times the compiled code")
    poses_count = 5 if args.quick else 20
    repeats = 10 if args.quick else 30
    load = os.getloadavg()
    measure(1, 1)  # compile (or load the cached kernels) outside the timing
    compiled = measure(repeats, poses_count)
    baseline = interpreted(2, poses_count)
    for name, rows in compiled["rows"].items():
        for a, b in zip(rows, baseline["rows"][name], strict=True):
            same = {k: v for k, v in a.items() if not k.endswith("_s")}
            other = {k: v for k, v in b.items() if not k.endswith("_s")}
            if same != other:
                raise SystemExit(f"{name}: compiled and interpreted differ: {same} {other}")
    workloads: dict[str, Any] = {}
    for name in compiled["rows"]:
        c, i = summary(compiled["rows"][name]), summary(baseline["rows"][name])
        workloads[name] = {"compiled": c, "interpreted": i,
                           "ratio_wall": i["wall_s_median"] / c["wall_s_median"],
                           "ratio_cpu": i["cpu_s_median"] / c["cpu_s_median"],
                           "rows_compiled": compiled["rows"][name],
                           "rows_interpreted": baseline["rows"][name]}
    for name in ("pipeline_map", "pipeline_own"):
        workloads[name]["target_s"] = TARGET_PIPELINE_S
        workloads[name]["met"] = workloads[name]["compiled"]["wall_s_median"] < TARGET_PIPELINE_S
    result = {
        "machine": {"cpu_model": cpu_model(), "cpu_count": os.cpu_count(),
                    "python": platform.python_version(), "numpy": np.__version__,
                    "loadavg_at_start": load, "loadavg_at_end": os.getloadavg(),
                    "git_commit": git_commit(ROOT)[:7]},
        "quick": args.quick, "map": compiled["map"], "poses": poses_count,
        "repeats": {"compiled": repeats, "interpreted": 2}, "workloads": workloads}
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(result, indent=1) + "\n")
    for name, w in workloads.items():
        verdict = f"  target < 2 ms: {'met' if w['met'] else 'NOT met'}" if "met" in w else ""
        print(f"{name:13s} compiled {w['compiled']['wall_s_median'] * 1e3:8.3f} ms (CPU "
              f"{w['compiled']['cpu_s_median'] * 1e3:.3f})  interpreted "
              f"{w['interpreted']['wall_s_median'] * 1e3:9.1f} ms  ratio "
              f"{w['ratio_cpu']:.0f}x (CPU){verdict}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
