# SPDX-License-Identifier: Apache-2.0
"""`sweep.signals.deferred_signals`: a Ctrl-C inside the block is raised after it, once, by
the handler that was in place; the handlers come back."""

from __future__ import annotations

import os
import signal
import threading
import time

import pytest

from lbcs_ros.sweep.signals import deferred_signals


def test_ctrl_c_in_the_block_is_raised_after_it_by_the_previous_handler() -> None:
    finished = False
    before = signal.getsignal(signal.SIGINT)
    with pytest.raises(KeyboardInterrupt):
        with deferred_signals():
            for _ in range(2):  # twice: raised once
                os.kill(os.getpid(), signal.SIGINT)
            signal.pthread_sigmask(signal.SIG_BLOCK, set())  # a C call: the handler ran
            finished = True
    assert finished
    assert signal.getsignal(signal.SIGINT) is before


def test_a_signal_another_thread_receives_is_held_too() -> None:
    """The kernel gives a signal sent to the process to a thread that does not mask it (one
    started before the block: numpy's BLAS threads, the pool's); its handler then runs in
    the main thread all the same, so masking the main thread is not enough."""
    go = threading.Event()
    sender = threading.Thread(target=lambda: (go.wait(), os.kill(os.getpid(), signal.SIGINT)))
    sender.start()
    finished = False
    with pytest.raises(KeyboardInterrupt):
        with deferred_signals():
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
            try:
                go.set()
                sender.join()
                deadline = time.monotonic() + 0.2  # Python code, where a handler would run
                while time.monotonic() < deadline:
                    pass
            finally:
                signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
            finished = True
    assert finished


def test_outside_the_main_thread_it_changes_nothing() -> None:
    seen: list[object] = []

    def body() -> None:
        with deferred_signals():
            seen.append(signal.getsignal(signal.SIGINT))

    worker = threading.Thread(target=body)
    worker.start()
    worker.join()
    assert seen == [signal.getsignal(signal.SIGINT)]
