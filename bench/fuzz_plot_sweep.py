# SPDX-License-Identifier: Apache-2.0
"""Issue 12's acceptance fuzz of `lbcs plot` and `lbcs sweep` at full size.

The CI runs the targets of `test/cli/test_fuzz_plot_sweep.py` with a few dozen to a few hundred
cases (a drawn figure costs 0.1-1 s); this runs them with many more, each in one bounded
child of the one harness (`test/support/fuzzing.py`: < 1 GiB, < 10 s a case, exit 0, 1 or 2, one
stderr line on 2, never a traceback):

- ``plot_target``: run CSVs (7.2, 9.3, 9.4) cut, flipped, with mutated world comments,
  cells and rows, drawn to SVG;
- ``plot_bag_target``: the shipped bags, metadata.yaml and .mcap mutated;
- ``sweep_target``: the shipped sweep specs (or their base) mutated, checked with
  ``--dry-run``.

    python bench/fuzz_plot_sweep.py [--quick]   # writes bench/results/fuzz_plot_sweep.json

Exit 1 if any target found a failing case (the report holds it, shrunk).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "test" / "support"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from fuzzing import run_fuzz  # noqa: E402
from machine_info import cpu_model, git_commit  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results" / "fuzz_plot_sweep.json"
MODULE = "test/cli/test_fuzz_plot_sweep.py"
CASES = {"plot_target": 1000, "plot_bag_target": 100, "sweep_target": 5000}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a tenth of the cases")
    args = parser.parse_args()
    results = []
    for target, cases in CASES.items():
        n = max(10, cases // 10) if args.quick else cases
        start = time.perf_counter()
        report = run_fuzz(f"{MODULE}:{target}", n, timeout=4 * 3600)
        wall = time.perf_counter() - start
        results.append({"target": target, "asked": n, "cases": report.cases,
                        "seconds": round(report.seconds, 1), "wall": round(wall, 1),
                        "exits": report.exits, "failure": report.failure})
        verdict = "ok" if not report.failure else "FAILED"
        print(f"{target}: {report.cases} cases in {report.seconds:.0f} s, exits "
              f"{report.exits}: {verdict}", flush=True)
        if report.failure:
            print(report.failure[:3000])
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({"cpu": cpu_model(), "commit": git_commit(ROOT),
                                   "quick": args.quick, "targets": results}, indent=1)
                       + "\n", encoding="utf-8")
    print(f"wrote {RESULTS}")
    return 1 if any(r["failure"] for r in results) else 0


if __name__ == "__main__":
    sys.exit(main())
