#!/usr/bin/env python
# SPDX-License-Identifier: Apache-2.0
"""A controller command with 20 moving obstacles (issue 20), timed per command.

    python bench/bench_moving.py [--quick]

World: the 15 still disks of an 8.2 world (radius 0.5-1.5 in 30 x 30 m) and 20 moving disks
(radius 0.5-1.0, constant velocities up to 0.7 m/s; half of them round 4-waypoint loops).
Commands: 2,000 from poses in free space at times in [0, 60] s, point mass (velocity up to
2 m/s) and car (eta = 4, v_max = 1); hold 0.2 s, margin 1e-3. One command is what the
controller pays per odometry, each call from Python as the node makes it: the moving
obstacles placed at t (`place_obstacles`), the law's (f, g) of (28)-(29) over all 35 disks
and (27) or (43)/(46), then `moving_guard_scale`. Baseline in the same run: the same command
in the same world with the 20 disks held still (`guard_scale`). Each command is timed alone
(perf_counter, the garbage collector off); the p50, p99 and max are over all of them.
Target: p99 < 1 ms. Results: bench/results/moving.json.

`control_path`: the same through the controller node's command path (`runtime.control.
ControlPath.command` in the worlds of `config/scenarios/example_8_2.yaml` and
`example_9_4.yaml`), 20 moving disks (radius 0.3-1.0, up to 0.7 m/s) put as lbcs/tracks
50 ms before each command (`Movers.put`, timed with it): the movers' rows written into a copy
of the plan's field (`MoverRows`), the pass-on-the-right bias, the law, the acceleration
limits and `moving_guard_scale`. Baseline: the same commands with no mover (the plan's own
command path). Timed as wall time and as the thread's CPU time; the target is held to the
CPU time's p99 (on a shared machine the wall p99 is the scheduler's slice, the baseline's
too: both are in the results).
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from machine_info import cpu_model, git_commit

from lbcs_ros.core.controllers import POINT_MASS_LAW, STEERING_LAW, LawData, control_law
from lbcs_ros.core.guard import guard_scale, moving_guard_scale
from lbcs_ros.core.jit import ENABLED
from lbcs_ros.core.motion import MovingObstacle, motion_data, place_obstacles
from lbcs_ros.core.potentials import (
    BETA,
    HALF_REACH2,
    OX,
    OY,
    REACH,
    FieldData,
    lyapunov_gradient,
)
from lbcs_ros.runtime.control import ControlPath
from lbcs_ros.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results" / "moving.json"
ETA, HOLD, MARGIN, ROBOT = 4.0, 0.2, 1e-3, 0.5
TARGET_P99 = 1e-3


def world(seed: int) -> tuple[np.ndarray, Any]:
    rng = np.random.default_rng(seed)
    moving = []
    for j in range(20):
        r = rng.uniform(0.5, 1.0)
        if j % 2:
            centre = rng.uniform(5.0, 25.0, 2)
            loop = tuple((float(centre[0] + 3 * math.cos(a)), float(centre[1] + 3 * math.sin(a)))
                         for a in np.linspace(0, 2 * math.pi, 5)[:-1])
            moving.append(MovingObstacle(r, waypoints=loop, speed=rng.uniform(0.0, 0.7)))
        else:
            a, s = rng.uniform(-math.pi, math.pi), rng.uniform(0.0, 0.7)
            moving.append(MovingObstacle(r, tuple(rng.uniform(0.0, 30.0, 2)),
                                         (s * math.cos(a), s * math.sin(a))))
    rows = np.zeros((35, 5))
    rows[:15, :2] = rng.uniform(0.0, 30.0, (15, 2))
    reach = np.concatenate([rng.uniform(0.5, 1.5, 15), [o.radius for o in moving]]) + ROBOT
    rows[15:, :2] = [o.start() for o in moving]
    rows[:, REACH], rows[:, HALF_REACH2], rows[:, BETA] = reach, 0.5 * reach ** 2, 0.005
    return rows, motion_data(15, tuple(moving))


def commands(obstacles: np.ndarray, motion: Any, car: bool, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    rows = []
    while len(rows) < n:
        t = rng.uniform(0.0, 60.0)
        place_obstacles(obstacles, motion, t)
        x, y = rng.uniform(0.0, 30.0, 2)
        if (np.hypot(x - obstacles[:, OX], y - obstacles[:, OY]) - obstacles[:, REACH]).min() <= 0:
            continue
        rows.append([t, x, y, rng.uniform(-math.pi, math.pi)])
    return np.array(rows)


def per_command(fn: Any, cmds: np.ndarray, cpu: bool = False) -> np.ndarray:
    """Each call's wall time, or (`cpu`) this thread's CPU time (CLOCK_THREAD_CPUTIME_ID:
    what the command costs, without the time another job held the core)."""
    for c in cmds[:50]:
        fn(c)  # compiled and warm
    clock = time.thread_time if cpu else time.perf_counter
    out = np.empty(len(cmds))
    gc.disable()
    try:
        for i, c in enumerate(cmds):
            t0 = clock()
            fn(c)
            out[i] = clock() - t0
    finally:
        gc.enable()
    return out


def stats(times: np.ndarray) -> dict[str, float]:
    return {"p50_s": float(np.percentile(times, 50)), "p99_s": float(np.percentile(times, 99)),
            "max_s": float(times.max())}


def measure(n: int) -> dict[str, Any]:
    rows: dict[str, Any] = {}
    for car in (False, True):
        obstacles, motion = world(1)
        field = FieldData(25.0, 25.0, 0.05, 0.01, obstacles)
        law = LawData(STEERING_LAW, eta=ETA, v_max=1.0) if car else LawData(POINT_MASS_LAW)
        cmds = commands(obstacles, motion, car, n, 2)
        scales = []

        def moving_cmd(c: np.ndarray, field: FieldData = field, law: LawData = law,
                       motion: Any = motion, car: bool = car,
                       scales: list[float] = scales) -> None:
            place_obstacles(field.obstacles, motion, c[0])
            f, g = lyapunov_gradient(field, 0.0, 0.0, 0.0, c[1], c[2])
            v, w = control_law(law, f, g, c[3])
            scales.append(moving_guard_scale(field.obstacles, motion, c[0], car, ETA, c[1],
                                             c[2], c[3], v, w, HOLD, MARGIN))

        def still_cmd(c: np.ndarray, field: FieldData = field, law: LawData = law,
                      car: bool = car) -> None:
            f, g = lyapunov_gradient(field, 0.0, 0.0, 0.0, c[1], c[2])
            v, w = control_law(law, f, g, c[3])
            guard_scale(field.obstacles, car, ETA, c[1], c[2], c[3], v, w, HOLD, MARGIN)

        moving = per_command(moving_cmd, cmds)
        still = per_command(still_cmd, cmds)
        m, s = stats(moving), stats(still)
        key = "car" if car else "point_mass"
        rows[key] = {"commands": n, "moving": m, "still_baseline": s,
                     "p99_over_still": m["p99_s"] / s["p99_s"],
                     "scaled": int(np.count_nonzero(np.array(scales[-n:]) < 1.0)),
                     "target_p99_s": TARGET_P99, "passed": m["p99_s"] < TARGET_P99}
    return rows


def control_path(n: int) -> dict[str, Any]:
    rows: dict[str, Any] = {}
    for name in ("example_8_2", "example_9_4"):
        scenario = load_scenario(ROOT / "config" / "scenarios" / f"{name}.yaml")
        rng = np.random.default_rng(3)
        still = scenario.field().data.obstacles
        cases = []
        while len(cases) < n:
            x, y = rng.uniform(0.0, 30.0, 2)
            if (np.hypot(x - still[:, OX], y - still[:, OY]) - still[:, REACH]).min() <= 0.5:
                continue
            disks = np.column_stack([rng.uniform(0.0, 30.0, (20, 2)), rng.uniform(0.3, 1.0, 20),
                                     rng.uniform(-0.5, 0.5, (20, 2))])
            cases.append((float(rng.uniform(0.0, 60.0)), (float(x), float(y),
                                                          float(rng.uniform(-3.0, 3.0))),
                          disks))
        cases.sort(key=lambda c: c[0])  # odometry comes in order
        limit = scenario.car.v_max if scenario.car is not None else 3.0
        times = {}
        for with_movers in (True, False):
            path = ControlPath(scenario, limit)
            subs = [path.system.select(pose) for _, pose, _ in cases]

            def one(i: int, path: ControlPath = path, subs: list = subs, cases: list = cases,
                    with_movers: bool = with_movers) -> None:
                t, pose, disks = cases[int(i)]
                if with_movers:
                    path.movers.put("tracks", t - 0.05, disks)
                path.command(pose, subs[int(i)], t, t)

            times[with_movers] = per_command(one, np.arange(n))
            times[with_movers, "cpu"] = per_command(one, np.arange(n), cpu=True)
        m, s = stats(times[True]), stats(times[False])
        mc, sc = stats(times[True, "cpu"]), stats(times[False, "cpu"])
        rows[name] = {"commands": n, "moving": m, "no_movers_baseline": s,
                      "moving_cpu": mc, "no_movers_baseline_cpu": sc,
                      "p99_over_no_movers": m["p99_s"] / s["p99_s"],
                      "cpu_p99_over_no_movers": mc["p99_s"] / sc["p99_s"],
                      "target_p99_s": TARGET_P99, "passed": mc["p99_s"] < TARGET_P99}
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="500 commands, not 2,000")
    args = parser.parse_args()
    if not ENABLED:
        print("bench_moving: LBCS_JIT=0 times the interpreter", file=sys.stderr)
        return 2
    rows = measure(500 if args.quick else 2000)
    through = control_path(500 if args.quick else 2000)
    for key, r in through.items():
        print(f"ControlPath {key}: cpu p50 {r['moving_cpu']['p50_s'] * 1e6:6.1f}us  p99 "
              f"{r['moving_cpu']['p99_s'] * 1e6:6.1f}us (no movers: p99 "
              f"{r['no_movers_baseline_cpu']['p99_s'] * 1e6:6.1f}us, ratio "
              f"{r['cpu_p99_over_no_movers']:.2f}); wall p50 "
              f"{r['moving']['p50_s'] * 1e6:6.1f}us p99 {r['moving']['p99_s'] * 1e6:7.1f}us "
              f"(no movers {r['no_movers_baseline']['p99_s'] * 1e6:7.1f}us)  "
              f"{'PASS' if r['passed'] else 'MISS'}")
    for key, r in rows.items():
        print(f"{key:11} p50 {r['moving']['p50_s'] * 1e6:7.1f}us  p99 "
              f"{r['moving']['p99_s'] * 1e6:7.1f}us  max {r['moving']['max_s'] * 1e6:7.1f}us"
              f"  (still: p99 {r['still_baseline']['p99_s'] * 1e6:6.1f}us, ratio "
              f"{r['p99_over_still']:.2f})  {'PASS' if r['passed'] else 'MISS'}")
    RESULTS.write_text(json.dumps({
        "benchmark": "bench_moving", "commit": git_commit(ROOT), "cpu": cpu_model(),
        "python": platform.python_version(), "hold_s": HOLD, "margin_m": MARGIN,
        "results": rows, "control_path": through}, indent=1) + "\n")
    print(f"written {RESULTS.relative_to(ROOT)}")
    return 0 if all(r["passed"] for r in [*rows.values(), *through.values()]) else 1


if __name__ == "__main__":
    sys.exit(main())
