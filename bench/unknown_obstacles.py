#!/usr/bin/env python
# SPDX-License-Identifier: Apache-2.0
"""Acceptance (issue 19): paper_9_4's worlds with half of the disks unknown, found only
through the simulated scan (360 beams, 12 m), closed loop (`runtime.scanned_run`).

    nice -n 10 python bench/unknown_obstacles.py [--worlds 1000] [--first 0] [--jobs 1]

The worlds are config/sweeps/planned_9_4.yaml's (paper_9_4's seeds and headings: the same
1,000 worlds, landmarks planned, steering-feasible car, safe RK4 dt 0.1, t_final 300 s).
In world i, `unknown_world` moves half of the 15 obstacles (7, drawn with seed i) to
`unknown_obstacles`; the first plan knows only the other 8, every later one what the scan
has found too. Counted: statuses, collisions with the true world (all 15 disks, over every
step's motion), the scan-triggered replans (total, per world mean and max), the disks
learnt; every world that is not reached is listed with why. Writes
bench/results/unknown_obstacles.json after every `--save-every` worlds (`"complete"` says
whether all were run; `--resume` runs the worlds not yet in it).
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from machine_info import cpu_model, git_commit

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.runtime.scanned_run import run_scanned
from lbcs_ros.scenario import parse_scenario
from lbcs_ros.scenario.model import Scenario
from lbcs_ros.scenario.unknown import ACCEPTANCE_LIDAR, with_unknown_obstacles
from lbcs_ros.sweep import load_spec

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "config" / "sweeps" / "planned_9_4.yaml"
RESULTS = ROOT / "bench" / "results" / "unknown_obstacles.json"
LIDAR = ACCEPTANCE_LIDAR
TARGET_REACHED = 0.99


def unknown_world(i: int, fraction: float = 0.5) -> Scenario:
    """World i of planned_9_4 with floor(fraction * q) of its disks (drawn with seed i)
    unknown and the lidar on; the landmarks planned among the known ones."""
    return parse_scenario(with_unknown_obstacles(dict(load_spec(SPEC).task(i, 0).scenario),
                                                 fraction, i, LIDAR))


def one(i: int) -> dict[str, Any]:
    t0 = time.process_time()
    try:
        scenario = unknown_world(i)
    except ScenarioError as exc:  # a world that cannot be set up is a result too
        return {"world": i, "status": "refused", "reason": str(exc)}
    run = run_scanned(scenario)
    scan = run.world["scan"]
    out: dict[str, Any] = {"world": i, "status": run.status, "scans": scan["scans"],
                           "replans": scan["replans"], "found": scan["found"],
                           "stall_replans": sum(1 for r in run.world.get("replans", [])
                                                if "cause" not in r),
                           "least_found_clearance": scan["least_found_clearance"],
                           "cpu_s": time.process_time() - t0}
    if run.collision is not None:
        out["collision"] = {"t": run.collision.t, "obstacle": run.collision.obstacle,
                            "unknown": run.collision.obstacle >= len(scenario.obstacles)}
    if run.status != "reached":
        out["failed_replans"] = scan["failed_replans"]
        out["end"] = [float(run["x"][-1]), float(run["y"][-1])]
    return out


def summary(rows: list[dict[str, Any]], wanted: int, seconds: float) -> dict[str, Any]:
    statuses: dict[str, int] = {}
    for r in rows:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    replans = [r.get("replans", 0) for r in rows]
    reached = statuses.get("reached", 0)
    return {
        "spec": "config/sweeps/planned_9_4.yaml (paper_9_4's worlds), half the disks unknown",
        "lidar": LIDAR, "worlds": len(rows), "wanted": wanted, "complete": len(rows) == wanted,
        "statuses": statuses, "reached_fraction": reached / len(rows) if rows else None,
        "target_reached": TARGET_REACHED,
        "collisions": sum(1 for r in rows if "collision" in r),
        "scan_replans": {"total": sum(replans),
                         "mean": statistics.fmean(replans) if replans else None,
                         "max": max(replans) if replans else None,
                         "worlds_with_any": sum(1 for n in replans if n)},
        "stall_replans": sum(r.get("stall_replans", 0) for r in rows),
        "found_disks": {"mean": statistics.fmean(r.get("found", 0) for r in rows) if rows
                        else None},
        "cpu_s_per_world": statistics.fmean(r["cpu_s"] for r in rows if "cpu_s" in r)
        if rows else None,
        "seconds": seconds,
        "not_reached": [r for r in rows if r["status"] != "reached"],
        "least_found_clearance": min((r["least_found_clearance"] for r in rows
                                      if r.get("least_found_clearance") is not None),
                                     default=None),
        "rows": [{k: r[k] for k in ("world", "status", "scans", "replans", "found",
                                    "stall_replans", "least_found_clearance", "cpu_s")
                  if k in r} for r in rows],
        "commit": git_commit(ROOT), "machine": platform.machine(), "cpu": cpu_model(),
        "python": platform.python_version(),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", type=int, default=1000)
    ap.add_argument("--first", type=int, default=0)  # worlds first .. first + worlds - 1
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--save-every", type=int, default=25)
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument("--resume", action="store_true",
                    help="keep the worlds already in --out, run the rest")
    args = ap.parse_args()
    rows: list[dict[str, Any]] = []
    if args.resume and args.out.exists():
        old = json.loads(args.out.read_text())
        failed = {r["world"]: r for r in old["not_reached"]}
        rows = [failed.get(r["world"], r) for r in old["rows"]]
    done = {r["world"] for r in rows}
    worlds = [i for i in range(args.first, args.first + args.worlds) if i not in done]
    t0 = time.perf_counter()

    def save() -> None:
        rows.sort(key=lambda r: r["world"])
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(summary(rows, args.worlds, time.perf_counter() - t0),
                                       indent=1) + "\n")

    with ProcessPoolExecutor(args.jobs) as pool:
        for row in pool.map(one, worlds, chunksize=1):
            rows.append(row)
            if row["status"] != "reached":
                print(json.dumps(row), flush=True)
            if len(rows) % args.save_every == 0:
                save()
                print(f"{len(rows)} worlds, {time.perf_counter() - t0:.0f} s", flush=True)
    save()
    s = summary(rows, args.worlds, time.perf_counter() - t0)
    print(json.dumps({k: s[k] for k in ("worlds", "statuses", "reached_fraction",
                                        "collisions", "scan_replans")}))


if __name__ == "__main__":
    main()
