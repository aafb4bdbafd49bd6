# SPDX-License-Identifier: Apache-2.0
"""Benchmark: full sweeps through `lbcs sweep`, one of them interrupted once and resumed.

    python bench/bench_sweep.py [SPEC ...] [--interrupt NAME] [--at 0.5] [--workers N]
                                [--logs DIR]

Runs each spec (default: paper_8_2, paper_9_4, gains_8_2 of config/sweeps/) from scratch
as a subprocess (`python -m lbcs_ros.cli.sweep ... --restart`), writing
bench/results/sweeps/NAME.csv (+ .summary.csv, .spec.json). The spec named by
--interrupt gets SIGINT once its results file holds `--at` of its runs, and is then run
again with the same command, which must resume: the first session's rows are kept and
only the rest are run. Timings (wall time per session, runs/s as the CLI reports them)
and the summary tables go to bench/results/sweeps/bench_sweep.json (with the commit
each sweep ran on); each session's stderr (progress lines) to DIR/NAME.log, DIR a new
temporary folder unless --logs names one (it is printed first and kept).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
SWEEPS = ROOT / "config" / "sweeps"
OUT_DIR = ROOT / "bench" / "results" / "sweeps"


def git(*args: str) -> str:
    return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True).stdout


def data_rows(path: Path) -> int:
    return max(0, path.read_text().count("\n") - 1) if path.exists() else 0


def session(cmd: list[str], log: Path, csv_path: Path, interrupt_at: int | None) -> dict:
    """One run of the CLI; SIGINT once `csv_path` holds `interrupt_at` rows."""
    t0 = time.monotonic()
    with log.open("a") as err:
        proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=err, text=True)
        sent = None
        if interrupt_at is not None:
            while proc.poll() is None and data_rows(csv_path) < interrupt_at:
                time.sleep(0.2)
            if proc.poll() is None:
                sent = data_rows(csv_path)
                proc.send_signal(signal.SIGINT)
        stdout, _ = proc.communicate()
    wall = time.monotonic() - t0
    text = log.read_text().split("\n=== session")[-1]
    ran = re.search(r"ran (\d+) runs in ([\d.]+) s \(([\d.]+) runs/s on (\d+) workers\)", text)
    before = re.search(r"; (\d+) already in", text)
    return {
        "returncode": proc.returncode, "wall_s": round(wall, 2),
        "signal_sent_at_rows": sent, "rows_after": data_rows(csv_path),
        "already_done": int(before.group(1)) if before else None,
        "ran": int(ran.group(1)) if ran else 0,
        "run_s": float(ran.group(2)) if ran else None,
        "runs_per_s": float(ran.group(3)) if ran else None,
        "workers": int(ran.group(4)) if ran else None,
        "stdout": stdout,
    }


def main() -> int:
    # A background shell starts this with SIGINT ignored, which the CLI would inherit.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("specs", nargs="*", default=["paper_8_2", "paper_9_4", "gains_8_2"])
    ap.add_argument("--interrupt", default="paper_9_4", help="spec name to interrupt once")
    ap.add_argument("--at", type=float, default=0.5, help="fraction done when interrupted")
    ap.add_argument("--workers", type=int, help="default: all cores")
    ap.add_argument("--logs", type=Path, help="folder of the sessions' stderr (default: a new "
                    "temporary folder)")
    args = ap.parse_args()
    OUT_DIR.mkdir(parents=True, exist_ok=True)
    log_dir = args.logs or Path(tempfile.mkdtemp(prefix="lbcs_bench_sweep_"))
    log_dir.mkdir(parents=True, exist_ok=True)
    print(f"logs in {log_dir}", flush=True)
    sys.path.insert(0, str(ROOT))
    from lbcs_ros.sweep import load_spec

    report: dict[str, Any] = {
        "machine": {"cpus": os.cpu_count(), "affinity": len(os.sched_getaffinity(0)),
                    "python": platform.python_version(), "platform": platform.platform()},
        "sweeps": {},
    }
    previous = OUT_DIR / "bench_sweep.json"
    if previous.exists():  # keep the sweeps of earlier invocations
        report["sweeps"] = json.loads(previous.read_text()).get("sweeps", {})
    for name in args.specs:
        spec_path = SWEEPS / f"{name}.yaml"
        spec = load_spec(spec_path)
        total = spec.world_count * len(spec.gain_sets)
        out = OUT_DIR / f"{name}.csv"
        log = log_dir / f"{name}.log"
        log.write_text("")
        cmd = [sys.executable, "-m", "lbcs_ros.cli.sweep", str(spec_path), "--out", str(out)]
        if args.workers:
            cmd += ["--workers", str(args.workers)]
        sessions = []
        restart = ["--restart"]
        if name == args.interrupt:
            with log.open("a") as f:
                f.write("\n=== session 1 (interrupted)\n")
            sessions.append(session(cmd + restart, log, out, round(args.at * total)))
            restart = []
        with log.open("a") as f:
            f.write(f"\n=== session {len(sessions) + 1}\n")
        sessions.append(session(cmd + restart, log, out, None))
        entry = {"runs": total, "commit": git("rev-parse", "HEAD").strip(),
                 "uncommitted_core_files": git("status", "--porcelain",
                                               "lbcs_ros/core").split("\n")[:-1],
                 "sessions": sessions,
                 "wall_s": round(sum(s["wall_s"] for s in sessions), 2),
                 "runs_per_s_overall": round(total / sum(s["run_s"] or 0 for s in sessions), 3)}
        report["sweeps"][name] = entry
        print(f"{name}: {total} runs, " + "; ".join(
            f"session {i + 1}: rc {s['returncode']}, ran {s['ran']} in {s['run_s']} s "
            f"({s['runs_per_s']} runs/s)" for i, s in enumerate(sessions)), flush=True)
        print(sessions[-1]["stdout"], flush=True)
        (OUT_DIR / "bench_sweep.json").write_text(json.dumps(report, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
