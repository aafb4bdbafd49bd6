# SPDX-License-Identifier: Apache-2.0
"""Process plumbing for the bag nodes: clean stop on SIGINT/SIGTERM, main().

rclpy is imported only inside `run_stoppable`, so `lbcs_ros.bag` works without ROS.
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable
from types import FrameType
from typing import TypeVar


class StopFlag:
    """Set by SIGINT or SIGTERM; spin loops poll it so files are finished, not torn."""

    def __init__(self) -> None:
        self.stopped = False
        self.signal_name = ""

    def install(self) -> None:
        """Route SIGINT and SIGTERM to this flag (rclpy's handlers must be off)."""
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handler)

    def _handler(self, signum: int, _frame: FrameType | None) -> None:
        self.stopped = True
        self.signal_name = signal.Signals(signum).name

    def __bool__(self) -> bool:
        return self.stopped


def spin_until(spin_once: Callable[[float], None], stop: StopFlag, period: float = 0.1) -> None:
    """Call ``spin_once(timeout)`` until `stop` is set; the timeout bounds signal latency."""
    while not stop:
        spin_once(period)


def first_line(exc: BaseException) -> str:
    """The first non-empty line of an exception's text (rcl errors run to several)."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    return lines[0] if lines else type(exc).__name__


N = TypeVar("N")


def run_stoppable(name: str, factory: Callable[[], N], body: Callable[[N, StopFlag], int],
                  args: list[str] | None, cleanup: Callable[[N], None] | None = None) -> int:
    """main() of a bag node: rclpy without its signal handlers, our `StopFlag` instead.

    2 (one line on stderr) when rclpy's arguments or the node's setup are bad; otherwise
    what `body(node, stop)` returns. `cleanup` runs before the node is destroyed.
    """
    import rclpy
    from rclpy.exceptions import ParameterException
    from rclpy.impl.implementation_singleton import rclpy_implementation
    from rclpy.signals import SignalHandlerOptions

    from lbcs_ros.bag.errors import BagError

    stop = StopFlag()
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except rclpy_implementation.RCLError as exc:
        print(f"{name}: bad ROS arguments: {first_line(exc)}", file=sys.stderr)
        return 2
    stop.install()
    node: N | None = None
    try:
        try:
            node = factory()
        except (BagError, ParameterException) as exc:
            print(f"{name}: {first_line(exc)}", file=sys.stderr)
            return 2
        return body(node, stop)
    finally:
        if node is not None:
            if cleanup is not None:
                cleanup(node)
            node.destroy_node()  # type: ignore[attr-defined]
        rclpy.try_shutdown()
