# SPDX-License-Identifier: Apache-2.0
"""Where chunks run: in this process, in a local process pool, or on a Dask cluster.

Every backend takes the same chunk function and chunks and yields each chunk's rows as
it finishes, in completion order. `cancel` drops queued and running work at once (an
interrupted sweep loses at most the chunks that were running).
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import socket
import struct
import time
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any, Protocol
from urllib.parse import urlsplit

from lbcs_ros.sweep.chunk import ChunkFn, Row, Task, one_line
from lbcs_ros.sweep.errors import SweepError
from lbcs_ros.sweep.signals import deferred_signals

WAKE = 0.1  # s: how long a held Ctrl-C may wait while chunks run


class Backend(Protocol):
    workers: int
    description: str

    def run(self, fn: ChunkFn, chunks: Sequence[list[Task]]) -> Iterator[list[Row]]: ...
    def cancel(self) -> None: ...
    def close(self) -> None: ...


def available_cores() -> int:
    """Cores this process may use (the affinity mask, not the machine's count)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


class SerialBackend:
    """Chunks one after another in this process (--workers 1; hooks and debuggers see it)."""

    workers = 1
    description = "this process"

    def run(self, fn: ChunkFn, chunks: Sequence[list[Task]]) -> Iterator[list[Row]]:
        for chunk in chunks:
            yield fn(chunk)

    def cancel(self) -> None:
        pass

    def close(self) -> None:
        pass


def _ignore_sigint() -> None:
    # Ctrl-C reaches the whole process group: only the parent reacts (it saves what is
    # finished and stops the pool), so workers print no tracebacks.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class PoolBackend:
    """A local process pool (concurrent.futures): a dead worker fails the sweep, never
    hangs it."""

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self.description = f"{workers} local processes"
        # forkserver: workers fork from a clean server, not from a parent that may run
        # threads (a Dask client, a test harness).
        methods = multiprocessing.get_all_start_methods()
        context = multiprocessing.get_context("forkserver" if "forkserver" in methods
                                              else "spawn")
        self._pool = ProcessPoolExecutor(workers, mp_context=context,
                                         initializer=_ignore_sigint)

    def run(self, fn: ChunkFn, chunks: Sequence[list[Task]]) -> Iterator[list[Row]]:
        # Ctrl-C never lands inside the pool's lock code (`sweep.signals`): this thread is
        # in the pool only within `deferred_signals`, which it leaves every WAKE s.
        # The submits start the forkserver and the workers, which import for a while (long
        # on a loaded machine) before `_ignore_sigint` runs: a Ctrl-C to the process group
        # then was a KeyboardInterrupt traceback in them. They start with SIGINT blocked
        # (the mask is inherited through fork and exec).
        with deferred_signals():
            blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
            try:
                pending: set[Future[list[Row]]] = {self._pool.submit(fn, c) for c in chunks}
            finally:
                signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
        while pending:
            with deferred_signals():
                done, pending = wait(pending, timeout=WAKE, return_when=FIRST_COMPLETED)
            for future in done:
                with deferred_signals():
                    rows = future.result()
                yield rows

    def cancel(self) -> None:
        with deferred_signals():
            self._cancel()

    def _cancel(self) -> None:
        terminate = getattr(self._pool, "terminate_workers", None)  # Python >= 3.14
        if terminate is not None:
            terminate()
            return
        # Before 3.14 there is no public way to stop a running chunk; the pool keeps its
        # processes here (and drops the dict on shutdown, so take them first).
        processes = list((getattr(self._pool, "_processes", None) or {}).values())
        self._pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            process.terminate()

    def close(self) -> None:
        with deferred_signals():
            self._pool.shutdown(wait=True)


SCHEDULER_TIMEOUT = 10.0
"""Seconds a scheduler has to accept the connection and send its handshake."""

_MAX_HANDSHAKE = 1 << 20  # a Dask handshake is a few hundred bytes


def probe_scheduler(address: str, timeout: float) -> None:
    """`SweepError` unless a Dask scheduler seems to answer at ``tcp://host:port``.

    A Dask server sends its handshake first, as one message after an 8-byte length: a
    service that sends nothing (distributed would wait for ever) or a banner (read as a
    length of exabytes) is refused in one line within `timeout`. Other addresses are
    left to distributed.
    """
    parsed = urlsplit(address)
    try:
        host, port = parsed.hostname, parsed.port
    except ValueError:  # a port that is not a number: distributed says so
        return
    if parsed.scheme != "tcp" or host is None or port is None:
        return
    try:
        with socket.create_connection((host, port), timeout=timeout) as sock:
            head = b""
            deadline = time.monotonic() + timeout
            while len(head) < 8:
                sock.settimeout(max(0.01, deadline - time.monotonic()))
                part = sock.recv(64)
                if not part:
                    break
                head += part
    except TimeoutError:
        raise SweepError("--scheduler", f"{address} sent nothing within {timeout:g} s (a Dask "
                         "scheduler answers at once): is it a Dask scheduler?") from None
    except OSError as exc:
        raise SweepError("--scheduler", f"cannot connect to {address}: "
                         f"{exc.strerror or one_line(exc)}") from None
    if len(head) < 8:
        raise SweepError("--scheduler", f"{address} closed the connection: is it a Dask "
                         "scheduler?")
    (length,) = struct.unpack("<Q", head[:8])
    if length > _MAX_HANDSHAKE:
        shown = head.decode("ascii", "backslashreplace")[:40]
        raise SweepError("--scheduler", f"{address} is not a Dask scheduler (it sent "
                         f"{shown!r})")


class DaskBackend:
    """A Dask cluster at `address` (``tcp://host:port``), through distributed.Client.

    Its workers must be able to import lbcs_ros (the chunk function is pickled by
    reference).
    """

    def __init__(self, address: str, timeout: float | None = None) -> None:
        from distributed import Client

        timeout = SCHEDULER_TIMEOUT if timeout is None else timeout
        probe_scheduler(address, timeout)
        try:
            self._client: Any = Client(address, timeout=timeout)
        except (OSError, ValueError) as exc:  # refused, timed out, or not an address
            raise SweepError("--scheduler", f"cannot connect to {address}: "
                             f"{one_line(exc)}") from None
        except Exception as exc:  # what answered is no scheduler this client understands
            raise SweepError("--scheduler", f"{address}: not a Dask scheduler? "
                             f"({type(exc).__name__}: {one_line(exc)[:120]})") from None
        self.workers = max(1, sum(self._client.nthreads().values()))
        self.description = f"Dask at {address} ({self.workers} threads)"
        self._futures: list[Any] = []

    def run(self, fn: ChunkFn, chunks: Sequence[list[Task]]) -> Iterator[list[Row]]:
        from distributed import as_completed

        # pure=False: a chunk is work to do, not a value Dask may reuse from its cache.
        self._futures = self._client.map(fn, list(chunks), pure=False)
        for _future, rows in as_completed(self._futures, with_results=True):
            yield rows

    def cancel(self) -> None:
        if self._futures:
            self._client.cancel(self._futures, force=True)
            self._futures = []

    def close(self) -> None:
        self._client.close()


def local_workers(workers: int | None, runs: int) -> int:
    """Worker processes for `runs` runs: as asked (default: all cores), but never more
    than the cores this process may use or the runs to do (a run is CPU-bound: a process
    per chunk beyond the cores only costs memory and start-up)."""
    cores = available_cores()
    return max(1, min(workers if workers is not None else cores, cores, runs))


def make_backend(workers: int | None, scheduler: str | None, runs: int | None = None) -> Backend:
    if scheduler is not None:
        return DaskBackend(scheduler)
    n = local_workers(workers, runs if runs is not None else available_cores())
    return SerialBackend() if n <= 1 else PoolBackend(n)
