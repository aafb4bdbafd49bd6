# SPDX-License-Identifier: Apache-2.0
"""``player`` node: republish a bag's messages with their original timing.

Parameters:
  bag (string)                  bag folder or ``.mcap`` file (required)
  rate (double)                 playback speed factor (default 1.0)
  loop (bool)                   start over at the end (default false)
  start_offset (double)         seconds into the bag to start at (default 0)
  topics (string[])             topics to play; empty = all
  remap (string[])              ``from:=to`` topic renames
  clock (bool)                  publish ``/clock`` from the bag time (default true)
  clock_frequency (double)      ``/clock`` messages per second (default 100)
  wait_for_subscribers (double) seconds to wait for a subscriber on every topic (default 0)
  delay (double)                seconds to sleep before each play (default 0, as rosbag2's
                                ``--delay``): a publisher sees a subscriber before the
                                subscriber's end of the match is made, and a volatile
                                subscriber drops what it is sent until then
  queue_depth (int)             KEEP_LAST depth of each volatile publisher (default 1000)

Every number has a finite range (``ros2 param describe``); a value out of it, NaN or inf,
or a parameter the node does not have, stops it with one line and exit status 2; every
parameter is start-up only (read-only at run time).

Messages are paced by their log times, scaled by ``rate``: a bag recorded in wall time
plays in wall time, and one recorded on ``/clock`` (the recorder's ``use_sim_time``, as the
lockstep demo does) takes its simulated time to play. ``/clock`` follows the bag's time; a
bag that holds ``/clock`` plays its own, so nodes with ``use_sim_time`` follow the run.

Each message is published as the stored CDR bytes, with the recorded type and QoS. A
damaged bag plays what is readable after a one-line warning. A bag that cannot be opened
at all ends the process with one line on stderr and exit code 2.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from typing import Any

from rclpy.exceptions import InvalidTopicNameException
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile

from lbcs_ros.bag import BagError, BagReader
from lbcs_ros.bag.playback import parse_remaps, play_once, sleep_unless
from lbcs_ros.bag.qos import offer_for_recorded
from lbcs_ros.bag.recording import CLOCK_TOPIC, CLOCK_TYPE
from lbcs_ros.ros.bag_nodes import PlayerParameters, message_class, serving
from lbcs_ros.ros.runner import StopSignals, first_line, run_node, wait_for_acknowledgements
from lbcs_ros.runtime.stamps import ns_parts


@dataclass
class _Output:
    topic: str  # as remapped, unresolved
    publisher: Publisher


class Player(Node):
    """Opens the bag and owns one publisher per played topic; `play` does the timing."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("player", **kwargs)
        self.p = p = PlayerParameters.declare(self)  # every one start-up only
        remaps = parse_remaps(p.remap)
        self.reader = BagReader(p.bag, tolerant=True).open()
        self._warned: set[str] = set()
        self._warn_new()
        self.bag_start_ns = self.reader.info().start_ns
        missing = sorted(set(p.topics) - set(self.reader.topics))
        if missing:
            self.get_logger().warning(f"not in the bag: {', '.join(missing)}")

        self.outputs: dict[str, _Output] = {}  # by the bag's topic name
        for name, topic in sorted(self.reader.topics.items()):
            if p.topics and name not in p.topics:
                continue
            try:
                cls = message_class(topic.msgtype)
            except (ImportError, AttributeError, ValueError):
                self.get_logger().warning(f"{name}: type {topic.msgtype!r} not installed; skipped")
                continue
            qos, warning = offer_for_recorded(topic.offered_qos_profiles, depth=p.queue_depth)
            if warning:
                self.get_logger().warning(f"{name}: {warning}")
            out_topic = remaps.get(name, name)
            try:
                publisher = self.create_publisher(cls, out_topic, qos)
            except (InvalidTopicNameException, ValueError) as exc:
                where = f"remap {name}:={out_topic}" if name in remaps else name
                raise BagError(where, f"not a valid topic name ({first_line(exc)})") from None
            self.outputs[name] = _Output(out_topic, publisher)
        self.clock_pub: Publisher | None = None
        if p.clock:
            if any(o.topic == CLOCK_TOPIC for o in self.outputs.values()):
                self.get_logger().info("the bag has /clock: playing it, not generating one")
            else:
                clock_cls = message_class(CLOCK_TYPE)
                self.clock_pub = self.create_publisher(clock_cls, CLOCK_TOPIC, QoSProfile(depth=10))
                self._clock_msg = clock_cls()
        self.published = 0

    def _warn_new(self) -> None:
        for warning in self.reader.warnings:
            if warning not in self._warned:
                self._warned.add(warning)
                self.get_logger().warning(warning)

    def _publish_clock(self, bag_ns: int) -> None:
        assert self.clock_pub is not None
        self._clock_msg.clock.sec, self._clock_msg.clock.nanosec = ns_parts(bag_ns)
        self.clock_pub.publish(self._clock_msg)

    def _publish(self, topic: str, data: bytes) -> None:
        self.outputs[topic].publisher.publish(data)

    def wait_for_subscribers(self, stop: StopSignals) -> None:
        """Wait (up to `wait_for_subscribers` s) until every publisher has a subscriber."""
        wait = self.p.wait_for_subscribers
        if wait <= 0 or not self.outputs:
            return
        deadline = time.monotonic() + wait
        while not stop and time.monotonic() < deadline:
            if all(o.publisher.get_subscription_count() for o in self.outputs.values()):
                return
            time.sleep(0.02)
        if not stop:
            lonely = [o.topic for o in self.outputs.values()
                      if not o.publisher.get_subscription_count()]
            self.get_logger().warning(f"no subscriber after {wait:g} s on {', '.join(lonely)}; "
                                      "playing")

    def play(self, stop: StopSignals) -> None:
        """Play the bag once (or until `stop`, forever with ``loop``)."""
        begin = self.bag_start_ns + int(self.p.start_offset * 1e9)
        topics = list(self.outputs)
        clock = self._publish_clock if self.clock_pub is not None else None
        while sleep_unless(self.p.delay, stop):
            self.published += play_once(self.reader.messages(topics), begin, self.p.rate, stop,
                                        self._publish, clock, self.p.clock_period)
            self._warn_new()
            if not self.p.loop or not topics:
                break

    def linger(self, timeout: float = 5.0) -> None:
        """Wait until reliable subscribers acknowledged everything (bounded)."""
        wait_for_acknowledgements([o.publisher for o in self.outputs.values()], timeout)


def main(args: list[str] | None = None) -> int:
    """Play the bag; 0 when done or stopped by SIGINT/SIGTERM, 2 when it cannot start."""

    def play(node: Player, stop: StopSignals) -> int:
        with serving(node, stop):
            node.wait_for_subscribers(stop)
            node.play(stop)
            if not stop:
                node.linger()
        node.get_logger().info(f"played {node.published} messages from {node.reader.path}")
        return 0

    return run_node("player", Player, args, play)


if __name__ == "__main__":
    sys.exit(main())
