#!/usr/bin/env python
# SPDX-License-Identifier: Apache-2.0
"""Planner benchmark: `lbcs_ros.planning.paths.plan_path` time against the number of disks,
and its path length against an 8-connected grid search, in one run.

Run as ``python bench/bench_planning.py [--quick]``; writes ``bench/results/planning.json``.

Worlds: paper_9_4's kind of world at paper_9_4's density, grown: q disks of radius
[0.5, 1.5] m at least 3.0 m apart (edge to edge, min_gap of the sweep) and clear of the
start and target by that gap, uniformly in a square of side 30 sqrt(q / 15) m (30 m for
q = 15, as in the paper), start (3, 2), target (side - 5, side - 5), the car's protective
disk r_v = 2.51 m, margin 0. Inflated radii 3.0-4.0 m against 3.0 m gaps, so inflated disks
overlap in clusters and most worlds need a detour.

- time: `plan_path` per world, min of `--repeats` calls (process CPU and wall), median over
  the worlds of each size (15, 50, 100, 200, 500, 1,000); the growth exponent is the least-
  squares slope of log(median time) against log(q). Targets (absolute, from the issue):
  15 disks < 5 ms, 200 disks < 0.5 s.
- baseline in the same run: the 8-connected grid search the tests use (0.05 m cells, scipy
  csgraph Dijkstra, grid built from the same `clearance_radii`), timed on the same worlds
  for q <= 100 (the grid of a 1,000-disk world has 24 M cells).
- length: on worlds 0-99 of config/sweeps/paper_9_4.yaml (the sweep's own draws), the
  planned length over the grid path's (8 directions: the grid path is longer than the true
  shortest one, by up to 8%): every ratio must be <= 1.
- enclosed target: `plan_path` (verdict and reason) on worlds with the target inside a
  closed ring of disks, median time; target < 0.1 s.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import sys
from pathlib import Path
from typing import Any

import numpy as np
from machine_info import cpu_model, git_commit
from timing import timed

from lbcs_ros.planning.paths import PlannedPath, Unreachable, clearance_radii, plan_path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "test" / "planning"))
from test_shortest_paths import (  # noqa: E402 - the tests' independent grid checks
    grid_path_length,
    paper_worlds,
    ring_world,
)

RESULTS = ROOT / "bench" / "results" / "planning.json"
CAR_RADIUS = 2.51
SIZES = (15, 50, 100, 200, 500, 1000)
WORLDS = {15: 20, 50: 10, 100: 10, 200: 8, 500: 5, 1000: 5}
GRID_MAX_DISKS = 100
TARGETS = {15: 0.005, 200: 0.5}
TARGET_ENCLOSED = 0.1


def grown_world(q: int, seed: int, gap: float = 3.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q paper-like disks at paper_9_4's density: start, target, obstacles."""
    rng = np.random.default_rng(seed)
    side = 30.0 * math.sqrt(q / 15.0)
    s, t = np.array([3.0, 2.0]), np.array([side - 5.0, side - 5.0])
    disks = np.zeros((0, 3))
    while len(disks) < q:
        x, y = rng.uniform(0.0, side, 2)
        r = float(rng.uniform(0.5, 1.5))
        clear = r + CAR_RADIUS + gap
        if min(math.dist((x, y), s), math.dist((x, y), t)) <= clear:
            continue
        if (np.hypot(disks[:, 0] - x, disks[:, 1] - y) <= r + disks[:, 2] + gap).any():
            continue
        disks = np.vstack((disks, [x, y, r]))
    return s, t, disks


def scaling(quick: bool, repeats: int) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for q in SIZES:
        if quick and q > 200:
            continue
        worlds = WORLDS[q] if not quick else max(3, WORLDS[q] // 3)
        rows = []
        for seed in range(worlds):
            s, t, obstacles = grown_world(q, seed)
            took = timed(lambda s=s, t=t, o=obstacles: plan_path(s, t, o, CAR_RADIUS),
                         repeats if q <= 200 else 1)
            wall, cpu, plan = took.wall, took.cpu, took.result
            row: dict[str, Any] = {"seed": seed, "wall_s": wall, "cpu_s": cpu,
                                   "reachable": isinstance(plan, PlannedPath)}
            if isinstance(plan, PlannedPath):
                row["length"] = plan.length
                row["straight"] = math.dist(s, t)
            if q <= GRID_MAX_DISKS:
                grid = timed(
                    lambda s=s, t=t, o=obstacles: grid_path_length((s, t, o, CAR_RADIUS, 0.0)), 1)
                row.update(grid_wall_s=grid.wall, grid_cpu_s=grid.cpu, grid_length=grid.result)
            rows.append(row)
        med_wall = statistics.median(r["wall_s"] for r in rows)
        med_cpu = statistics.median(r["cpu_s"] for r in rows)
        entry: dict[str, Any] = {
            "worlds": worlds, "wall_s_median": med_wall, "cpu_s_median": med_cpu,
            "wall_s_max": max(r["wall_s"] for r in rows),
            "reachable": sum(r["reachable"] for r in rows), "runs": rows}
        if q <= GRID_MAX_DISKS:
            grid = statistics.median(r["grid_wall_s"] for r in rows)
            entry["grid_wall_s_median"] = grid
            entry["grid_over_planner"] = grid / med_wall
        out[str(q)] = entry
        print(f"{q:5d} disks: {worlds:2d} worlds, median {med_wall * 1e3:9.2f} ms wall "
              f"({med_cpu * 1e3:9.2f} ms CPU), max {entry['wall_s_max'] * 1e3:9.2f} ms"
              + (f", grid search {entry['grid_over_planner']:.0f}x slower"
                 if "grid_over_planner" in entry else ""), flush=True)
    return out


def growth_exponent(sizes: dict[str, Any], key: str) -> float:
    q = np.log([float(k) for k in sizes])
    y = np.log([v[key] for v in sizes.values()])
    return float(np.polyfit(q, y, 1)[0])


def narrowest_gap(world: tuple[Any, ...]) -> float:
    """The narrowest gap between two disjoint inflated disks of a world."""
    s, t, obstacles, radius, margin = world
    inflated = clearance_radii(s, t, obstacles, radius, margin)
    c = obstacles[:, :2]
    gap = np.hypot(c[:, None, 0] - c[None, :, 0], c[:, None, 1] - c[None, :, 1]) - (
        inflated[:, None] + inflated[None, :])
    return float(gap[gap > 0.0].min())


def lengths(count: int) -> dict[str, Any]:
    """Planned over grid length; below 1 / 1.082 (the 8 directions' worst case) the grid
    missed a passage narrower than its cells, and the world is searched again at 0.01 m."""
    ratios, fine = [], {}
    for i, world in enumerate(paper_worlds(count)):
        plan = plan_path(*world)
        assert isinstance(plan, PlannedPath), (i, plan)
        ratios.append(plan.length / grid_path_length(world))
        if ratios[-1] < 1.0 / 1.082:
            fine[str(i)] = {"ratio": plan.length / grid_path_length(world, 0.01),
                            "narrowest_gap_m": narrowest_gap(world)}
    print(f"planned / grid length on {count} paper_9_4 worlds: min {min(ratios):.4f}, median "
          f"{statistics.median(ratios):.4f}, max {max(ratios):.4f}", flush=True)
    for i, v in fine.items():
        print(f"  world {i}: the 0.05 m grid misses a gap of {v['narrowest_gap_m']:.2g} m; "
              f"at 0.01 m the ratio is {v['ratio']:.4f}", flush=True)
    return {"worlds": count, "grid_m": 0.05, "ratio_min": min(ratios),
            "ratio_median": statistics.median(ratios), "ratio_max": max(ratios),
            "not_longer": sum(r <= 1.0 for r in ratios), "ratios": ratios,
            "ratio_at_0_01_m_where_the_grid_missed_a_passage": fine}


def enclosed(count: int, repeats: int) -> dict[str, Any]:
    rng = np.random.default_rng(99)
    rows = []
    while len(rows) < count:
        world = ring_world(rng, "target")
        took = timed(lambda w=world: plan_path(*w), repeats)
        wall, cpu, plan = took.wall, took.cpu, took.result
        if isinstance(plan, Unreachable):
            rows.append({"wall_s": wall, "cpu_s": cpu, "disks": len(world[2]),
                         "reason": plan.reason})
    med = statistics.median(r["wall_s"] for r in rows)
    print(f"enclosed target: {count} worlds, median {med * 1e3:.2f} ms, "
          f"max {max(r['wall_s'] for r in rows) * 1e3:.2f} ms; e.g. {rows[0]['reason']}",
          flush=True)
    return {"worlds": count, "wall_s_median": med, "wall_s_max": max(r["wall_s"] for r in rows),
            "target_s": TARGET_ENCLOSED, "met": med < TARGET_ENCLOSED, "runs": rows}


def machine() -> dict[str, Any]:
    cpu = cpu_model()
    commit = git_commit(ROOT)
    return {"cpu_model": cpu, "cpu_count": os.cpu_count(), "python": platform.python_version(),
            "numpy": np.__version__, "platform": platform.platform(),
            "loadavg_at_start": list(os.getloadavg()), "git_commit": commit}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer worlds, up to 200 disks")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args()
    info = machine()
    sizes = scaling(args.quick, args.repeats)
    exponent = growth_exponent(sizes, "wall_s_median")
    targets = {q: {"target_s": limit, "median_s": sizes[str(q)]["wall_s_median"],
                   "met": sizes[str(q)]["wall_s_median"] < limit}
               for q, limit in TARGETS.items()}
    print(f"growth exponent (wall, {min(sizes, key=int)}-{max(sizes, key=int)} disks): "
          f"{exponent:.2f}")
    for q, tg in targets.items():
        print(f"target {q} disks < {tg['target_s'] * 1e3:g} ms: "
              f"{'MET' if tg['met'] else 'MISSED'} ({tg['median_s'] * 1e3:.2f} ms)")
    length = lengths(20 if args.quick else 100)
    ring = enclosed(5 if args.quick else 20, args.repeats)
    result = {"machine": info, "quick": args.quick, "sizes": sizes,
              "growth_exponent_wall": exponent,
              "growth_exponent_cpu": growth_exponent(sizes, "cpu_s_median"),
              "targets": {str(q): v for q, v in targets.items()}, "length_vs_grid": length,
              "enclosed_target": ring}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    print(f"wrote {args.out}")
    ok = all(v["met"] for v in targets.values()) and ring["met"]
    return 0 if ok and length["not_longer"] == length["worlds"] else 1


if __name__ == "__main__":
    sys.exit(main())
