# SPDX-License-Identifier: Apache-2.0
"""What the bag nodes (recorder, player) share: their parameter tables, start-up errors as
one line, message classes by name, a raw take, and services answered beside the play.

Every parameter of both nodes is start-up only (read-only at run time); every number has a
finite range (`lbcs_ros.ros.params`).
"""

from __future__ import annotations

import contextlib
import importlib
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import ParameterUninitializedException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.subscription import Subscription

from lbcs_ros.bag import BagError
from lbcs_ros.bag.recording import DEFAULT_EXCLUDE
from lbcs_ros.bag.writer import COMPRESSIONS
from lbcs_ros.ros.params import NodeParameters
from lbcs_ros.ros.runner import StopSignals, spin_until

SpinOnce = Callable[[float], None]  # spin_once(timeout)
MAX_QUEUE_DEPTH = 1_000_000  # queue_depth of the recorder and the player
MAX_RATE = 1e6  # playback speed factors up to this
MAX_SECONDS = 1e9  # start_offset: about 31 years of bag


def declare_strings(node: Node, name: str, description: str) -> None:
    """A start-up-only list of strings with no default (rcl reads `-p name:=[]` as unset)."""
    node.declare_parameter(name, Parameter.Type.STRING_ARRAY, ParameterDescriptor(
        description=description + " [start-up only]", read_only=True))


def strings(node: Node, name: str, default: tuple[str, ...] = ()) -> list[str]:
    """A `declare_strings` parameter's value; `default` when unset (`-p name:=[]` is unset
    to rcl: pass ``['']`` to mean an empty list)."""
    try:
        value = node.get_parameter(name).value
    except ParameterUninitializedException:
        return list(default)
    return [str(v) for v in value]


@dataclass(frozen=True)
class RecorderParameters:
    """The recorder's parameters (the node's docstring says what each does)."""

    output: str  # the bag folder or .mcap file, its default filled in
    topics: list[str]
    exclude: list[str]  # the defaults when unset
    include_hidden: bool
    compression: str
    flush_interval: float  # s
    # the subscriptions
    qos_override_reliable: bool
    queue_depth: int
    poll_period: float  # s; 0 = 0.5
    use_sim_time: bool  # log times on /clock

    @classmethod
    def declare(cls, node: Node) -> RecorderParameters:
        params = NodeParameters(node)
        params.declare("output", "", "bag folder or .mcap file (default bags/run_<time>)")
        declare_strings(node, "topics", "topics to record; empty = every topic discovered")
        declare_strings(node, "exclude", "topics never recorded")
        params.declare("compression", "zstd", "chunk compression", choices=tuple(COMPRESSIONS))
        params.declare("qos_override_reliable", False, "subscribe reliable even where a "
                       "publisher is best effort")
        params.declare("queue_depth", 1000, "KEEP_LAST depth of each subscription", lo=1,
                       hi=MAX_QUEUE_DEPTH)
        params.declare("poll_period", 0.5, "s between graph polls for new topics (0 = 0.5)",
                       lo=0.0, hi=3600.0)
        params.declare("flush_interval", 1.0, "most s a message waits in an unflushed chunk",
                       lo=0.0, hi=3600.0, lo_open=True)
        params.declare("include_hidden", False, "also record hidden topics")
        params.refuse_unknown_overrides()

        def value(name: str) -> Any:
            return node.get_parameter(name).value

        return cls(
            output=value("output") or time.strftime("bags/run_%Y%m%d_%H%M%S"),
            topics=strings(node, "topics"),
            exclude=strings(node, "exclude", DEFAULT_EXCLUDE),
            compression=str(value("compression")),
            qos_override_reliable=bool(value("qos_override_reliable")),
            queue_depth=int(value("queue_depth")),
            poll_period=float(value("poll_period")),
            flush_interval=float(value("flush_interval")),
            include_hidden=bool(value("include_hidden")),
            # rclpy declares use_sim_time on every node; rosbag2's --use-sim-time sets it too.
            use_sim_time=bool(value("use_sim_time")),
        )


@dataclass(frozen=True)
class PlayerParameters:
    """The player's parameters (the node's docstring says what each does)."""

    bag: str
    topics: list[str]  # empty ones dropped
    remap: list[str]
    # the timing: bag time runs `rate` times the monotonic clock, from `start_offset` s on
    rate: float
    start_offset: float
    loop: bool
    delay: float  # s before each play
    wait_for_subscribers: float  # s
    clock: bool
    clock_period: float  # s, 1 / clock_frequency
    queue_depth: int

    @classmethod
    def declare(cls, node: Node) -> PlayerParameters:
        params = NodeParameters(node)
        bag = str(params.declare("bag", "", "bag folder or .mcap file (required)"))
        rate = float(params.declare("rate", 1.0, "playback speed factor", lo=0.0,
                                    hi=MAX_RATE, lo_open=True))
        loop = bool(params.declare("loop", False, "start over at the end"))
        start_offset = float(params.declare(
            "start_offset", 0.0, "s into the bag to start at", lo=0.0, hi=MAX_SECONDS))
        declare_strings(node, "topics", "topics to play; empty = all")
        declare_strings(node, "remap", "from:=to topic renames")
        clock = bool(params.declare("clock", True, "publish /clock from the bag time"))
        clock_period = 1.0 / params.declare(
            "clock_frequency", 100.0, "/clock messages per s", lo=0.0, hi=1e9,
            lo_open=True)
        wait = float(params.declare(
            "wait_for_subscribers", 0.0, "s to wait for a subscriber on every topic", lo=0.0,
            hi=3600.0))
        delay = float(params.declare("delay", 0.0, "s to sleep before each play",
                                     lo=0.0, hi=3600.0))
        depth = int(params.declare("queue_depth", 1000, "KEEP_LAST depth of each volatile "
                                   "publisher", lo=1, hi=MAX_QUEUE_DEPTH))
        params.refuse_unknown_overrides()
        if not bag:
            raise BagError("bag", "parameter is required (a bag folder or .mcap file)")
        return cls(bag=bag, topics=[t for t in strings(node, "topics") if t],
                   remap=[r for r in strings(node, "remap") if r], rate=rate,
                   start_offset=start_offset, loop=loop, delay=delay,
                   wait_for_subscribers=wait, clock=clock, clock_period=clock_period,
                   queue_depth=depth)


def message_class(msgtype: str) -> Any:
    """The Python class of ``pkg/msg/Type`` (raises ImportError/AttributeError if absent)."""
    pkg, ns, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.{ns}"), name)


def take_queued(sub: Subscription) -> Iterator[tuple[Any, Any]]:
    """(message, info) of every message already queued on `sub`, taken now."""
    while True:
        # What rclpy's executor does to take a message (there is no public take).
        with sub.handle:
            taken = sub.handle.take_message(sub.msg_type, sub.raw)
        if taken is None:
            return
        yield taken


def record_until(node: Node, stop: StopSignals, drain: Callable[[SpinOnce], None],
                 subs: Iterable[Subscription]) -> None:
    """The recorder's run: spin `node` until `stop`, `drain` what is still on its way, then
    take every message still queued on `subs` through its callback. The middleware has
    acknowledged those to their publishers, so they are the bag's however far a starved
    process fell behind (a wait for a quiet spell alone would end with them untaken). The
    executor is shut down at the end: left to the garbage collector after rclpy's shutdown,
    its __del__ prints a traceback."""
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)

    def spin_once(timeout: float) -> None:
        executor.spin_once(timeout_sec=timeout)

    try:
        spin_until(spin_once, stop)
        drain(spin_once)
        for sub in list(subs):
            for data, info in take_queued(sub):
                sub.callback(data, info)
    finally:
        executor.shutdown()


@contextlib.contextmanager
def serving(node: Node, stop: StopSignals) -> Iterator[None]:
    """The node's services (its parameters: `ros2 param get/set` is answered, a set refused
    as read-only) answered in a thread while the main thread works."""
    done = threading.Event()
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)

    def serve() -> None:
        while not done.is_set() and not stop:
            executor.spin_once(timeout_sec=0.1)

    thread = threading.Thread(target=serve, name=f"{node.get_name()}-services", daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()
        executor.shutdown()
