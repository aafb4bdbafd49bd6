#!/usr/bin/env python
# SPDX-License-Identifier: Apache-2.0
"""Map benchmark: map_server file -> obstacle disks -> planned path, on Nav2's depot map.

Run as ``python bench/bench_maps.py [--pairs 20] [--baseline-pairs 3]``; needs
``../shared/maps`` beside the clone (or LBCS_SHARED_MAPS); writes ``bench/results/maps.json``.

- pipeline: per pair, `read_map` (YAML + PGM), `cover_disks` (one cell of excess: the
  scenario default) and `plan_path` for the point mass (r = 0.2 m, margin 0.05 m), from
  random free start/goal pairs (seed 0, as bench/maps_acceptance.py draws them); process
  CPU time and wall time, median over the pairs. Target (the issue's): < 0.5 s.
- baseline in the same run: the same pipeline with the planner as it was before this
  change (`lbcs_ros/planning/paths.py` of the main branch's first commit with maps, read
  with ``git show`` and imported as its own module), on the first `--baseline-pairs` pairs.
  The ratio is baseline CPU time over pipeline CPU time on those pairs (wall time on this
  shared machine swings with the load; CPU time less).
- also the cover's disk count and time for half a cell, one cell and two cells of excess,
  and the tb3_sandbox map's pipeline.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from machine_info import cpu_model, git_commit
from timing import timed

from lbcs_ros.maps import Reach, cover_disks, draw_pairs, read_map
from lbcs_ros.planning.paths import PlannedPath, plan_path

ROOT = Path(__file__).resolve().parents[1]
MAPS = Path(os.environ.get("LBCS_SHARED_MAPS", ROOT.parent / "shared" / "maps"))
RESULTS = ROOT / "bench" / "results" / "maps.json"
BASELINE_COMMIT = "77cfd4a"  # main before the maps layer: the planner without its changes
RADIUS, MARGIN, TARGET_S = 0.2, 0.05, 0.5


def once(fn: Callable[[], Any]) -> tuple[float, float, Any]:
    """Wall and CPU seconds of one call (`timing.timed`) and its result."""
    t = timed(fn, 1)
    return t.wall, t.cpu, t.result


def old_planner() -> Callable[..., Any]:
    source = subprocess.run(["git", "-C", str(ROOT), "show",
                             f"{BASELINE_COMMIT}:lbcs_ros/planning/paths.py"],
                            check=True, capture_output=True, text=True).stdout
    folder = Path(tempfile.mkdtemp())
    path = folder / "paths_before_maps.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location("paths_before_maps", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module.plan_path  # type: ignore[no-any-return]


def pipeline(yaml_file: Path, s: np.ndarray, g: np.ndarray, planner: Callable[..., Any]) -> Any:
    grid = read_map(yaml_file)
    disks = cover_disks(grid).disks
    return planner(s, g, disks, RADIUS, MARGIN)


def pairs(yaml_file: Path, count: int) -> tuple[np.ndarray, np.ndarray]:
    grid = read_map(yaml_file)
    cover = cover_disks(grid)
    reach = Reach.of(grid, RADIUS)
    return draw_pairs(reach, count, RADIUS + cover.excess + 1e-3, np.random.default_rng(0))


def run_map(name: str, count: int, baseline: int, old: Callable[..., Any] | None
            ) -> dict[str, Any]:
    yaml_file = MAPS / f"{name}.yaml"
    starts, goals = pairs(yaml_file, count)
    pipeline(yaml_file, starts[0], goals[0], plan_path)  # compile and cache the kernels
    rows = []
    for k, (s, g) in enumerate(zip(starts, goals, strict=True)):
        wall, cpu, plan = once(lambda s=s, g=g: pipeline(yaml_file, s, g, plan_path))
        row: dict[str, Any] = {"pair": k, "wall_s": wall, "cpu_s": cpu,
                               "planned": isinstance(plan, PlannedPath),
                               "length": plan.length if isinstance(plan, PlannedPath) else None}
        if old is not None and k < baseline:
            bw, bc, before = once(lambda s=s, g=g: pipeline(yaml_file, s, g, old))
            row.update(baseline_wall_s=bw, baseline_cpu_s=bc,
                       baseline_length=getattr(before, "length", None))
        rows.append(row)
        print(f"{name} pair {k}: {cpu:.3f} s CPU, {wall:.3f} s wall"
              + (f"; before: {row['baseline_cpu_s']:.3f} s CPU" if "baseline_cpu_s" in row
                 else ""), flush=True)
    out: dict[str, Any] = {
        "pairs": count, "cpu_s_median": statistics.median(r["cpu_s"] for r in rows),
        "wall_s_median": statistics.median(r["wall_s"] for r in rows),
        "cpu_s_max": max(r["cpu_s"] for r in rows), "target_s": TARGET_S, "rows": rows}
    out["met_cpu"] = out["cpu_s_median"] < TARGET_S
    base = [r for r in rows if "baseline_cpu_s" in r]
    if base:
        out["baseline_cpu_s_median"] = statistics.median(r["baseline_cpu_s"] for r in base)
        out["speedup_cpu"] = statistics.median(r["baseline_cpu_s"] / r["cpu_s"] for r in base)
        out["same_length"] = all((r["baseline_length"] is None and r["length"] is None) or (
            r["length"] is not None and r["baseline_length"] is not None
            and abs(r["length"] - r["baseline_length"]) < 1e-6) for r in base)
    return out


def cover_sizes(name: str) -> dict[str, Any]:
    grid = read_map(MAPS / f"{name}.yaml")
    out = {}
    for cells in (0.5, 1.0, 2.0):
        wall, cpu, cover = once(lambda c=cells: cover_disks(grid, excess=c * grid.resolution))
        out[str(cells)] = {"disks": len(cover.disks), "blocked_cells": cover.cells,
                           "cpu_s": cpu, "wall_s": wall}
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=20)
    parser.add_argument("--baseline-pairs", type=int, default=3)
    args = parser.parse_args()
    if not MAPS.is_dir():
        print(f"no maps: {MAPS} is absent", file=sys.stderr)
        return 2
    old = old_planner() if args.baseline_pairs > 0 else None
    results: dict[str, Any] = {
        "machine": {"cpu_model": cpu_model(), "cpu_count": os.cpu_count(),
                    "python": platform.python_version(), "numpy": np.__version__,
                    "commit": git_commit(ROOT), "load_average": os.getloadavg()},
        "depot": run_map("depot", args.pairs, args.baseline_pairs, old),
        "tb3_sandbox": run_map("tb3_sandbox", args.pairs, 0, None),
        "cover": {name: cover_sizes(name) for name in ("depot", "tb3_sandbox")},
    }
    results["machine"]["load_average_after"] = os.getloadavg()
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=1) + "\n")
    d = results["depot"]
    print(f"depot: median {d['cpu_s_median']:.3f} s CPU ({d['wall_s_median']:.3f} s wall), "
          f"target {TARGET_S} s: {'met' if d['met_cpu'] else 'NOT met'}; before: "
          f"{d.get('baseline_cpu_s_median', float('nan')):.3f} s CPU, "
          f"{d.get('speedup_cpu', float('nan')):.1f}x", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
