# SPDX-License-Identifier: Apache-2.0
"""Acceptance of issue 20 (offline, obstacles known exactly): paper_8_2's worlds with 5
disks crossing the robot's way at random constant velocities up to half the robot's speed.

    nice -n 10 python bench/moving_obstacles.py [--worlds N] [--workers 2] [--no-still]

Runs the worlds of config/sweeps/escape_8_2.yaml and paper_8_2.yaml (the same 1,000
worlds; escape on and off) with ``vary.moving_obstacles`` added: 5 disks of radius
U[0.5, 1.0] m crossing the straight way from the start to the target
(`lbcs_ros.scenario.moving.crossing_obstacles`), at speeds U[0, 0.68] m/s. The robot's
speed is the median mean speed (path length / time) of the reached runs of paper_8_2
without them, 1.37 m/s (bench/results/sweeps/paper_8_2.csv), so 0.68 is half of it. With
--still (the default) the same worlds run without the moving disks too, for comparison.
Every struck run is listed with the obstacle's speed and the robot's speed in its last
step. Results: bench/results/moving_obstacles.json (bench/results/moving_obstacles/*.csv).

With --sensed (acceptance 2) each world gets the 360-beam 12 m lidar
(`scenario.unknown.ACCEPTANCE_LIDAR`) and the moving disks are seen only through its
simulated scan and the tracker (`runtime.scanned_run`); the 15 still obstacles stay known
exactly, as in acceptance 1. Results: bench/results/moving_scanned.json. --v-max V bounds
the point mass's speed (the paper's has none: near an action landmark it runs at 50-100
m/s, several metres per 10 Hz scan, into space the last scan did not show).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from lbcs_ros.io.files import read_yaml  # noqa: E402
from lbcs_ros.runtime.scanned_run import run_scanned  # noqa: E402
from lbcs_ros.scenario import parse_scenario  # noqa: E402
from lbcs_ros.scenario.unknown import ACCEPTANCE_LIDAR  # noqa: E402
from lbcs_ros.sweep import parse_spec, run_sweep  # noqa: E402

ROBOT_SPEED = 1.37  # m/s: median path length / time of paper_8_2's reached runs
MOVING = {"count": 5, "speed": [0.0, 0.5 * ROBOT_SPEED], "radius": [0.5, 1.0],
          "robot_speed": ROBOT_SPEED}
OUT = ROOT / "bench" / "results" / "moving_obstacles"


def spec_of(name: str, moving: bool, worlds: int, sensed: bool = False,
            v_max: float = 0.0) -> Any:
    path = ROOT / "config" / "sweeps" / f"{name}.yaml"
    data = read_yaml(path, lambda where, why: RuntimeError(f"{where}: {why}"))
    data["worlds"]["count"] = worlds
    if moving:
        data["vary"]["moving_obstacles"] = dict(MOVING)
    if sensed:
        data.setdefault("overrides", {}).update(
            {f"lidar.{k}": v for k, v in ACCEPTANCE_LIDAR.items()})
    if v_max > 0.0:
        data.setdefault("overrides", {})["v_max"] = v_max
    data["name"] = (f"{name}{'_moving' if moving else ''}{'_scanned' if sensed else ''}"
                    f"{f'_vmax{v_max:g}' if v_max > 0.0 else ''}")
    return parse_spec(data, path.parent, source=str(path))


def struck_details(spec: Any, rows: list[dict[str, str]]) -> list[dict[str, Any]]:
    """For each collision run (struck or the robot's): when, its kind, the obstacle's speed,
    the robot's last speed and gap, and the run's notes (a track's disk: "track")."""
    out = []
    for r in rows:
        if "1" not in (r.get("collisions_struck"), r.get("collisions_robot"), r.get("blocked")):
            continue
        task = spec.task(int(r["world"]), int(r["gains"]))
        scenario = parse_scenario(task.scenario, source=task.source)
        run = run_scanned(scenario)  # the plain run without a lidar
        c = run.collision
        q = len(scenario.obstacles)
        j = c.obstacle - q
        speed = (scenario.moving_obstacles[j].top_speed
                 if 0 <= j < len(scenario.moving_obstacles) and "track" not in run.notes
                 else None)
        v = math.hypot(run["v"][-1], run["w"][-1])
        entry = {"world": int(r["world"]), "kind": c.kind, "t": c.t, "x": c.x, "y": c.y,
                 "moving_obstacle": j, "obstacle_speed": speed,
                 "robot_speed_last_step": v, "notes": dict(run.notes),
                 "distance_to_target": run.summary()["final_distance"]}
        if scenario.lidar is not None and speed is not None:
            entry.update(seen_before(scenario, run, j))
        out.append(entry)
    return out


def seen_before(scenario: Any, run: Any, j: int) -> dict[str, float]:
    """Was moving disk j in the loop's field before the hit? The last row's gap to it
    (true) against its clearance to every disk the loop knew (tracks among them): a known
    clearance far above the true gap says the disk was not tracked there. And how far the
    robot went in the scan period before the hit."""
    m = scenario.moving_obstacles[j]
    t, x, y = (np.asarray(run[k]) for k in ("t", "x", "y"))
    gap = (np.hypot(x - (m.position[0] + m.velocity[0] * t),
                    y - (m.position[1] + m.velocity[1] * t)) - m.radius - scenario.robot_radius)
    n = max(1, round(scenario.lidar.period / scenario.integration.dt))
    path = float(np.hypot(np.diff(x[-n - 1:]), np.diff(y[-n - 1:])).sum())
    return {"true_gap_last_row": float(gap[-1]),
            "known_clearance_last_row": float(np.asarray(run["clearance"])[-1]),
            "robot_travel_last_scan_period": path}


def tally(rows: list[dict[str, str]]) -> dict[str, Any]:
    status = [r["status"] for r in rows]
    valid = [r for r in rows if r["status"] not in ("invalid", "error")]
    n = len(valid)
    reached = status.count("reached")
    return {"rows": len(rows), "n": n, "reached": reached,
            "reached_rate": reached / n if n else math.nan,
            **{s: status.count(s) for s in ("stalled", "collision", "timeout",
                                            "step_underflow", "blocked", "invalid",
                                            "error")},
            "collisions_robot": sum(int(r.get("collisions_robot") or 0) for r in valid),
            "collisions_struck": sum(int(r.get("collisions_struck") or 0) for r in valid)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", type=int, default=1000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--no-still", action="store_true", help="skip the runs without the disks")
    ap.add_argument("--sensed", action="store_true",
                    help="the moving disks seen only through the simulated scan and tracker")
    ap.add_argument("--v-max", type=float, default=0.0,
                    help="the point mass's speed bound (m/s; 0: none, the paper's)")
    ap.add_argument("--specs", nargs="+", default=["escape_8_2", "paper_8_2"])
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--from-csv", action="store_true",
                    help="tally the CSVs already in bench/results/moving_obstacles (no sweep)")
    args = ap.parse_args()
    if args.out is None:
        args.out = ROOT / "bench" / "results" / (
            "moving_scanned.json" if args.sensed else "moving_obstacles.json")
    OUT.mkdir(parents=True, exist_ok=True)
    result: dict[str, Any] = {
        "command": " ".join(["python", "bench/moving_obstacles.py", *sys.argv[1:]]),
        "commit": subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True,
                                 text=True).stdout.strip(),
        "worlds": args.worlds, "moving_obstacles": MOVING,
        **({"lidar": ACCEPTANCE_LIDAR} if args.sensed else {}),
        **({"v_max": args.v_max} if args.v_max > 0.0 else {}), "sweeps": {}}
    for name in args.specs:
        for moving in (True, False) if not args.no_still else (True,):
            spec = spec_of(name, moving, args.worlds, args.sensed, args.v_max)
            csv_path = OUT / f"{spec.name}_{args.worlds}.csv"
            t0 = time.monotonic()
            if not args.from_csv:
                run_sweep(spec, csv_path, workers=args.workers, restart=True, progress=False,
                          log=sys.stderr)
            elif not csv_path.exists():
                continue
            wall = time.monotonic() - t0
            with csv_path.open() as f:
                rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
            entry = {**tally(rows), **({} if args.from_csv else {"wall_s": round(wall, 1)})}
            if moving:
                entry["struck"] = struck_details(spec, rows)
            result["sweeps"][spec.name] = entry
            print(spec.name, {k: v for k, v in entry.items() if k != "struck"}, flush=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    print(f"results in {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
