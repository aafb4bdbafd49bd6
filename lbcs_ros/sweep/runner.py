# SPDX-License-Identifier: Apache-2.0
"""Run a sweep: every (world, gain set) of a spec, in chunks, resumable.

Beside the results file `out` the runner keeps ``<out>.spec.json`` (the spec's hash, per
section, and the resolved spec). Running again with the same spec resumes: pairs already
in `out` are skipped. A different spec refuses to resume (a `SweepError` naming the
changed sections) unless `restart`, which deletes the old results first. When every run
is done it writes ``<out>.summary.csv``.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Sequence
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

from lbcs_ros.io.limits import BYTES_PER_SWEEP_TASK, memory_refusal
from lbcs_ros.sweep.backends import Backend, make_backend
from lbcs_ros.sweep.chunk import ERROR, ChunkFn, Row, Task, run_chunk
from lbcs_ros.sweep.errors import SweepError
from lbcs_ros.sweep.lock import results_lock
from lbcs_ros.sweep.progress import Progress
from lbcs_ros.sweep.spec import SweepSpec
from lbcs_ros.sweep.store import Store, open_store, unique_rows
from lbcs_ros.sweep.summary import GainSummary, summarise, write_summary_csv

MAX_AUTO_CHUNK = 16  # runs per chunk at most by default: progress and Ctrl-C stay fine-grained


@dataclass
class SweepResult:
    """What a session did. `rows` are all rows in the file (earlier sessions' too)."""

    out: Path
    total: int
    done_before: int
    ran: int
    elapsed: float
    workers: int
    interrupted: bool
    rows: list[Row] = field(default_factory=list)
    summary: list[GainSummary] = field(default_factory=list)

    @property
    def rate(self) -> float:
        """Runs per second of this session."""
        return self.ran / self.elapsed if self.elapsed > 0 else math.nan

    @property
    def complete(self) -> bool:
        return self.done_before + self.ran >= self.total and not self.interrupted


def spec_record_path(out: Path) -> Path:
    return out.with_name(out.name + ".spec.json")


def summary_path(out: Path) -> Path:
    return out.with_name(out.name + ".summary.csv")


def auto_chunk(runs: int, workers: int) -> int:
    """About 8 chunks per worker, at most MAX_AUTO_CHUNK runs each."""
    return max(1, min(MAX_AUTO_CHUNK, runs // (8 * max(1, workers))))


def chunked(tasks: Sequence[Task], size: int) -> list[list[Task]]:
    return [list(tasks[i:i + size]) for i in range(0, len(tasks), size)]


def check_out(out: Path, name: str) -> None:
    """`out` must be a results file to create or resume, not a folder or a device."""
    for path in (out, spec_record_path(out)):
        if path.is_dir():
            raise SweepError("--out", f"{path} is a folder, not a results file; name a file "
                             f"in it, e.g. --out {path / name}.csv")
        if path.exists() and not path.is_file():
            # --restart deletes OUT: never offer that for /dev/null or a FIFO.
            raise SweepError("--out", f"{path} is not a regular file; name a results file "
                             "(.csv or .parquet)")


def prepare(spec: SweepSpec, store: Store, restart: bool) -> list[Row]:
    """Check that `store` may be resumed with `spec`; its finished rows ([] for `restart`).

    Nothing is written here: a sweep that fails before its first run (a scheduler that
    does not answer) leaves the files as they were.
    """
    check_out(store.path, spec.name)
    record = spec_record_path(store.path)
    if restart:
        return []
    if store.exists():
        if not record.exists():
            raise SweepError("--out", f"{store.path} exists but {record.name} does not, so "
                             "it cannot be resumed; pass --restart to overwrite it")
        try:
            old = json.loads(record.read_text(encoding="utf-8"))
            old_hash, old_sections = old["spec_hash"], old["sections"]
        except (OSError, ValueError, KeyError, TypeError):
            raise SweepError("--out", f"{record} is unreadable; pass --restart to start "
                             "over") from None
        if old_hash != spec.spec_hash:
            changed = [k for k, v in spec.section_hashes().items() if old_sections.get(k) != v]
            raise SweepError("--out", f"{store.path} was written by a different spec "
                             f"(changed: {', '.join(changed) or 'format'}); pass --restart "
                             "to start over, or choose another --out")
    return store.read() if store.exists() else []


def commit(spec: SweepSpec, store: Store, restart: bool) -> None:
    """Start writing: drop old results for `restart`, then record the spec beside `out`."""
    record = spec_record_path(store.path)
    if restart:
        store.remove()
        summary_path(store.path).unlink(missing_ok=True)
    record.parent.mkdir(parents=True, exist_ok=True)
    record.write_text(json.dumps({
        "spec_hash": spec.spec_hash, "sections": spec.section_hashes(), "name": spec.name,
        "source": spec.source, "worlds.count": spec.world_count, "spec": spec.hashed(),
    }, indent=1, default=str) + "\n", encoding="utf-8")


def check_task_memory(spec: SweepSpec, limit_worlds: int | None) -> None:
    """`SweepError` if the tasks of the sweep (all held before the first run starts) cannot
    fit in this machine's memory: a raised --max-runs is refused here, before any is made."""
    runs = spec.n_worlds(limit_worlds) * len(spec.gain_sets)
    reason = memory_refusal(runs, BYTES_PER_SWEEP_TASK, "runs' tasks")
    if reason is not None:
        raise SweepError("worlds.count", f"{reason}; run fewer at a time (--limit-worlds N, "
                         "then without it to resume)")


def plan_sweep(spec: SweepSpec, out: Path, *, limit_worlds: int | None = None,
               restart: bool = False) -> tuple[Path, int, int]:
    """Check `spec` against `out` as `run_sweep` would, running and writing nothing.

    Returns the results path, the number of runs of the sweep and how many of them are
    in `out` already. Raises `SweepError` where `run_sweep` would refuse to start.
    """
    check_task_memory(spec, limit_worlds)
    store, _ = open_store(Path(out), spec.columns)
    previous = prepare(spec, store, restart)
    n_worlds, n_sets = spec.n_worlds(limit_worlds), len(spec.gain_sets)
    done = {(r["world"], r["gains"]) for r in previous
            if r["world"] < n_worlds and r["gains"] < n_sets}
    return store.path, n_worlds * n_sets, len(done)


def run_sweep(spec: SweepSpec, out: Path, *, workers: int | None = None,
              scheduler: str | None = None, chunk: int | None = None,
              limit_worlds: int | None = None, restart: bool = False,
              chunk_fn: ChunkFn = run_chunk, progress: bool = True,
              log: TextIO | None = None, backend: Backend | None = None) -> SweepResult:
    """Run the spec's (world, gain set) pairs that are not in `out` yet.

    Ctrl-C (KeyboardInterrupt) stops it with every finished chunk saved, and returns with
    `interrupted` set. `chunk_fn` must be a module-level function for the process pool
    and Dask (they pickle it by reference); `backend` overrides workers/scheduler.
    """
    log = log if log is not None else sys.stderr
    store, warning = open_store(Path(out), spec.columns)
    if warning:
        print(f"lbcs sweep: warning: {warning}", file=log)
    check_out(store.path, spec.name)
    with results_lock(store.path):
        return _run_locked(spec, store, workers, scheduler, chunk, limit_worlds, restart,
                           chunk_fn, progress, log, backend)


def _run_locked(spec: SweepSpec, store: Store, workers: int | None, scheduler: str | None,
                chunk: int | None, limit_worlds: int | None, restart: bool,
                chunk_fn: ChunkFn, progress: bool, log: TextIO,
                backend: Backend | None) -> SweepResult:
    check_task_memory(spec, limit_worlds)
    previous = prepare(spec, store, restart)
    done = {(r["world"], r["gains"]) for r in previous}
    if len(done) < len(previous):
        print(f"lbcs sweep: warning: {store.path}: {len(previous) - len(done)} rows repeat a "
              "(world, gain set) pair (two sweeps wrote it at once?); each pair counts once",
              file=log)
    all_tasks = list(spec.tasks(limit_worlds))
    todo = [t for t in all_tasks if t.key not in done]
    total = len(all_tasks)
    before = total - len(todo)
    n_worlds = spec.n_worlds(limit_worlds)
    n_sets = len(spec.gain_sets)

    t0 = time.monotonic()
    ran = 0
    interrupted = False
    workers_used = 0
    new_rows: list[Row] = []
    if todo:
        if backend is None:
            backend = make_backend(workers, scheduler, len(todo))
            if scheduler is None and workers is not None and backend.workers < workers:
                print(f"lbcs sweep: --workers {workers}: {backend.workers} processes (at most "
                      "the cores this process may use and the runs to do)", file=log)
        try:
            commit(spec, store, restart)  # only now: a backend that fails leaves no debris
        except BaseException:
            backend.close()
            raise
        workers_used = backend.workers
        size = chunk or auto_chunk(len(todo), backend.workers)
        print(f"lbcs sweep: {spec.name}: {total} runs ({n_worlds} worlds x {n_sets} gain "
              f"sets); {before} already in {store.path}, {len(todo)} to run on "
              f"{backend.description}, {size} per chunk", file=log)
        bar = Progress(total, before, stream=log, enabled=progress)
        try:
            for rows in backend.run(chunk_fn, chunked(todo, size)):
                store.append(rows)
                new_rows.extend(rows)
                ran += len(rows)
                bar.update(len(rows))
        except KeyboardInterrupt:
            interrupted = True
            backend.cancel()
        except BrokenProcessPool:
            backend.cancel()
            raise SweepError("--workers", f"a worker process died; the {ran} runs finished "
                             f"so far are in {store.path}, re-run to resume") from None
        finally:
            bar.close()
            backend.close()
            store.close(complete=not interrupted and before + ran >= total)
    else:
        print(f"lbcs sweep: {spec.name}: all {total} runs are in {store.path}", file=log)
        commit(spec, store, restart)
        store.close(complete=True)
    elapsed = time.monotonic() - t0

    result = SweepResult(store.path, total, before, ran, elapsed, workers_used, interrupted)
    if interrupted:
        return result
    result.rows = unique_rows(store.read())
    result.summary = summarise(result.rows, [spec.gain_label(j) for j in range(n_sets)])
    write_summary_csv(summary_path(store.path), result.summary)
    errors = [r for r in new_rows if r["status"] == ERROR]
    if errors:
        print(f"lbcs sweep: warning: {len(errors)} runs raised (status error), e.g. world "
              f"{errors[0]['world']}: {errors[0]['error']}", file=log)
    return result
