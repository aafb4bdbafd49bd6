# SPDX-License-Identifier: Apache-2.0
"""Benchmark: planned landmarks on sweep worlds, L_p within active intervals, driven length.

    python bench/bench_planned.py [--worlds 100]

1. For the first `--worlds` worlds of config/sweeps/planned_9_4.yaml and planned_8_2.yaml,
   each run in paper mode (fixed-step RK4, no step rejected): the status, and every step
   where L_p rose within an active interval of subsystem p (a rise larger than 1e-12 of
   |L_p|, the rounding of one evaluation), listed with world, time and size.
2. From the committed full sweeps (bench/results/sweeps/planned_*.csv, `lbcs sweep`): the
   driven path length over the planned one (median, max, over the reached runs), the
   replans, and for 9.4 the largest steering angle against phi_max (47).

Writes bench/results/planned.json and prints a table.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import platform
import statistics
import subprocess
import time
from pathlib import Path
from typing import Any

import numpy as np

from lbcs_ros.core.record import Run
from lbcs_ros.scenario import parse_scenario
from lbcs_ros.sweep import load_spec

ROOT = Path(__file__).resolve().parents[1]
SPECS = ("planned_9_4", "planned_8_2")
RISE = 1e-12  # relative to |L_p|


def lp_rises(run: Run) -> list[tuple[float, int, float]]:
    """(t, p, relative rise) wherever L_p rose within an active interval of p."""
    p = run["subsystem"]
    lyap = run["lyapunov"]
    same = p[1:] == p[:-1]
    rise = np.diff(lyap)
    bad = np.flatnonzero(same & (rise > RISE * np.abs(lyap[:-1])))
    return [(float(run["t"][i + 1]), int(p[i]), float(rise[i] / abs(lyap[i]))) for i in bad]


def paper_mode(name: str, worlds: int) -> dict[str, Any]:
    spec = load_spec(ROOT / "config" / "sweeps" / f"{name}.yaml")
    statuses: dict[str, int] = {}
    exceptions = []
    switches = 0
    t0 = time.perf_counter()
    for i in range(worlds):
        run = parse_scenario(spec.task(i, 0).scenario).run(mode="paper")
        statuses[run.status] = statuses.get(run.status, 0) + 1
        switches += int(np.count_nonzero(np.diff(run["subsystem"])))
        exceptions += [{"world": i, "t": t, "p": p, "relative_rise": r}
                       for t, p, r in lp_rises(run)]
    return {"worlds": worlds, "mode": "paper", "statuses": statuses, "switches": switches,
            "lp_rises": exceptions, "seconds": time.perf_counter() - t0}


def sweep_rows(name: str) -> dict[str, Any] | None:
    path = ROOT / "bench" / "results" / "sweeps" / f"{name}.csv"
    if not path.exists():
        return None
    with path.open(newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    reached = [r for r in rows if r["status"] == "reached"]
    ratio = [float(r["path_length"]) / float(r["plan_length"]) for r in reached
             if r["plan_length"] and float(r["plan_length"]) > 0]
    steer = [float(r["max_steering_angle"]) for r in rows if r["max_steering_angle"]]
    steer = [s for s in steer if math.isfinite(s)]
    return {
        "rows": len(rows), "reached": len(reached),
        "statuses": {s: sum(r["status"] == s for r in rows) for s in {r["status"] for r in rows}},
        "replans": sum(int(r["replans"] or 0) for r in rows),
        "replanned_runs": sum(int(r["replans"] or 0) > 0 for r in rows),
        "driven_over_planned": {"median": statistics.median(ratio), "max": max(ratio),
                                "min": min(ratio)} if ratio else None,
        "max_steering_angle": max(steer) if steer else None,
        "collisions": sum(r["status"] == "collision" for r in rows),
        "closest_approach_min": min(float(r["closest_approach"]) for r in rows),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--worlds", type=int, default=100)
    args = parser.parse_args()
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                            capture_output=True, text=True).stdout.strip()
    out: dict[str, Any] = {"commit": commit, "machine": platform.processor() or
                           platform.machine(), "python": platform.python_version()}
    for name in SPECS:
        out[name] = {"paper_mode": paper_mode(name, args.worlds), "sweep": sweep_rows(name)}
        pm = out[name]["paper_mode"]
        print(f"{name}: {args.worlds} worlds in paper mode: {pm['statuses']}, "
              f"{pm['switches']} switches, L_p rose within an interval "
              f"{len(pm['lp_rises'])} times ({pm['seconds']:.1f} s)")
        sw = out[name]["sweep"]
        if sw is not None:
            ratio = sw["driven_over_planned"]
            steer = sw["max_steering_angle"]
            print(f"  full sweep: {sw['reached']} of {sw['rows']} reached, {sw['collisions']} "
                  f"collisions (closest approach {sw['closest_approach_min']:.3g}), "
                  f"{sw['replans']} replans in {sw['replanned_runs']} runs; driven / planned "
                  f"length: median {ratio['median']:.4f}, max {ratio['max']:.4f}" +
                  (f"; max steering angle {steer!r} (phi_max {math.atan(2.0)!r})"
                   if steer is not None else ""))
    path = ROOT / "bench" / "results" / "planned.json"
    path.write_text(json.dumps(out, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {path.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
