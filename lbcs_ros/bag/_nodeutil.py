"""Process plumbing for the bag nodes (no rclpy): clean stop on SIGINT/SIGTERM, distro."""

from __future__ import annotations

import os
import signal
from collections.abc import Callable
from types import FrameType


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


def ros_distro() -> str:
    """$ROS_DISTRO, else the distro of the installed ``ros-<distro>-rclpy`` wheel, else ""."""
    env = os.environ.get("ROS_DISTRO", "")
    if env:
        return env
    import importlib.metadata as md

    for distro in ("jazzy", "kilted", "rolling", "humble", "lyrical"):
        try:
            md.version(f"ros-{distro}-rclpy")
        except md.PackageNotFoundError:
            continue
        return distro
    return ""


def spin_until(spin_once: Callable[[float], None], stop: StopFlag, period: float = 0.1) -> None:
    """Call ``spin_once(timeout)`` until `stop` is set; the timeout bounds signal latency."""
    while not stop:
        spin_once(period)


def first_line(exc: BaseException) -> str:
    """The first non-empty line of an exception's text (rcl errors run to several)."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    return lines[0] if lines else type(exc).__name__
