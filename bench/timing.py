# SPDX-License-Identifier: Apache-2.0
"""How the benchmarks time a call and read a process's CPU time (one copy of each)."""

from __future__ import annotations

import gc
import json
import os
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


@dataclass
class Timed:
    """Wall and CPU seconds of each repeat of one call, and the last call's result."""

    walls: list[float] = field(default_factory=list)
    cpus: list[float] = field(default_factory=list)
    result: Any = None

    @property
    def wall(self) -> float:
        """The fastest repeat's wall time: the least disturbed by other jobs."""
        return min(self.walls)

    @property
    def cpu(self) -> float:
        return min(self.cpus)


def timed(fn: Callable[[], Any], repeats: int) -> Timed:
    """`repeats` calls of `fn`, the garbage collector off during each (as timeit)."""
    out = Timed()
    for _ in range(repeats):
        gc.collect()
        gc.disable()
        try:
            c0, w0 = time.process_time(), time.perf_counter()
            out.result = fn()
            w1, c1 = time.perf_counter(), time.process_time()
        finally:
            gc.enable()
        out.walls.append(w1 - w0)
        out.cpus.append(c1 - c0)
    return out


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a live process so far (/proc/PID/stat, all threads); nan
    when it has gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return float("nan")
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def interpreted_worker(script: str, args: list[str]) -> dict[str, Any]:
    """`script --worker ARGS` run under LBCS_JIT=0 (the interpreted baseline), its stdout
    read as JSON with a "jit" field that must be false."""
    env = {**os.environ, "LBCS_JIT": "0"}
    proc = subprocess.run([sys.executable, script, "--worker", *args], env=env,
                          capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise SystemExit(f"the LBCS_JIT=0 worker failed:\n{proc.stderr[-3000:]}")
    out: dict[str, Any] = json.loads(proc.stdout)
    if out["jit"]:
        raise SystemExit("the worker ran compiled code: LBCS_JIT=0 was not honoured")
    return out
