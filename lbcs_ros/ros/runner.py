# SPDX-License-Identifier: Apache-2.0
"""The one node runner: rclpy set up, the node run, a clean stop on SIGINT/SIGTERM.

Every executable's main() is `run_node`: the control nodes are spun until a signal, the bag
nodes (recorder, player) run a body of their own that finishes their files first.
"""

from __future__ import annotations

import contextlib
import functools
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from types import FrameType
from typing import TypeVar

import rclpy
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.logging import get_logger
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.timer import Timer

from lbcs_ros.bag.errors import BagError
from lbcs_ros.ros.params import StartupError

N = TypeVar("N", bound=Node)

M = TypeVar("M")


def timed(callback: Callable[[N, M], None]) -> Callable[[N, M], None]:
    """A node's message callback, its CPU time counted in the node's `callback_times`."""

    @functools.wraps(callback)
    def counted(node: N, msg: M) -> None:
        with node.callback_times:  # type: ignore[attr-defined]
            callback(node, msg)

    return counted


class CallbackTimes:
    """CPU time of a node's main callback; summarised in the log when the node stops.

    Thread CPU time, not wall time: on a busy machine the wall time of a callback mostly
    measures how long the other nodes held the cores.
    """

    def __init__(self, node: Node, what: str) -> None:
        self.node = node
        self.what = what
        self.samples: list[float] = []

    def __enter__(self) -> CallbackTimes:
        self.start = time.thread_time()
        return self

    def __exit__(self, *exc: object) -> None:
        if len(self.samples) < 1_000_000:
            self.samples.append(time.thread_time() - self.start)

    def summary(self) -> str:
        if not self.samples:
            return f"{self.what}: no callbacks"
        data = sorted(self.samples)
        p50 = data[len(data) // 2]
        p99 = data[min(len(data) - 1, int(0.99 * len(data)))]
        return (f"{self.what} CPU time over {len(data)} callbacks: "
                f"p50 {p50 * 1e6:.0f} us, p99 {p99 * 1e6:.0f} us")


def retimed(node: Node, timer: Timer | None, period: float,
            callback: Callable[[], None]) -> Timer | None:
    """`timer` again at a new period (a run-time rate parameter); None (not started) stays."""
    if timer is None:
        return None
    node.destroy_timer(timer)
    return node.create_timer(period, callback)


def wait_for_acknowledgements(publishers: Sequence[Publisher | None],
                              timeout: float) -> list[str]:
    """Until every reliable subscriber has acknowledged what the publishers sent, for at most
    `timeout` s in all; the topics still unacknowledged.

    A node that exits right after its last message can lose it: a reader that had not taken
    it in yet (a busy machine) asks for it again, and the writer is gone.
    """
    deadline = time.monotonic() + timeout
    late = []
    for pub in publishers:
        if pub is None or pub.qos_profile.reliability != ReliabilityPolicy.RELIABLE:
            continue
        left = Duration(nanoseconds=int(max(0.0, deadline - time.monotonic()) * 1e9))
        if not pub.wait_for_all_acked(left):
            late.append(pub.topic_name)
    return late


class StopSignals:
    """SIGINT and SIGTERM recorded, never raised as KeyboardInterrupt; true once one came.

    Python raises KeyboardInterrupt wherever the main thread happens to be, which may be a
    finalizer (numba's LLVM objects print "Exception ignored" and a traceback then). rclpy's
    own handler, installed by `rclpy.init` over these (unless it is told not to), still shuts
    rclpy down and then calls them. A signal that comes before `rclpy.init` is recorded here,
    so it is not lost. Spin loops poll it, so files are finished, not torn.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.received = threading.Event()
        self.signal_name = ""
        self._previous = {sig: signal.signal(sig, self._record) for sig in self.SIGNALS}

    def _record(self, signum: int, frame: FrameType | None) -> None:
        self.signal_name = signal.Signals(signum).name
        self.received.set()

    def __bool__(self) -> bool:
        return self.received.is_set()

    def restore(self) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


def spin_until(spin_once: Callable[[float], None], stop: StopSignals,
               period: float = 0.1) -> None:
    """Call ``spin_once(timeout)`` until `stop` is set; the timeout bounds signal latency."""
    while not stop:
        spin_once(period)


def say(node: Node, accepted: bool, text: str) -> None:
    """`text` as info when `accepted`, else as a warning. Two call sites: rclpy keeps one
    severity per call site and raises when one site logs at another."""
    if accepted:
        node.get_logger().info(text)
    else:
        node.get_logger().warning(text)


def first_line(exc: BaseException) -> str:
    """The first non-empty line of an exception's text (rcl errors run to several)."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    return lines[0] if lines else type(exc).__name__


def refuse(name: str, text: str) -> None:
    """A node's start-up refusal: one FATAL line of its rclpy logger, as ROS users read the
    node's other lines (`[FATAL] [time] [name]: text` by default; RCUTILS_CONSOLE_OUTPUT_FORMAT
    is followed), on stderr, the same for the control and the bag nodes."""
    get_logger(name).fatal(text)


def run_node(name: str, factory: Callable[[], N], args: Sequence[str] | None = None,
             body: Callable[[N, StopSignals], int] | None = None,
             cleanup: Callable[[N], None] | None = None) -> int:
    """Init rclpy, make the node, run it, and end cleanly on SIGINT/SIGTERM (no traceback).

    Without `body` the node is spun until a signal or until it exits on its own
    (`SystemExit`). With `body(node, stop)` (the bag nodes, which finish their files before
    they exit) rclpy's signal handlers are off, only `stop` hears the signals, and the body's
    result is the exit status. `cleanup` runs before the node is destroyed.

    Bad ROS arguments, a `StartupError`, a `BagError` or a `ParameterException` while the
    node is made give exit status 2 and one line, `refuse`'s.
    """
    stop = StopSignals()  # before rclpy.init, which chains its handlers to these
    prepare: threading.Thread | None = None
    if body is None:  # the control nodes' kernels; the bag nodes compute nothing
        # Imported here: the core brings numba (half a second of start-up), which the bag
        # nodes never use. Its compiler set-up overlaps rclpy's and the node's start-up.
        from lbcs_ros.core.jit import prepare_jit

        prepare = threading.Thread(target=prepare_jit, name="jit-prepare", daemon=True)
        prepare.start()
    node: N | None = None
    status = 0
    try:
        options = SignalHandlerOptions.ALL if body is None else SignalHandlerOptions.NO
        try:
            rclpy.init(args=args, signal_handler_options=options)
        except rclpy_implementation.RCLError as exc:
            refuse(name, f"bad ROS arguments: {first_line(exc)}")
            return 2
        # Before the node: once its start-up line is out, a signal must not find the
        # executor half built (its __del__ then prints tracebacks on a clean exit).
        executor = SingleThreadedExecutor() if body is None else None
        try:
            node = factory()
        except (StartupError, BagError, ParameterException) as exc:
            refuse(name, first_line(exc))
            return 2
        if body is not None:
            return body(node, stop)
        assert executor is not None
        executor.add_node(node)
        # Not rclpy.spin(): a wait with no timer to wake it misses rclpy's SIGTERM shutdown.
        while rclpy.ok() and not stop:
            executor.spin_once(timeout_sec=0.25)
    except StartupError as exc:  # a parameter read later, by the body
        refuse(name, first_line(exc))
        status = 2
    except ExternalShutdownException:
        pass
    except SystemExit as exc:  # a node that finishes its run on its own
        status = int(exc.code or 0)
    except Exception:
        # A signal in the last moments of start-up shuts rclpy down under the executor
        # being built ("context is invalid"): that is a clean stop too. Anything else is
        # a real error.
        if rclpy.ok() and not stop:
            raise
    finally:
        with contextlib.suppress(ExternalShutdownException):
            if node is not None:
                if cleanup is not None:
                    cleanup(node)
                times = getattr(node, "callback_times", None)
                if isinstance(times, CallbackTimes):
                    print(f"[INFO] [{name}]: {times.summary()}", file=sys.stderr, flush=True)
                node.destroy_node()
            try:
                rclpy.try_shutdown()
            except Exception:
                if rclpy.ok():
                    raise  # else the signal handler shut it down between check and call
        # numba's set-up must end before the interpreter does: cut off by the exit, it
        # leaves LLVM objects whose finalizers print tracebacks.
        if prepare is not None:
            prepare.join()
        stop.restore()
    return status
