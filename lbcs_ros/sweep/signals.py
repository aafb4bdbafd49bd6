# SPDX-License-Identifier: Apache-2.0
"""Ctrl-C and SIGTERM held over code that must not be cut.

Python runs a signal's handler in the main thread between two bytecodes, wherever that
thread is. A KeyboardInterrupt raised inside concurrent.futures' lock code (`wait` holding
every future's condition) left a condition held, and the pool's manager thread then waited
on it for ever at exit: the sweep said "interrupted" and never ended (seen under load, 1 in
7 tries of two quick Ctrl-C). One raised inside a CSV append would cut a row. Masking the
signals in the main thread (pthread_sigmask) does not prevent it: the kernel then hands a
signal sent to the process to another thread (numpy's BLAS threads, the pool's own), and
the handler still runs in the main thread. So `deferred_signals` puts in place a handler
that only notes the signal, and hands what it noted to the previous handler when the block
ends, in the code after the block.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from types import FrameType

HELD = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def deferred_signals() -> Iterator[None]:
    """Hold SIGINT and SIGTERM until the block ends, then raise each one noted again, once
    (the main thread only; elsewhere a no-op: Python runs handlers in the main thread)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    noted: list[int] = []

    def note(signum: int, frame: FrameType | None) -> None:
        noted.append(signum)

    previous = {s: signal.signal(s, note) for s in HELD}
    try:
        yield
    finally:
        for s, handler in previous.items():
            # None: a handler installed from C, which Python cannot put back
            signal.signal(s, signal.SIG_DFL if handler is None else handler)
        for s in dict.fromkeys(noted):
            signal.raise_signal(s)
