#!/usr/bin/env python
# SPDX-License-Identifier: Apache-2.0
"""Benchmark: `lbcs sweep` on paper_9_4's worlds x 3 gain sets, today's code against the
code before issue 10, in the same run.

    python bench/bench_sweep_speedup.py [--spec gains_9_4] [--base-commit SHA]
                                        [--old-worlds 50] [--workers 2] [--no-full]

`gains_9_4.yaml` is paper_9_4's 1,000 worlds (the same seeds and headings) with 3 gain sets
(lambda 0.025, 0.05, 0.1), safe mode: 3,000 runs. The old path is the package at
`--base-commit` (default: the commit issue 10's branches started from), taken from git
history with `git archive` into a temporary folder and run there with PYTHONPATH pointing
at it, in this same interpreter and venv: `python -m lbcs_ros.cli.sweep SPEC --limit-worlds
50`. Then this checkout's code warms its kernel cache (`lbcs warm`, as
after installing; timed apart), runs the same 50 worlds (its rows must match the old ones:
status, steps and time of every run) and the full spec. Every wall time is from the start
of the CLI process to its exit (imports and compilation included, as a user sees it).

The figure is the time per run: old (50 worlds) over new (the full sweep); the target is
>= 25. Writes bench/results/sweep_speedup.json; the CSVs stay in a temporary folder.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from machine_info import cpu_model, git_commit

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results" / "sweep_speedup.json"
# `git merge-base core-bench main` when issue 10's work began: the core before the rewrite.
BASE_COMMIT = "ca2544edc8441344233a4f7d290bbfe52a241134"
TARGET = 25.0


def sweep(tree: Path, spec: str, out: Path, workers: int, limit: int | None) -> dict[str, Any]:
    """Run `lbcs sweep` of `tree`'s package on `tree`'s spec; wall time and its own report."""
    cmd = [sys.executable, "-m", "lbcs_ros.cli.sweep", str(tree / "config" / "sweeps" /
                                                           f"{spec}.yaml"),
           "--out", str(out), "--workers", str(workers), "--restart", "--no-progress"]
    if limit is not None:
        cmd += ["--limit-worlds", str(limit)]
    env = {**os.environ, "PYTHONPATH": str(tree)}
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    rows = read_rows(out)
    return {"command": " ".join(cmd[1:]), "pythonpath": str(tree), "wall_s": wall,
            "runs": len(rows), "s_per_run": wall / len(rows),
            "load_average_after": os.getloadavg(),
            "cli_report": proc.stderr.strip().splitlines()[-1], "rows": rows}


def read_rows(path: Path) -> dict[tuple[str, str], dict[str, str]]:
    with path.open(newline="") as f:
        return {(r["world"], r["gains"]): r for r in csv.DictReader(f)}


def compare_rows(old: dict, new: dict) -> dict[str, Any]:
    """Runs whose status, steps or time differ between the old and the new code."""
    differ = [f"world {k[0]} gains {k[1]}: {o['status']} {o['steps']} steps {o['time']} s -> "
              f"{new[k]['status']} {new[k]['steps']} steps {new[k]['time']} s"
              for k, o in sorted(old.items(), key=lambda kv: (int(kv[0][0]), int(kv[0][1])))
              if k not in new or any(o[c] != new[k][c] for c in ("status", "steps", "time"))]
    statuses: dict[str, int] = {}
    for r in new.values():
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    return {"runs": len(old), "differing": len(differ), "first_differences": differ[:10],
            "statuses_new": statuses}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--spec", default="gains_9_4")
    ap.add_argument("--base-commit", default=BASE_COMMIT)
    ap.add_argument("--old-worlds", type=int, default=50)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--no-full", action="store_true", help="skip the full sweep (a dry run)")
    ap.add_argument("--new-tree", type=Path, default=ROOT,
                    help="the new code's tree (lbcs_ros/ and config/); default this checkout")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="lbcs_sweep_speedup_") as tmp:
        old_tree = Path(tmp) / "old"
        old_tree.mkdir()
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.base_commit,
                                  "lbcs_ros", "config"], check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(old_tree)], input=archive, check=True)
        print(f"old: {args.base_commit[:10]} ({args.old_worlds} worlds) ...", flush=True)
        old = sweep(old_tree, args.spec, Path(tmp) / "old.csv", args.workers, args.old_worlds)
        print(f"  {old['runs']} runs in {old['wall_s']:.1f} s", flush=True)
        new_tree = args.new_tree.resolve()
        # Compile (or load) the kernels once, as after installing, so the timed sweeps load
        # them from the cache like every later sweep does.
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "lbcs_ros.cli.main", "warm"], cwd=new_tree,
                       check=True, env={**os.environ, "PYTHONPATH": str(new_tree)},
                       capture_output=True)
        warm_s = time.perf_counter() - t0
        print(f"new: {new_tree} ({args.old_worlds} worlds) ...", flush=True)
        subset = sweep(new_tree, args.spec, Path(tmp) / "new_subset.csv", args.workers,
                       args.old_worlds)
        print(f"  {subset['runs']} runs in {subset['wall_s']:.1f} s", flush=True)
        full = None
        if not args.no_full:
            print("new: the full sweep ...", flush=True)
            full = sweep(new_tree, args.spec, Path(tmp) / "new_full.csv", args.workers, None)
            print(f"  {full['runs']} runs in {full['wall_s']:.1f} s", flush=True)
    agreement = compare_rows(old.pop("rows"), subset.pop("rows"))
    if full is not None:
        full.pop("rows")
    speedup_subset = old["s_per_run"] / subset["s_per_run"]
    speedup = old["s_per_run"] / full["s_per_run"] if full is not None else None
    result = {
        "spec": args.spec, "base_commit": args.base_commit,
        "commit": git_commit(args.new_tree), "new_tree": str(args.new_tree),
        "workers": args.workers, "warm_kernels_s": warm_s,
        "old_subset": old, "new_subset": subset, "new_full": full,
        "rows_old_vs_new_subset": agreement,
        "speedup_per_run_old_subset_vs_new_full": speedup,
        "speedup_per_run_same_subset": speedup_subset, "target": TARGET,
        "machine": {"cpu": cpu_model(), "cores": os.cpu_count(),
                    "load_average_at_end": os.getloadavg()},
    }
    RESULTS.write_text(json.dumps(result, indent=1) + "\n")
    def line(what: str, r: dict[str, Any]) -> str:
        return (f"{what:32s} {r['wall_s']:8.1f} s wall ({1e3 * r['s_per_run']:7.1f} ms/run), "
                f"load average {r['load_average_after'][0]:.1f} at its end")

    print(line(f"old code, {old['runs']} runs:", old))
    print(line(f"new code, the same {subset['runs']} runs:", subset) + f"  x{speedup_subset:.1f}")
    if full is not None:
        verdict = "PASS" if speedup >= TARGET else "MISS"
        print(line(f"new code, full sweep, {full['runs']} runs:", full))
        print(f"per run, old subset / new full sweep: x{speedup:.1f} (target >= "
              f"{TARGET:g}: {verdict})")
    print(f"rows old vs new on the subset: {agreement['differing']} of {agreement['runs']} "
          "differ in status, steps or time")
    for line in agreement["first_differences"]:
        print(f"  {line}")
    print(f"written to {RESULTS}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
