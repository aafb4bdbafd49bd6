#!/usr/bin/env python
# SPDX-License-Identifier: Apache-2.0
"""A controller command with the map's obstacles: `runtime.control.ControlPath.command` as
the controller node calls it, once per odom, on Nav2's depot map.

    nice -n 10 python bench/bench_map_command.py [--quick]

The maps are ``../shared/maps`` beside the clone (or LBCS_SHARED_MAPS); without depot it
says so and exits 0. Worlds: the point mass (r 0.2 m) and the TurtleBot-sized car of
`test/support/map_worlds.py` on depot's covering disks (`maps.cover`, one cell of excess),
a planned start/goal pair in free space (`free_start_goal`, seed 1). Poses: the states of
the scenario's own sampled run (the poses the controller meets), each with its action
landmark. Timed: each command alone (thread CPU time: on a shared machine the wall time of
one call mostly measures the other jobs; the wall time is in the results too), the garbage
collector off; p50 and p99 over the poses. Baseline, in the same run: the same commands
with the listed obstacles only (the map's disks left out), reported as the ratio.
Target: p99 < 1 ms. Results: bench/results/map_command.json.
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import json
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from machine_info import cpu_model, git_commit

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "test" / "support"))
from map_worlds import base_for  # noqa: E402  (the acceptance's robots, one copy)

from lbcs_ros.core.jit import ENABLED  # noqa: E402
from lbcs_ros.runtime.control import ControlPath  # noqa: E402
from lbcs_ros.scenario import Scenario, parse_scenario  # noqa: E402
from lbcs_ros.scenario.world_map import free_start_goal  # noqa: E402

MAPS = Path(os.environ.get("LBCS_SHARED_MAPS", ROOT.parent / "shared" / "maps"))
RESULTS = ROOT / "bench" / "results" / "map_command.json"
TARGET_P99_S = 1e-3


def world(model: str, depot: Path) -> Scenario:
    mapping = base_for(model, depot)
    start, goal = free_start_goal(mapping, 1, min_distance=8.0)
    mapping["start"] = [*start, 0.0]
    mapping["target"] = {"position": goal, "radius": 0.1}
    return parse_scenario(mapping, source=str(depot))


def poses(scenario: Scenario, count: int) -> list[tuple[tuple[float, float, float], Any]]:
    """`count` states of the sampled run, spread over it, with their action landmarks."""
    run = scenario.run(mode="sampled", t_final=min(scenario.integration.t_final, 600.0))
    system = scenario.build_system()
    idx = np.linspace(0, len(run) - 1, min(count, len(run))).astype(int)
    out = []
    for i in idx:
        theta = float(run["theta"][i]) if "theta" in run.columns else 0.0
        pose = (float(run["x"][i]), float(run["y"][i]), theta)
        out.append((pose, system.rule.select(pose[0], pose[1])))
    return out


def timed_commands(scenario: Scenario, states: list) -> dict[str, Any]:
    limit = scenario.car.v_max if scenario.car is not None else 1e3
    path = ControlPath(scenario, limit)
    for pose, sub in states[:5]:  # compiled and warm
        path.command(pose, sub, 0.0, 0.0)
    cpu, wall = [], []
    gc.collect()
    gc.disable()
    try:
        for k, (pose, sub) in enumerate(states):
            t = 0.05 * k
            c0, w0 = time.thread_time(), time.perf_counter()
            path.command(pose, sub, t, t)
            w1, c1 = time.perf_counter(), time.thread_time()
            cpu.append(c1 - c0)
            wall.append(w1 - w0)
    finally:
        gc.enable()
    c, w = np.array(cpu), np.array(wall)
    return {"commands": len(states), "obstacles": len(scenario.obstacles),
            "cpu_p50_s": float(np.percentile(c, 50)), "cpu_p99_s": float(np.percentile(c, 99)),
            "wall_p50_s": float(np.percentile(w, 50)), "wall_p99_s": float(np.percentile(w, 99))}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="200 poses, not 2,000")
    args = parser.parse_args()
    depot = MAPS / "depot.yaml"
    if not depot.is_file():
        print(f"bench_map_command: no {depot}: skipped")
        return 0
    if not ENABLED:
        print("bench_map_command: LBCS_JIT=0 times the interpreter", file=sys.stderr)
        return 2
    rows: dict[str, Any] = {}
    for model in ("point_mass", "car"):
        scenario = world(model, depot)
        states = poses(scenario, 200 if args.quick else 2000)
        with_map = timed_commands(scenario, states)
        q = len(scenario.obstacles) - len(scenario.world_map.disks())
        listed = dataclasses.replace(scenario, obstacles=scenario.obstacles[:q], world_map=None,
                                     gains=dataclasses.replace(scenario.gains,
                                                               beta=scenario.gains.beta[:q]))
        without = timed_commands(listed, states)
        rows[model] = {"with_map": with_map, "without_map": without,
                       "p99_ratio": with_map["cpu_p99_s"] / without["cpu_p99_s"],
                       "target_p99_s": TARGET_P99_S,
                       "passed": with_map["cpu_p99_s"] < TARGET_P99_S}
        print(f"{model:11} {with_map['obstacles']} disks: p50 {with_map['cpu_p50_s'] * 1e6:.0f} "
              f"us, p99 {with_map['cpu_p99_s'] * 1e6:.0f} us CPU (wall p99 "
              f"{with_map['wall_p99_s'] * 1e6:.0f} us); without the map p99 "
              f"{without['cpu_p99_s'] * 1e6:.0f} us; ratio {rows[model]['p99_ratio']:.1f}; "
              f"{'PASS' if rows[model]['passed'] else 'MISS'} (< 1 ms)")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({
        "benchmark": "bench_map_command", "commit": git_commit(ROOT), "cpu": cpu_model(),
        "python": platform.python_version(), "load_average": os.getloadavg(),
        "results": rows}, indent=1) + "\n")
    print(f"written {RESULTS.relative_to(ROOT)}")
    return 0 if all(r["passed"] for r in rows.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
