#!/usr/bin/env python
# SPDX-License-Identifier: Apache-2.0
"""The maps issue's acceptance run: random start/goal pairs on Nav2's real maps.

Run as ``python bench/maps_acceptance.py [--pairs 200] [--maps tb3_sandbox depot]
[--models point_mass car] [--modes safe sampled]``; needs ``../shared/maps`` beside the
clone (its README says what the maps are). Writes ``bench/results/maps_acceptance.json``,
one entry per map and model (a run of some of them keeps the others' entries).

Per pair (test/support/map_worlds.py): drawn uniformly among the cells at least r + excess +
1 mm from every blocked cell (seed 0), 1 m apart or more; the flood fill of the map's cells
says whether they are connected; planned (the planner's "unreachable" ends the pair before
any motion); run in each mode; the motion between recorded states is checked against the
map's cells. Acceptance: reached / connected >= 0.99, 0 collisions, and every pair the
flood fill separates is unreachable.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path
from typing import Any

from machine_info import cpu_model, git_commit

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "test" / "support"))
from map_worlds import SHARED_MAPS, evaluate  # noqa: E402 - the tests' own harness

RESULTS = ROOT / "bench" / "results" / "maps_acceptance.json"


def compact(result: dict[str, Any]) -> dict[str, Any]:
    """The result with only the rows worth reading: pairs separated, unplanned or not
    reached in some mode (the summary counts all of them)."""
    modes = result["modes"]
    keep = [r for r in result["rows"] if not r["connected"] or not r["planned"]
            or any(not r[m]["reached"] for m in modes)]
    return {**result, "rows": keep}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--maps", nargs="+", default=["tb3_sandbox", "depot"])
    parser.add_argument("--models", nargs="+", default=["point_mass", "car"])
    parser.add_argument("--modes", nargs="+", default=["safe", "sampled"])
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args()
    if not SHARED_MAPS.is_dir():
        print(f"no maps: {SHARED_MAPS} is absent", file=sys.stderr)
        return 2
    results = json.loads(args.out.read_text()) if args.out.exists() else {}
    results["machine"] = {"cpu": cpu_model(), "python": platform.python_version(),
                          "commit": git_commit(ROOT)}
    entries = results.setdefault("runs", {})
    for name in args.maps:
        for model in args.models:
            t0, c0 = time.perf_counter(), time.process_time()
            res = evaluate(model, SHARED_MAPS / f"{name}.yaml", args.pairs, args.seed,
                           tuple(args.modes))
            res["wall_s"] = time.perf_counter() - t0
            res["cpu_s"] = time.process_time() - c0
            entries[f"{name}/{model}"] = compact(res)
            print(name, model, json.dumps(res["summary"]), flush=True)
            args.out.parent.mkdir(parents=True, exist_ok=True)
            args.out.write_text(json.dumps(results, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
