# SPDX-License-Identifier: Apache-2.0
"""The hard worlds of issue 18 (test/support/hard_worlds.py), every one, in each mode.

    python scripts/hard_worlds.py [--per-family 55] [--modes safe,sampled] [--jobs 1]
    python scripts/hard_worlds.py --stray [--per-family 8]

The first form plans and runs `--per-family` worlds of each family and model (4 families x
2 models: 440 at the default) in each mode and writes bench/results/hard_worlds.json: per
world the flood fill's verdict and per mode the status, whether it was reported unreachable
before moving, the least clearance over the motion between rows (`motion_clearance`), the
plan's margin, the replans, and the stray (the farthest the run got from the planned path).
`--modes` may name `late` too: sampled with each command applied one step late (the
scenario key `integration.delay_steps: 1`, when the package has it).

`--stray` measures the stray against dt, v_max, capture and spacing, one at a time around
dt 0.1 s, v_max 1 m/s, capture 0.5 m, spacing 2 m, on the traversable worlds among the
first `--per-family` of each family, safe mode against sampled mode with the guard off
(what holding a command costs by itself; writes bench/results/hard_worlds_stray.json).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "test" / "support"))

import hard_worlds as hw  # noqa: E402

from lbcs_ros.core.errors import ScenarioError, UnreachableError  # noqa: E402
from lbcs_ros.scenario import parse_scenario  # noqa: E402

RESULTS = ROOT / "bench" / "results"


def path_distance(polyline: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Distance of each (x, y) from the polyline."""
    a, b = polyline[:-1], polyline[1:]
    out = np.full(len(x), np.inf)
    for start in range(0, len(x), 2000):
        px, py = x[start:start + 2000, None], y[start:start + 2000, None]
        ex, ey = (b - a)[None, :, 0], (b - a)[None, :, 1]
        length2 = np.maximum(ex * ex + ey * ey, 1e-300)
        u = np.clip(((px - a[None, :, 0]) * ex + (py - a[None, :, 1]) * ey) / length2, 0.0, 1.0)
        d = np.hypot(px - a[None, :, 0] - u * ex, py - a[None, :, 1] - u * ey)
        out[start:start + 2000] = d.min(axis=1)
    return out


def run_one(world: hw.HardWorld, mode: str, overrides: dict[str, Any] | None = None
            ) -> dict[str, Any]:
    """Plan and run one world in one mode: what the acceptance counts."""
    late = mode == "late"
    mapping = world.mapping("sampled" if late else mode)
    extra = dict(overrides or {})
    if late:
        extra["integration.delay_steps"] = 1
    began = time.perf_counter()
    try:
        scenario = parse_scenario(mapping, extra)
    except UnreachableError as exc:
        return {"status": "unreachable", "reason": str(exc), "seconds":
                time.perf_counter() - began}
    except ScenarioError as exc:
        return {"status": "error", "reason": str(exc)}
    planned = time.perf_counter()
    run = scenario.run()
    done = time.perf_counter()
    x, y, theta = run["x"], run["y"], run["theta"]
    clear = hw.motion_clearance(world.obstacles, world.radius, x, y, theta)
    plan = scenario.landmark_plan
    assert plan is not None
    stray = path_distance(plan.path.polyline(0.05), x, y)
    speed = (np.abs(run["v"]) if world.model == "car" else np.hypot(run["v"], run["w"]))
    return {
        "status": run.status, "t": float(run["t"][-1]),
        "motion_clearance": float(clear.min()) if len(clear) else math.inf,
        "row_clearance": float(np.min(run["clearance"])),
        "margin": plan.margin, "landmarks": len(plan.landmarks),
        "violations": len(plan.violations), "replans": len(run.notes.get("replans", [])),
        "stray": float(stray.max()), "max_speed": float(speed.max()),
        "collision": None if run.collision is None else [run.collision.t, run.collision.obstacle],
        "plan_seconds": planned - began, "run_seconds": done - planned,
    }


def _task(args: tuple[str, str, int, tuple[str, ...], dict[str, Any] | None]) -> dict[str, Any]:
    family, model, index, modes, overrides = args
    world = hw.draw(family, model, index)
    out: dict[str, Any] = {"name": world.name, "family": family, "model": model,
                           "index": index, "verdict": world.verdict, "gaps": list(world.gaps),
                           "redraws": world.redraws, "obstacles": len(world.obstacles)}
    for mode in modes:
        out[mode] = run_one(world, mode, overrides)
    return out


def summary(rows: list[dict[str, Any]], modes: tuple[str, ...]) -> dict[str, Any]:
    """Per mode and model: reached of the traversable, collisions, the untraversable ones."""
    out: dict[str, Any] = {}
    for mode in modes:
        for model in (*hw.MODELS, "all"):
            sel = [r for r in rows if model in ("all", r["model"])]
            trav = [r for r in sel if r["verdict"] == hw.TRAVERSABLE]
            untrav = [r for r in sel if r["verdict"] == hw.UNTRAVERSABLE]
            ran = [r[mode] for r in sel if "motion_clearance" in r[mode]]
            out[f"{mode}/{model}"] = {
                "traversable": len(trav),
                "reached": sum(r[mode]["status"] == "reached" for r in trav),
                "collisions": sum(r["status"] == "collision" or r["motion_clearance"] < 0.0
                                  for r in ran),
                "untraversable": len(untrav),
                "reported_unreachable": sum(r[mode]["status"] == "unreachable" for r in untrav),
                "traversable_reported_unreachable": sum(r[mode]["status"] == "unreachable"
                                                        for r in trav),
                "statuses": {s: sum(r[mode]["status"] == s for r in sel)
                             for s in sorted({r[mode]["status"] for r in sel})},
            }
    return out


def stray_study(per_family: int, jobs: int) -> dict[str, Any]:
    """The stray and the clearance lost against each factor (module doc)."""
    base = {"dt": 0.1, "v_max": 1.0, "capture": 0.5, "spacing": 2.0}
    grid = {"dt": (0.05, 0.1, 0.2), "v_max": (0.5, 1.0, 2.0), "capture": (0.25, 0.5, 1.0),
            "spacing": (1.0, 2.0, 4.0)}
    worlds = [(f, m, i) for m in hw.MODELS for f in hw.FAMILIES for i in range(per_family)]
    traversable = [w for w in worlds if hw.draw(*w).verdict == hw.TRAVERSABLE]
    out: dict[str, Any] = {"base": base, "worlds": len(traversable), "factors": {}}
    for factor, values in grid.items():
        for value in values:
            if value == base[factor] and factor != "dt":
                continue  # the base case is measured once, under dt
            settings = {**base, factor: value}
            rows = []
            for model in hw.MODELS:
                ov = {"integration.dt": settings["dt"], "guard.enabled": False,
                      "planning.capture": settings["capture"],
                      "planning.spacing": settings["spacing"],
                      ("car.v_max" if model == "car" else "v_max"): settings["v_max"]}
                tasks = [(f, m, i, ("safe", "sampled"), ov) for f, m, i in traversable
                         if m == model]
                with ProcessPoolExecutor(jobs) as pool:
                    rows += list(pool.map(_task, tasks))
            key = f"{factor}={value}"
            out["factors"][key] = {}
            for mode in ("safe", "sampled"):
                ran = [r[mode] for r in rows if "stray" in r[mode]]
                lost = [r["margin"] - r["motion_clearance"] for r in ran]
                out["factors"][key][mode] = {
                    "runs": len(ran), "reached": sum(r["status"] == "reached" for r in ran),
                    "collisions": sum(r["status"] == "collision" for r in ran),
                    "stray_max": max(r["stray"] for r in ran),
                    "stray_median": statistics.median(r["stray"] for r in ran),
                    "lost_max": max(lost), "lost_median": statistics.median(lost),
                }
            both = [r for r in rows if "motion_clearance" in r["safe"]
                    and "motion_clearance" in r["sampled"]]
            # What holding each command costs over the continuous loop: clearance lost.
            held = [r["safe"]["motion_clearance"] - r["sampled"]["motion_clearance"]
                    for r in both]
            out["factors"][key]["held_lost_max"] = max(held)
            out["factors"][key]["held_lost_median"] = statistics.median(held)
            print(key, json.dumps(out["factors"][key]), flush=True)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--per-family", type=int, default=55)
    parser.add_argument("--modes", default="safe,sampled")
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--stray", action="store_true")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    began = time.time()
    meta = {"machine": platform.processor() or platform.machine(),
            "python": platform.python_version()}
    if args.stray:
        result = {**meta, **stray_study(args.per_family, args.jobs)}
        path = args.out or RESULTS / "hard_worlds_stray.json"
    else:
        modes = tuple(args.modes.split(","))
        tasks = [(f, m, i, modes, None) for m in hw.MODELS for f in hw.FAMILIES
                 for i in range(args.per_family)]
        with ProcessPoolExecutor(args.jobs) as pool:
            rows = []
            for row in pool.map(_task, tasks):
                rows.append(row)
                print(row["name"], row["verdict"], *(f"{m}:{row[m]['status']}" for m in modes),
                      flush=True)
        result = {**meta, "per_family": args.per_family, "worlds": len(rows),
                  "summary": summary(rows, modes), "rows": rows}
        path = args.out or RESULTS / "hard_worlds.json"
        print(json.dumps(result["summary"], indent=1))
    result["seconds"] = time.time() - began
    result["load_average"] = list(os.getloadavg())
    path.write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
