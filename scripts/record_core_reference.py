#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Record the core's results on the reference cases into test/data/core_reference.json.

    python scripts/record_core_reference.py [--out PATH]

Runs every case of test/support/core_reference.py (the six examples x paper, safe, sampled, and
20 random worlds of each family) on the core of this checkout and writes, per case, the
status, the switching sequence and sampled states; test/core/test_core_reference.py compares a
later core against the file. Record once, on the core the comparison is meant to be
against (issue 10: the core before its rewrite), and commit the file with the commit it
was recorded at (written into it).
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "test" / "support"))

import numpy as np  # noqa: E402
from core_reference import DATA, FORMAT, STATE_COLUMNS, TOLERANCE, cases, summarise  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=DATA)
    args = parser.parse_args()
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "lbcs_ros"],
                           capture_output=True, text=True).stdout.strip()
    recorded: dict[str, dict] = {}
    t0 = time.perf_counter()
    for case in cases():
        t = time.perf_counter()
        recorded[case.key] = summarise(case)
        print(f"{case.key:40s} {recorded[case.key]['status']:15s} "
              f"{time.perf_counter() - t:7.2f} s", flush=True)
    data = {
        "format": FORMAT,
        "recorded_at_commit": commit + (" (with uncommitted changes under lbcs_ros/)"
                                        if dirty else ""),
        "python": platform.python_version(), "numpy": np.__version__,
        "columns": ["row", *STATE_COLUMNS], "tolerance": TOLERANCE,
        "cases": recorded,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(data, separators=(",", ":")) + "\n")
    size = args.out.stat().st_size
    print(f"{len(recorded)} cases in {time.perf_counter() - t0:.1f} s; {args.out} "
          f"({size / 1024:.0f} KiB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
