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
import sys
from collections.abc import Callable
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rclpy.subscription import Subscription
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
from rosgraph_msgs.msg import Clock as ClockMessage

from lbcs_ros.bag import BagError, BagWriter
from lbcs_ros.bag.qos import qos_to_dict, request_for_offers
from lbcs_ros.bag.recording import CLOCK_TOPIC, CLOCK_TYPE, Recording, TopicChoice
from lbcs_ros.io.distro import ros_distro
from lbcs_ros.ros.bag_nodes import RecorderParameters, message_class, record_until, take_queued
from lbcs_ros.ros.runner import StopSignals, first_line, run_node
from lbcs_ros.runtime.stamps import stamp_ns


class Recorder(Node):
    """Subscribes raw to the chosen topics and writes every message to a `BagWriter`."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("recorder", **kwargs)
        p = RecorderParameters.declare(self)  # every one start-up only
        self.choice = TopicChoice.of(p.topics, p.exclude, p.include_hidden)
        self.force_reliable = p.qos_override_reliable
        self.depth = p.queue_depth
        self._clock_sub: Subscription | None = None
        self.writer = BagWriter(p.output, compression=p.compression,
                                flush_interval=p.flush_interval, ros_distro=ros_distro())
        self.writer.open()
        self.recording = Recording(self.writer, sim_time=p.use_sim_time)
        self.sim_clock = self.recording.sim_clock
        self._subs: dict[str, Subscription] = {}
        self._skipped: set[str] = set()
        self.get_logger().info(
            f"recording to {self.recording.where}"
            + (" (log times on /clock: use_sim_time)" if self.sim_clock else ""))
        self._poll()
        # Steady: on sim time, timers would stop with /clock (and never start before it).
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(p.poll_period if p.poll_period > 0 else 0.5, self._poll, clock=steady)
        self.create_timer(min(0.25, self.writer.flush_interval / 2), self.writer.maybe_flush,
                          clock=steady)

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
            if not self.choice.subscribes(name, topic_or_service_is_hidden(name)):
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
                                          record=self.choice.records(CLOCK_TOPIC))

    def _on_clock(self, data: bytes, info: Any) -> None:
        value = stamp_ns(deserialize_message(data, ClockMessage).clock)
        if self.recording.clock(data, value, info, self.choice.records(CLOCK_TOPIC)):
            self.get_logger().info(f"first {CLOCK_TOPIC} at {value * 1e-9:.9g} s: what was "
                                   "received before it is logged at this time")

    def _make_callback(self, topic: str) -> Callable[[bytes, Any], None]:
        message = self.recording.message
        if self.sim_clock is None:
            return lambda data, info: message(topic, data, info)

        def callback(data: bytes, info: Any) -> None:
            if self._clock_sub is not None:  # every /clock queued first: its time is known
                for taken in take_queued(self._clock_sub):
                    self._on_clock(*taken)
            message(topic, data, info)

        return callback

    def finish(self) -> str:
        """Stop subscribing, close the bag and return the closing log line."""
        for sub in self._subs.values():
            self.destroy_subscription(sub)
        self._subs.clear()
        self._clock_sub = None
        if dropped := self.recording.drop_held():
            self.get_logger().warning(f"use_sim_time: no {CLOCK_TOPIC} received; {dropped} "
                                      "messages not recorded (they have no ROS time)")
        self.writer.close()
        return self.recording.summary(self.choice)


def main(args: list[str] | None = None) -> int:
    """Run the recorder until SIGINT/SIGTERM; 0 on a clean finish, 2 on a bad setup."""

    def record(node: Recorder, stop: StopSignals) -> int:
        try:
            record_until(node, stop, node.recording.drain, node._subs.values())
            node.get_logger().info(node.finish())
        except (OSError, BagError) as exc:  # disk full, output removed under us
            node.get_logger().error(f"recording stopped: {first_line(exc)}")
            return 1
        return 0

    def close(node: Recorder) -> None:
        if node.writer.is_open:
            with contextlib.suppress(OSError, BagError):
                node.writer.close()

    return run_node("recorder", Recorder, args, record, cleanup=close)


if __name__ == "__main__":
    sys.exit(main())
