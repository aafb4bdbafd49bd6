#!/usr/bin/env python
# SPDX-License-Identifier: Apache-2.0
"""The held-command guard's cost per command (`lbcs_ros.core.guard.guard_scale`).

    python bench/bench_guard.py [--quick]

Worlds: 15 disks (the 8.2 worlds: radius 0.5-1.5 in 30 x 30 m) and 1,000 disks (radius
0.3-1.0 in 100 x 100 m, a map's density). Commands: 2,000 per world and model, each from a
pose in free space, the car's (v, w) with |v| <= 1 and |w| <= 2 v / eta (eta = 4), the
point mass's velocity up to 2 m/s; hold 0.2 s (dt 0.1 s plus one step of latency), margin
1e-3. Timed per command:

- `guard_scale` in a compiled loop over the commands (what `--mode sampled` pays);
- the same called from Python once per command (what the controller node pays; the call
  into numba is most of it);
- baseline, in the same run: one unguarded command, the law's (f, g) of (28)-(29) over the
  same disks and (43)/(46) or (27) (`gradient_from_sums`, `control_law`), in a compiled loop.

Targets: 2 us per command with 15 disks, 20 us with 1,000 (compiled loop). Every figure is
the median of repeats, the garbage collector off. Results: bench/results/guard.json.
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import platform
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from machine_info import cpu_model, git_commit

from lbcs_ros.core.controllers import POINT_MASS_LAW, STEERING_LAW, LawData, control_law
from lbcs_ros.core.guard import guard_scale
from lbcs_ros.core.jit import ENABLED, jit
from lbcs_ros.core.potentials import (
    BETA,
    HALF_REACH2,
    OX,
    OY,
    REACH,
    FieldData,
    barrier_sums,
    gradient_from_sums,
)

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results" / "guard.json"
ETA, HOLD, MARGIN, ROBOT = 4.0, 0.2, 1e-3, 0.5
TARGETS = {15: 2e-6, 1000: 20e-6}  # seconds per command, compiled loop


@jit
def guard_loop(obstacles: np.ndarray, car: bool, commands: np.ndarray) -> float:
    """guard_scale of every command [x, y, theta, v, w]; the sum keeps the work."""
    total = 0.0
    for i in range(commands.shape[0]):
        c = commands[i]
        total += guard_scale(obstacles, car, ETA, c[0], c[1], c[2], c[3], c[4], HOLD, MARGIN)
    return total


@jit
def command_loop(field: FieldData, law: LawData, commands: np.ndarray) -> float:
    """One unguarded command per row: (f, g) of (28)-(29) and the law (baseline)."""
    total = 0.0
    for i in range(commands.shape[0]):
        c = commands[i]
        _, inverse_sum, sum_x, sum_y = barrier_sums(field, c[0], c[1])
        f, g = gradient_from_sums(field, 0.0, 0.0, 0.0, c[0], c[1], inverse_sum, sum_x, sum_y)
        v, w = control_law(law, f, g, c[2])
        total += v + w
    return total


def world(count: int, seed: int) -> np.ndarray:
    """FieldData.obstacles of `count` random disks (reach = radius + the robot's)."""
    rng = np.random.default_rng(seed)
    side, (lo, hi) = (30.0, (0.5, 1.5)) if count <= 15 else (100.0, (0.3, 1.0))
    out = np.zeros((count, 5))
    out[:, OX], out[:, OY] = rng.uniform(0.0, side, count), rng.uniform(0.0, side, count)
    out[:, REACH] = rng.uniform(lo, hi, count) + ROBOT
    out[:, HALF_REACH2], out[:, BETA] = 0.5 * out[:, REACH] ** 2, 1e-3
    return out


def commands(obstacles: np.ndarray, car: bool, n: int, seed: int) -> np.ndarray:
    """n commands [x, y, theta, v, w] from poses outside every disk."""
    rng = np.random.default_rng(seed)
    side = 30.0 if len(obstacles) <= 15 else 100.0
    rows: list[list[float]] = []
    while len(rows) < n:
        x, y = rng.uniform(0.0, side, 2)
        gap = np.hypot(x - obstacles[:, OX], y - obstacles[:, OY]) - obstacles[:, REACH]
        if gap.min() <= 0.0:
            continue
        if car:
            v = rng.uniform(-1.0, 1.0)
            w = rng.uniform(-1.0, 1.0) * 2.0 * abs(v) / ETA
        else:
            v, w = rng.uniform(-2.0, 2.0, 2)
        rows.append([x, y, rng.uniform(-math.pi, math.pi), v, w])
    return np.array(rows)


def timed(fn: Callable[[], object], repeats: int) -> list[float]:
    fn()  # compiled and warm
    gc.disable()
    try:
        out = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            fn()
            out.append(time.perf_counter() - t0)
        return out
    finally:
        gc.enable()


def measure(repeats: int, n: int) -> dict[str, Any]:
    rows: dict[str, Any] = {}
    for count in (15, 1000):
        obstacles = world(count, 1)
        field = FieldData(25.0, 25.0, 0.05, 0.0, obstacles)
        for car in (False, True):
            cmds = commands(obstacles, car, n, 2)
            law = (LawData(STEERING_LAW, eta=ETA, v_max=1.0) if car
                   else LawData(POINT_MASS_LAW))
            scales = np.array([guard_scale(obstacles, car, ETA, *c, HOLD, MARGIN)
                               for c in cmds])

            def from_python(cmds: np.ndarray = cmds, obstacles: np.ndarray = obstacles,
                            car: bool = car) -> None:
                for c in cmds:
                    guard_scale(obstacles, car, ETA, c[0], c[1], c[2], c[3], c[4], HOLD,
                                MARGIN)

            guard = timed(lambda o=obstacles, c=cmds, k=car: guard_loop(o, k, c), repeats)
            base = timed(lambda f=field, w=law, c=cmds: command_loop(f, w, c), repeats)
            python = timed(from_python, max(3, repeats // 5))
            per = statistics.median(guard) / n
            rows[f"{count}_disks/{'car' if car else 'point_mass'}"] = {
                "disks": count, "model": "car" if car else "point_mass", "commands": n,
                "guard_s_per_command": per,
                "guard_from_python_s_per_command": statistics.median(python) / n,
                "unguarded_command_s_per_command": statistics.median(base) / n,
                "guard_over_unguarded_command": per / (statistics.median(base) / n),
                "target_s_per_command": TARGETS[count],
                "passed": per <= TARGETS[count],
                "scaled": int(np.count_nonzero(scales < 1.0)),
                "raw_guard_s": guard, "raw_unguarded_s": base, "raw_python_s": python,
            }
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    args = parser.parse_args()
    if not ENABLED:
        print("bench_guard: LBCS_JIT=0 times the interpreter, not the guard", file=sys.stderr)
        return 2
    rows = measure(5 if args.quick else 21, 2000)
    print(f"{'case':26} {'guard':>10} {'from Python':>12} {'unguarded':>10} {'ratio':>6}  target")
    for key, r in rows.items():
        print(f"{key:26} {r['guard_s_per_command'] * 1e6:8.3f}us "
              f"{r['guard_from_python_s_per_command'] * 1e6:10.3f}us "
              f"{r['unguarded_command_s_per_command'] * 1e6:8.3f}us "
              f"{r['guard_over_unguarded_command']:6.2f}  "
              f"{r['target_s_per_command'] * 1e6:g}us {'PASS' if r['passed'] else 'MISS'}")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({
        "benchmark": "bench_guard", "commit": git_commit(ROOT), "cpu": cpu_model(),
        "python": platform.python_version(), "hold_s": HOLD, "margin_m": MARGIN,
        "results": rows}, indent=1) + "\n")
    print(f"written {RESULTS.relative_to(ROOT)}")
    return 0 if all(r["passed"] for r in rows.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
