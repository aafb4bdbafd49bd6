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

import contextlib
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from rclpy.exceptions import InvalidTopicNameException, ParameterUninitializedException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile

from lbcs_ros.bag import BagError, BagReader
from lbcs_ros.bag.qos import offer_for_recorded
from lbcs_ros.ros.nodes.recorder import MAX_QUEUE_DEPTH, bag_node, declare_strings, message_class
from lbcs_ros.ros.params import NodeParameters
from lbcs_ros.ros.runner import StopSignals, first_line, run_node, wait_for_acknowledgements
from lbcs_ros.runtime.stamps import ns_parts

CLOCK_TOPIC = "/clock"
MAX_RATE = 1e6  # playback speed factors up to this
MAX_SECONDS = 1e9  # start_offset: about 31 years of bag


def parse_remaps(items: list[str]) -> dict[str, str]:
    """``["/a:=/b", ...]`` to ``{"/a": "/b"}``; raises BagError naming a bad entry."""
    out: dict[str, str] = {}
    for item in items:
        if not item:
            continue
        src, sep, dst = item.partition(":=")
        if not sep or not src.strip() or not dst.strip():
            raise BagError("remap", f"expected from:=to, got {item!r}")
        out[src.strip()] = dst.strip()
    return out


@dataclass
class _Output:
    topic: str
    publisher: Publisher


class Player(Node):
    """Opens the bag and owns one publisher per played topic; `play` does the timing."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("player", **kwargs)
        params = NodeParameters(self)  # every parameter start-up only: read-only at run time
        bag = str(params.declare("bag", "", "bag folder or .mcap file (required)"))
        self.rate = float(params.declare("rate", 1.0, "playback speed factor", lo=0.0,
                                         hi=MAX_RATE, lo_open=True))
        self.loop = bool(params.declare("loop", False, "start over at the end"))
        self.start_offset = float(params.declare(
            "start_offset", 0.0, "s into the bag to start at", lo=0.0, hi=MAX_SECONDS))
        declare_strings(self, "topics", "topics to play; empty = all")
        declare_strings(self, "remap", "from:=to topic renames")
        clock = bool(params.declare("clock", True, "publish /clock from the bag time"))
        self.clock_period = 1.0 / params.declare(
            "clock_frequency", 100.0, "/clock messages per s", lo=0.0, hi=1e9,
            lo_open=True)
        self.wait_subscribers = float(params.declare(
            "wait_for_subscribers", 0.0, "s to wait for a subscriber on every topic", lo=0.0,
            hi=3600.0))
        self.delay = float(params.declare("delay", 0.0, "s to sleep before each play",
                                          lo=0.0, hi=3600.0))
        depth = int(params.declare("queue_depth", 1000, "KEEP_LAST depth of each volatile "
                                   "publisher", lo=1, hi=MAX_QUEUE_DEPTH))
        params.refuse_unknown_overrides()
        if not bag:
            raise BagError("bag", "parameter is required (a bag folder or .mcap file)")
        remaps = parse_remaps(self._strings("remap"))

        self.reader = BagReader(bag, tolerant=True).open()
        self._warned: set[str] = set()
        self._warn_new()
        info = self.reader.info()
        self.bag_start_ns = info.start_ns
        self.bag_end_ns = info.end_ns
        wanted = set(self._strings("topics"))
        missing = sorted(wanted - set(self.reader.topics))
        if missing:
            self.get_logger().warning(f"not in the bag: {', '.join(missing)}")

        self.outputs: dict[str, _Output] = {}
        for name, topic in sorted(self.reader.topics.items()):
            if wanted and name not in wanted:
                continue
            try:
                cls = message_class(topic.msgtype)
            except (ImportError, AttributeError, ValueError):
                self.get_logger().warning(f"{name}: type {topic.msgtype!r} not installed; skipped")
                continue
            qos, warning = offer_for_recorded(topic.offered_qos_profiles, depth=depth)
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
        if clock:
            if any(o.topic == CLOCK_TOPIC for o in self.outputs.values()):
                self.get_logger().info("the bag has /clock: playing it, not generating one")
            else:
                clock_cls = message_class("rosgraph_msgs/msg/Clock")
                self.clock_pub = self.create_publisher(clock_cls, CLOCK_TOPIC, QoSProfile(depth=10))
                self._clock_msg = clock_cls()
        self.published = 0

    def _warn_new(self) -> None:
        for warning in self.reader.warnings:
            if warning not in self._warned:
                self._warned.add(warning)
                self.get_logger().warning(warning)

    def _strings(self, name: str) -> list[str]:
        # rcl turns `-p name:=[]` into "not set".
        try:
            value = self.get_parameter(name).value
        except ParameterUninitializedException:
            return []
        return [str(v) for v in value if str(v)]

    def _publish_clock(self, bag_ns: int) -> None:
        if self.clock_pub is None:
            return
        self._clock_msg.clock.sec, self._clock_msg.clock.nanosec = ns_parts(bag_ns)
        self.clock_pub.publish(self._clock_msg)

    def wait_for_subscribers(self, stop: StopSignals) -> None:
        """Wait (up to `wait_for_subscribers` s) until every publisher has a subscriber."""
        if self.wait_subscribers <= 0 or not self.outputs:
            return
        deadline = time.monotonic() + self.wait_subscribers
        while not stop and time.monotonic() < deadline:
            if all(o.publisher.get_subscription_count() for o in self.outputs.values()):
                return
            time.sleep(0.02)
        if not stop:
            lonely = [
                o.topic for o in self.outputs.values() if not o.publisher.get_subscription_count()
            ]
            self.get_logger().warning(
                f"no subscriber after {self.wait_subscribers:g} s on {', '.join(lonely)}; playing"
            )

    def play(self, stop: StopSignals) -> None:
        """Play the bag once (or until `stop`, forever with ``loop``)."""
        begin = self.bag_start_ns + int(self.start_offset * 1e9)
        topics = list(self.outputs)
        while not stop:
            end = time.monotonic() + self.delay
            while not stop and (left := end - time.monotonic()) > 0:
                time.sleep(min(left, 0.05))
            if stop:
                break
            self._play_once(begin, topics, stop)
            self._warn_new()
            if not self.loop or not topics:
                break

    def _play_once(self, begin: int, topics: list[str], stop: StopSignals) -> None:
        t0 = time.monotonic()
        next_clock = t0
        scale = 1e-9 / self.rate
        last_ns = begin
        for msg in self.reader.messages(topics):
            if msg.log_time_ns < begin:
                continue
            due = t0 + (msg.log_time_ns - begin) * scale
            while True:
                if stop:
                    return
                now = time.monotonic()
                if self.clock_pub is not None and now >= next_clock:
                    # Never past the message still to come (a late wake-up would put it
                    # ahead), so /clock never runs backwards when the message is played.
                    clock_ns = begin + int((now - t0) * self.rate * 1e9)
                    self._publish_clock(min(clock_ns, msg.log_time_ns))
                    next_clock = now + self.clock_period
                if now >= due:
                    break
                wake = min(due, next_clock) if self.clock_pub is not None else due
                time.sleep(max(0.0, min(wake - now, 0.05)))
            data = msg.data if isinstance(msg.data, bytes) else bytes(msg.data)
            self.outputs[msg.topic].publisher.publish(data)
            self.published += 1
            last_ns = msg.log_time_ns
        self._publish_clock(max(last_ns, begin))

    def linger(self, timeout: float = 5.0) -> None:
        """Wait until reliable subscribers acknowledged everything (bounded)."""
        wait_for_acknowledgements([out.publisher for out in self.outputs.values()], timeout)


@contextlib.contextmanager
def serving(node: Node, stop: StopSignals) -> Iterator[None]:
    """The node's services (its parameters: `ros2 param get/set` is answered, a set refused
    as read-only) answered in a thread while the main thread plays."""
    done = threading.Event()
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)

    def serve() -> None:
        while not done.is_set() and not stop:
            executor.spin_once(timeout_sec=0.1)

    thread = threading.Thread(target=serve, name="player-services", daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()
        executor.shutdown()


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

    return run_node("player", bag_node(Player), args, play)


if __name__ == "__main__":
    sys.exit(main())
