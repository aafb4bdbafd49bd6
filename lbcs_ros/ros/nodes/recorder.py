# SPDX-License-Identifier: Apache-2.0
"""``recorder`` node: record topics to an MCAP bag in the rosbag2 layout.

Parameters:
  output (string)          bag folder (or a ``.mcap`` file); default ``bags/run_<timestamp>``
  topics (string[])        topics to record; empty = every topic discovered
  exclude (string[])       topics never recorded; default ``/rosout``, ``/parameter_events``
                           (``['']`` for none: rcl reads ``[]`` as unset)
  compression (string)     ``zstd`` | ``lz4`` | ``none``
  qos_override_reliable    subscribe reliable even where a publisher is best effort
  queue_depth (int)        KEEP_LAST depth of each subscription (default 1000)
  poll_period (double)     seconds between graph polls for new topics (default 0.5)
  flush_interval (double)  most seconds a message waits in an unflushed chunk (default 1.0)
  include_hidden (bool)    also record hidden topics (names starting with ``_``)
  use_sim_time (bool)      log times on the ROS clock (``/clock``), as
                           ``ros2 bag record --use-sim-time`` (see below)

Every number has a finite range (``ros2 param describe``); a value out of it, NaN or inf,
or a parameter the node does not have, stops it with one line and exit status 2; every
parameter is start-up only (read-only at run time).

With ``use_sim_time`` each message's log time is the ROS clock, the last ``/clock``, when it
was received (`lbcs_ros.bag.simtime`), so a simulated run is recorded in simulated time and
the bag's start, duration and metadata.yaml follow. ``/clock`` is subscribed to even when it
is not recorded. Messages received before the first ``/clock`` are held and written with
its time (one log line says how many); if no ``/clock`` comes they are dropped, with a
warning. The recorder's own timers run on the steady clock either way.

Each topic is subscribed with QoS matched to its publishers (reliable/transient-local
only when every publisher is), so latched topics are recorded. SIGINT or SIGTERM finishes
the bag (summary, index, metadata.yaml) and exits 0.
"""

from __future__ import annotations

import contextlib
import importlib
import sys
import time
from collections.abc import Callable
from typing import Any, TypeVar

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterUninitializedException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from rclpy.subscription import Subscription
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
from rosgraph_msgs.msg import Clock as ClockMessage

from lbcs_ros.bag import BagError, BagWriter
from lbcs_ros.bag.qos import qos_to_dict, request_for_offers
from lbcs_ros.bag.simtime import SimClock
from lbcs_ros.bag.writer import COMPRESSIONS
from lbcs_ros.io.distro import ros_distro
from lbcs_ros.ros.params import NodeParameters, StartupError
from lbcs_ros.ros.runner import StopSignals, first_line, run_node, spin_until
from lbcs_ros.runtime.stamps import stamp_ns

N = TypeVar("N", bound=Node)

DEFAULT_EXCLUDE = ["/rosout", "/parameter_events"]
CLOCK_TOPIC = "/clock"
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"

# (topic, data, source stamp, sequence) of a message waiting for the first /clock
_Held = tuple[str, bytes, int, int]


MAX_QUEUE_DEPTH = 1_000_000  # queue_depth of the recorder and the player


def declare_strings(node: Node, name: str, description: str) -> None:
    """A start-up-only list of strings with no default (rcl reads `-p name:=[]` as unset)."""
    node.declare_parameter(name, Parameter.Type.STRING_ARRAY, ParameterDescriptor(
        description=description + " [start-up only]", read_only=True))


def bag_node(cls: Callable[[], N]) -> Callable[[], N]:
    """`cls` for `run_node`: a bad parameter (`StartupError`) as its one-line BagError."""

    def make() -> N:
        try:
            return cls()
        except StartupError as exc:
            where, _, reason = str(exc).partition(": ")
            raise BagError(where, reason) from None

    return make


def message_class(msgtype: str) -> Any:
    """The Python class of ``pkg/msg/Type`` (raises ImportError/AttributeError if absent)."""
    pkg, ns, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.{ns}"), name)


def _absolute(topic: str) -> str:
    return topic if topic.startswith("/") else "/" + topic


def _info_fields(info: Any) -> tuple[int, int, int]:
    """(received, source, sequence) of a message; now for a receive stamp the rmw lacks."""
    if not isinstance(info, dict):
        return time.time_ns(), 0, 0
    received = info.get("received_timestamp") or time.time_ns()
    return received, info.get("source_timestamp") or 0, info.get("publication_sequence_number") or 0


class Recorder(Node):
    """Subscribes raw to the chosen topics and writes every message to a `BagWriter`."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("recorder", **kwargs)
        params = NodeParameters(self)  # every parameter start-up only: read-only at run time
        params.declare("output", "", "bag folder or .mcap file (default bags/run_<time>)")
        declare_strings(self, "topics", "topics to record; empty = every topic discovered")
        declare_strings(self, "exclude", "topics never recorded")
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

        output = self._param("output") or time.strftime("bags/run_%Y%m%d_%H%M%S")
        self.wanted = {_absolute(t) for t in self._strings("topics", []) if t}
        self.exclude = {_absolute(t) for t in self._strings("exclude", DEFAULT_EXCLUDE) if t}
        self.force_reliable = bool(self._param("qos_override_reliable"))
        self.depth = int(self._param("queue_depth"))
        self.include_hidden = bool(self._param("include_hidden"))
        # rclpy declares use_sim_time on every node; rosbag2's --use-sim-time sets it too.
        self.sim_clock: SimClock[_Held] | None = (
            SimClock() if bool(self._param("use_sim_time")) else None)
        self._clock_sub: Subscription | None = None
        self.writer = BagWriter(
            output,
            compression=str(self._param("compression")),
            flush_interval=float(self._param("flush_interval")),
            ros_distro=ros_distro(),
        )
        self.writer.open()
        self._subs: dict[str, Subscription] = {}
        self._skipped: set[str] = set()
        self.get_logger().info(
            f"recording to {self.writer.folder or self.writer.mcap_path}"
            + (" (log times on /clock: use_sim_time)" if self.sim_clock else ""))
        self._poll()
        poll = float(self._param("poll_period"))
        # Steady: on sim time, timers would stop with /clock (and never start before it).
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(poll if poll > 0 else 0.5, self._poll, clock=steady)
        self.create_timer(min(0.25, self.writer.flush_interval / 2), self._flush, clock=steady)

    def _param(self, name: str) -> Any:
        return self.get_parameter(name).value

    def _strings(self, name: str, default: list[str]) -> list[str]:
        # rcl turns `-p name:=[]` into "not set"; pass `['']` to mean an empty list.
        try:
            value = self.get_parameter(name).value
        except ParameterUninitializedException:
            return list(default)
        return [str(v) for v in value]

    def _records(self, name: str) -> bool:
        return name not in self.exclude and (not self.wanted or name in self.wanted)

    def _poll(self) -> None:
        """Subscribe to topics that have appeared since the last poll (/clock first)."""
        found = sorted(self.get_topic_names_and_types(), key=lambda nt: nt[0] != CLOCK_TOPIC)
        for name, types in found:
            if name in self._subs or name in self._skipped:
                continue
            if name == CLOCK_TOPIC and self.sim_clock is not None:
                infos = self.get_publishers_info_by_topic(name)
                if infos:
                    self._subscribe_clock(types, infos)
                continue
            if name in self.exclude:
                continue
            if self.wanted and name not in self.wanted:
                continue
            if not self.wanted and not self.include_hidden and topic_or_service_is_hidden(name):
                continue
            infos = self.get_publishers_info_by_topic(name)
            if not infos:
                continue  # only subscribers so far: no QoS to match yet
            self._subscribe(name, types, infos)

    def _subscribe(self, name: str, types: list[str], infos: list[Any],
                   callback: Callable[[bytes, Any], None] | None = None,
                   record: bool = True) -> Subscription | None:
        msgtype = types[0]
        if len(types) > 1:
            self.get_logger().warning(f"{name}: several types {types}; recording {msgtype}")
        try:
            cls = message_class(msgtype)
            offers = [qos_to_dict(i.qos_profile) for i in infos if i.topic_type == msgtype]
            if record:
                self.writer.add_topic(name, msgtype, offered_qos_profiles=offers)
        except (ImportError, AttributeError, ValueError, BagError) as exc:
            self._skipped.add(name)
            self.get_logger().warning(f"{name}: not recorded ({exc})")
            return None
        profile, warnings = request_for_offers(
            offers, depth=self.depth, force_reliable=self.force_reliable
        )
        for warning in warnings:
            self.get_logger().warning(f"{name}: {warning}")
        sub = self.create_subscription(
            cls, name, callback or self._make_callback(name), profile, raw=True
        )
        self._subs[name] = sub
        self.get_logger().info(
            f"{'recording' if record else 'following'} {name} [{msgtype}] "
            f"{profile.reliability.name.lower()}, {profile.durability.name.lower()}"
        )
        return sub

    def _subscribe_clock(self, types: list[str], infos: list[Any]) -> None:
        """use_sim_time: /clock sets the log times (and is recorded when wanted)."""
        if types[0] != CLOCK_TYPE:
            self._skipped.add(CLOCK_TOPIC)
            self.get_logger().error(f"{CLOCK_TOPIC}: type {types[0]}, not {CLOCK_TYPE}: "
                                    "no ROS time to record on")
            return
        self._clock_sub = self._subscribe(CLOCK_TOPIC, types, infos, self._on_clock,
                                          record=self._records(CLOCK_TOPIC))

    def _on_clock(self, data: bytes, info: Any) -> None:
        assert self.sim_clock is not None
        received, source, sequence = _info_fields(info)
        stamp = deserialize_message(data, ClockMessage).clock
        value = stamp_ns(stamp)
        first = not self.sim_clock.started
        held = self.sim_clock.tick(received, value)
        for topic, payload, held_source, held_sequence in held:
            self.writer.write(topic, payload, value, held_source or value, held_sequence)
        if first:
            self.get_logger().info(f"first {CLOCK_TOPIC} at {value * 1e-9:.9g} s: what was "
                                   "received before it is logged at this time")
        if self._records(CLOCK_TOPIC):
            self.writer.write(CLOCK_TOPIC, data, value, source or value, sequence)

    def _take_clock(self) -> None:
        """Take every /clock already queued, so the next message's stamp is known."""
        sub = self._clock_sub
        if sub is None:
            return
        while True:
            # What rclpy's executor does to take a message (there is no public take).
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
            if taken is None:
                return
            self._on_clock(*taken)

    def _make_callback(self, topic: str) -> Callable[[bytes, Any], None]:
        write = self.writer.write
        sim_clock = self.sim_clock

        def callback(data: bytes, info: Any) -> None:
            # The middleware's receive stamp is what rosbag2 (Jazzy) logs; fall back to now.
            received, source, sequence = _info_fields(info)
            if sim_clock is None:
                write(topic, data, received, source or received, sequence)
                return
            self._take_clock()
            log_time = sim_clock.stamp(received)
            if log_time is None:
                sim_clock.hold((topic, data, source, sequence))
                return
            write(topic, data, log_time, source or log_time, sequence)

        return callback

    def _flush(self) -> None:
        self.writer.maybe_flush()

    def drain(self, spin_once: Callable[[float], None], limit: float = 1.0) -> None:
        """Take what the middleware already queued, until 0.1 s pass without a message."""
        deadline = time.monotonic() + limit
        quiet_since = time.monotonic()
        count = self.writer.message_count
        while time.monotonic() < deadline and time.monotonic() - quiet_since < 0.1:
            spin_once(0.02)
            if self.writer.message_count != count:
                count = self.writer.message_count
                quiet_since = time.monotonic()

    def finish(self) -> str:
        """Stop subscribing, close the bag and return the closing log line."""
        for sub in self._subs.values():
            self.destroy_subscription(sub)
        self._subs.clear()
        self._clock_sub = None
        if self.sim_clock is not None and (dropped := self.sim_clock.drop_held()):
            self.get_logger().warning(f"use_sim_time: no {CLOCK_TOPIC} received; {dropped} "
                                      "messages not recorded (they have no ROS time)")
        self.writer.close()
        counts = ", ".join(f"{t} {m.message_count}" for t, m in sorted(self.writer.topics.items()))
        missing = sorted(self.wanted - set(self.writer.topics))
        where = self.writer.folder or self.writer.mcap_path
        line = (
            f"recorded {self.writer.message_count} messages on {len(self.writer.topics)} topics"
            f" to {where}"
        )
        line += f" ({counts})" if counts else ""
        if self.sim_clock is not None and self.sim_clock.started:
            line += (f"; log times on {CLOCK_TOPIC}, {self.sim_clock.early} messages received "
                     "before the first logged at its time")
        return line + (f"; never seen: {', '.join(missing)}" if missing else "")


def main(args: list[str] | None = None) -> int:
    """Run the recorder until SIGINT/SIGTERM; 0 on a clean finish, 2 on a bad setup."""

    def record(node: Recorder, stop: StopSignals) -> int:
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        try:
            spin_until(lambda timeout: executor.spin_once(timeout_sec=timeout), stop)
            node.drain(lambda timeout: executor.spin_once(timeout_sec=timeout))
            node.get_logger().info(node.finish())
        except (OSError, BagError) as exc:  # disk full, output removed under us
            node.get_logger().error(f"recording stopped: {first_line(exc)}")
            return 1
        return 0

    def close(node: Recorder) -> None:
        if node.writer.is_open:
            with contextlib.suppress(OSError, BagError):
                node.writer.close()

    return run_node("recorder", bag_node(Recorder), args, record, cleanup=close)


if __name__ == "__main__":
    sys.exit(main())
