#!/usr/bin/env python
# SPDX-License-Identifier: Apache-2.0
"""Tracker benchmark: one 360-beam scan -> points in odom -> clusters -> tracks, with 10
moving disks and the map's walls in view, compiled against the same functions interpreted
(LBCS_JIT=0), in one run; the clustering alone beside it.

Run as ``python bench/bench_tracker.py [--quick]``; writes ``bench/results/tracker.json``.

The map is Nav2's depot (604 x 307 cells of 0.05 m, as `bench_scan.py` finds it, or its
synthetic stand-in). At each of 6 free poses (3 with --quick), 10 disks of radius
0.15-0.4 m start 1.5-7 m from the robot, off the walls, and move at constant velocities up
to 1 m/s; the lidar (360 beams, 12 m, noise 0.02 m) scans them and the walls every 0.1 s,
30 scans (20). Timed per scan: `scan_points`, then `Tracker.scan` (clusters, the map's cells left
out, the filter). A repeat runs the whole sequence with a new tracker (5 repeats, 3 with
--quick; `timing.timed`: the collector runs before each call, so a call starts with cold
caches, as a node's call every 0.1 s does); each scan's figure is the min over the
repeats, and the workload's the median and the 99th percentile over every scan of every
pose (process CPU and wall). Target (issue 20): < 2 ms per scan. Also the accuracy the
tests bound (`accuracy`): one disk's velocity and position errors after 20 scans, straight,
on a turn and still, noise 0.01-0.03 m, 10 seeds.

Baselines measured in the same run: the same sequence under LBCS_JIT=0 in a subprocess
(the same tracks must come out), and the clustering alone (`find_clusters`, compiled).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
from pathlib import Path
from typing import Any

import numpy as np
from bench_scan import depot, free_poses
from machine_info import cpu_model, git_commit
from timing import interpreted_worker, timed

from lbcs_ros.core import jit
from lbcs_ros.perception.lidar import Grid, Lidar
from lbcs_ros.perception.scan import LaserScan, Mounting, scan_points
from lbcs_ros.perception.tracker import StaticCells, Tracker, find_clusters
from lbcs_ros.perception.transforms import NS, Pose2D

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results" / "tracker.json"
TARGET_S = 0.002
PERIOD = 0.1
MOVERS = 10


def movers(pose: Pose2D, occupied: np.ndarray, rng: np.random.Generator
           ) -> tuple[np.ndarray, np.ndarray]:
    """10 disks 1.5-7 m from the robot, clear of the walls, and their velocities."""
    cells = np.argwhere(occupied) * 0.05 + 0.025
    disks: list[list[float]] = []
    while len(disks) < MOVERS:
        d, a = rng.uniform(1.5, 7.0), rng.uniform(-math.pi, math.pi)
        x, y, r = pose.x + d * math.cos(a), pose.y + d * math.sin(a), rng.uniform(0.15, 0.4)
        if np.hypot(cells[:, 1] - x, cells[:, 0] - y).min() < r + 0.3:
            continue
        disks.append([x, y, r])
    speed, heading = rng.uniform(0.0, 1.0, MOVERS), rng.uniform(-math.pi, math.pi, MOVERS)
    return np.array(disks), np.column_stack((speed * np.cos(heading),
                                             speed * np.sin(heading)))


def measure(repeats: int, poses_count: int, scans: int) -> dict[str, Any]:
    """Every scan of every pose on this process's kernels (compiled, or LBCS_JIT=0)."""
    rng = np.random.default_rng(20)
    occupied, source = depot()
    grid = Grid(occupied, 0.05)
    static = StaticCells(occupied, 0.05)
    lidar = Lidar(beams=360, range_max=12.0, noise_std=0.02)
    mounting = Mounting.of(lidar.mounting)
    rows: dict[str, list[dict[str, Any]]] = {"tracker": [], "clusters": []}
    for k, pose in enumerate(free_poses(occupied, poses_count, rng)):
        disks, velocity = movers(pose, occupied, rng)
        inputs = []
        for i in range(scans):
            now = disks.copy()
            now[:, :2] += velocity * i * PERIOD
            stamp = NS + round(i * PERIOD * NS)
            scan = LaserScan(lidar.angle_min, lidar.angle_increment, 0.0, lidar.range_min,
                             lidar.range_max, lidar.scan(pose, now, grid, rng), stamp)
            inputs.append((scan, np.array([stamp - 1000, stamp + 1000]),
                           np.array([pose, pose])))
        best: list[list[float]] = [[math.inf, math.inf] for _ in inputs]
        tracks: list[list[int]] = []
        for _ in range(repeats):
            tracker = Tracker()
            tracks = []
            for i, (scan, stamps, odometry) in enumerate(inputs):
                def one(scan: LaserScan = scan, stamps: np.ndarray = stamps,
                        odometry: np.ndarray = odometry, tracker: Tracker = tracker
                        ) -> list[int]:
                    points = scan_points(scan, stamps, odometry, mounting)
                    return tracker.scan(scan, points, static).ids.tolist()
                t = timed(one, 1)
                best[i] = [min(best[i][0], t.wall), min(best[i][1], t.cpu)]
                tracks.append(t.result)
        for i, (wall, cpu) in enumerate(best):
            rows["tracker"].append({"pose": k, "scan": i, "wall_s": wall, "cpu_s": cpu,
                                    "tracks": tracks[i]})
        for i, (scan, stamps, odometry) in enumerate(inputs):
            points = scan_points(scan, stamps, odometry, mounting)
            t = timed(lambda points=points: len(find_clusters(
                points, lidar.angle_increment, True, static=static).disks), repeats)
            rows["clusters"].append({"pose": k, "scan": i, "wall_s": t.wall, "cpu_s": t.cpu,
                                     "clusters": t.result})
    return {"jit": jit.ENABLED, "map": source, "rows": rows}


def accuracy(seeds: int = 10, scans: int = 40, settle: int = 20) -> dict[str, Any]:
    """The velocity and position errors of one disk's track after `settle` scans, as
    test/perception/test_tracker.py checks them (the same motions), over `seeds` seeds."""
    def straight(t: float) -> tuple[np.ndarray, np.ndarray]:
        return np.array([3.0 + 0.5 * t, -1.0 + 0.2 * t]), np.array([0.5, 0.2])

    def turning(t: float) -> tuple[np.ndarray, np.ndarray]:
        a = 0.25 * t
        return (np.array([2.0 + 2.0 * math.cos(a), 2.0 * math.sin(a)]),
                0.5 * np.array([-math.sin(a), math.cos(a)]))

    def still(t: float) -> tuple[np.ndarray, np.ndarray]:
        return np.array([3.0, 1.0]), np.zeros(2)

    pose = Pose2D(0.0, 0.0, 0.0)
    out: dict[str, Any] = {}
    for motion in (straight, turning, still):
        for noise in (0.01, 0.02, 0.03):
            lidar = Lidar(beams=360, noise_std=noise)
            mounting = Mounting.of(lidar.mounting)
            velocity, position, ids = [], [], []
            for seed in range(seeds):
                rng, tracker = np.random.default_rng(seed), Tracker()
                for i in range(scans):
                    t = i * PERIOD
                    centre, v = motion(t)
                    stamp = NS + round(t * NS)
                    scan = LaserScan(lidar.angle_min, lidar.angle_increment, 0.0,
                                     lidar.range_min, lidar.range_max,
                                     lidar.scan(pose, np.array([[*centre, 0.3]]), None, rng),
                                     stamp)
                    points = scan_points(scan, np.array([stamp - 1000, stamp + 1000]),
                                         np.array([pose, pose]), mounting)
                    tracks = tracker.scan(scan, points)
                    if i >= settle:
                        velocity.append(float(np.hypot(*(tracks.disks[0, 3:] - v))))
                        position.append(float(np.hypot(*(tracks.disks[0, :2] - centre))))
                ids.append(tracker.next_id)
            out[f"{motion.__name__}_noise_{noise}"] = {
                "velocity_error_max": max(velocity),
                "velocity_error_median": statistics.median(velocity),
                "position_error_max": max(position), "tracks_born_max": max(ids)}
    return out


def interpreted(repeats: int, poses_count: int, scans: int) -> dict[str, Any]:
    return interpreted_worker(__file__, ["--repeats", str(repeats), "--poses",
                                         str(poses_count), "--scans", str(scans)])


def summary(rows: list[dict[str, Any]]) -> dict[str, float]:
    walls = [r["wall_s"] for r in rows]
    cpus = [r["cpu_s"] for r in rows]
    return {"wall_s_median": statistics.median(walls), "cpu_s_median": statistics.median(cpus),
            "wall_s_p99": float(np.percentile(walls, 99)),
            "cpu_s_p99": float(np.percentile(cpus, 99)), "wall_s_max": max(walls)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="3 poses, 20 scans, 3 repeats")
    ap.add_argument("--repeats", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--poses", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--scans", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        print(json.dumps(measure(args.repeats, args.poses, args.scans)))
        return 0
    if not jit.ENABLED:
        raise SystemExit("run without LBCS_JIT=0: this process times the compiled code")
    poses_count, scans, repeats = (3, 20, 3) if args.quick else (6, 30, 5)
    load = os.getloadavg()
    measure(1, 1, 3)  # compile (or load the cached kernels) outside the timing
    compiled = measure(repeats, poses_count, scans)
    baseline = interpreted(1, poses_count, scans)
    for name in ("tracker", "clusters"):
        for a, b in zip(compiled["rows"][name], baseline["rows"][name], strict=True):
            same = {k: v for k, v in a.items() if not k.endswith("_s")}
            other = {k: v for k, v in b.items() if not k.endswith("_s")}
            if same != other:
                raise SystemExit(f"{name}: compiled and interpreted differ: {same} {other}")
    errors = accuracy()
    tracker, clusters = summary(compiled["rows"]["tracker"]), summary(compiled["rows"]["clusters"])
    slow = summary(baseline["rows"]["tracker"])
    confirmed = [len(r["tracks"]) for r in compiled["rows"]["tracker"]]
    result = {
        "machine": {"cpu_model": cpu_model(), "cpu_count": os.cpu_count(),
                    "python": platform.python_version(), "numpy": np.__version__,
                    "loadavg_at_start": load, "loadavg_at_end": os.getloadavg(),
                    "git_commit": git_commit(ROOT)[:7]},
        "quick": args.quick, "map": compiled["map"], "poses": poses_count, "scans": scans,
        "movers": MOVERS, "repeats": {"compiled": repeats, "interpreted": 1},
        "confirmed_tracks_median": statistics.median(confirmed),
        "accuracy_after_20_scans": errors,
        "workloads": {
            "tracker": {"compiled": tracker, "interpreted": slow,
                        "ratio_interpreted_cpu": slow["cpu_s_median"] / tracker["cpu_s_median"],
                        "target_s": TARGET_S, "met": tracker["wall_s_median"] < TARGET_S,
                        "met_p99": tracker["wall_s_p99"] < TARGET_S},
            "clusters": {"compiled": clusters,
                         "ratio_tracker_to_clusters_cpu": tracker["cpu_s_median"]
                         / clusters["cpu_s_median"]}},
        "rows": {"compiled": compiled["rows"], "interpreted": baseline["rows"]}}
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(result, indent=1) + "\n")
    w = result["workloads"]
    print(f"scan -> tracks  compiled median {tracker['wall_s_median'] * 1e3:.3f} ms (CPU "
          f"{tracker['cpu_s_median'] * 1e3:.3f}), p99 {tracker['wall_s_p99'] * 1e3:.3f} ms; "
          f"interpreted {slow['cpu_s_median'] * 1e3:.1f} ms CPU, ratio "
          f"{w['tracker']['ratio_interpreted_cpu']:.0f}x; target < 2 ms: "
          f"{'met' if w['tracker']['met'] else 'NOT met'} (p99 "
          f"{'met' if w['tracker']['met_p99'] else 'NOT met'})")
    print(f"clusters alone  {clusters['wall_s_median'] * 1e3:.3f} ms (CPU "
          f"{clusters['cpu_s_median'] * 1e3:.3f}); the whole scan "
          f"{w['clusters']['ratio_tracker_to_clusters_cpu']:.1f}x of it; "
          f"{result['confirmed_tracks_median']} confirmed tracks per scan (median)")
    for name, e in errors.items():
        print(f"{name:22s} velocity error after 20 scans max {e['velocity_error_max']:.3f} "
              f"m/s (median {e['velocity_error_median']:.3f}), position max "
              f"{e['position_error_max']:.3f} m, tracks born {e['tracks_born_max']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
