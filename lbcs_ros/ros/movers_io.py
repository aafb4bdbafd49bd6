# SPDX-License-Identifier: Apache-2.0
"""The controller's moving obstacles, rclpy side: other robots' odometry and lbcs/tracks
into `ControlPath.movers` (`lbcs_ros.runtime.movers`).

Parameters (settable at run time): `other_robots` (odometry topics of the other robots,
absolute names such as /r2/odom), `other_robot_radii` (their protective radii, m: one per
topic, one for all, or none for our own robot_radius), `movers_timeout` (s). Each other
robot's nav_msgs/Odometry gives one disk: its pose, and its twist, whose linear part is in
the child frame (REP 105) and is rotated into the header's. A source is used in our odom
frame (the header.frame_id of our own odometry); in another frame through the /tf buffer
when a transform is known (`ros.tf_listener`, started on the first such message), else it
is not used and a throttled warning says why. lbcs/tracks (`ros.track_messages`) is the
source "tracks"; a malformed cloud is one warning line and dropped.

Clocks: in lockstep every simulator stamps step k with k dt, so the stamps of two robots
are on one clock, and the controller holds its answer to odom k until every other robot
that publishes has sent odometry of that time too (`hold`; at most movers_timeout wall s):
two lockstep pipelines then step together, each seeing the other where it is at that step.
In real time each simulator's clock starts at its own step 0, and two
started apart differ by a constant offset; so another robot's stamp is put on our odom
clock by `ClockOffset` (the detector's tracks are on ours already).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.subscription import Subscription
from rclpy.validate_full_topic_name import validate_full_topic_name
from sensor_msgs.msg import PointCloud2

from lbcs_ros.core.frames import quaternion_to_yaw
from lbcs_ros.core.potentials import FloatArray
from lbcs_ros.perception.transforms import NS, TransformBuffer, TransformError
from lbcs_ros.ros.params import StartupError
from lbcs_ros.ros.scan_messages import frame_name
from lbcs_ros.ros.tf_listener import TfListener
from lbcs_ros.ros.track_messages import TRACKS_QOS, TracksError, read_tracks
from lbcs_ros.runtime.movers import TRACKS, ClockOffset, Movers, planar_motion, robot_radii
from lbcs_ros.runtime.stamps import stamp_ns

if TYPE_CHECKING:
    from lbcs_ros.ros.nodes.controller import Controller

MAX_RADIUS = 100.0  # m: a protective radius beyond it is no robot


def topics_problem(node: Controller, topics: list[str]) -> str | None:
    """Why `topics` cannot be the other robots' odometry, or None."""
    own = node.resolve_topic_name("odom")
    seen: set[str] = set()
    for topic in topics:
        try:
            full = node.resolve_topic_name(topic)
            validate_full_topic_name(full)
        except Exception as exc:  # rclpy raises its own kinds for each rule
            return f"other_robots: {topic!r} is no topic name ({exc})"
        if full == own:
            return f"other_robots: {topic!r} is this controller's own odom"
        if full in seen:
            return f"other_robots: {topic!r} is listed twice"
        seen.add(full)
    return None


class MoversIn:
    """The other robots' odometry and lbcs/tracks, put into `node.path.movers`."""

    def __init__(self, node: Controller, qos: QoSProfile) -> None:
        self.node = node
        self.movers = Movers()  # the controller's ControlPath commands among them
        self.qos = qos
        self.frame: str | None = None  # our odom frame, from our own odometry
        self.own_stamp: float | None = None  # s: our newest odom's
        self.offsets: dict[str, ClockOffset] = {}
        self.last: dict[str, float] = {}  # s: each other robot's newest stamp (lockstep)
        self.parked: tuple[float, Any, Callable[[Any], None], float] | None = None
        self.buffer: TransformBuffer | None = None
        self.subs: dict[str, Subscription] = {}
        params = node.node_params
        own = float(node.params.scenario.robot_radius)
        self.timeout = float(params.declare(
            "movers_timeout", 1.0, "a moving obstacle's source (another robot's odometry, "
            "lbcs/tracks) not heard for longer than this (s, odom clock) is not used",
            lo=0.0, hi=3600.0, lo_open=True, on_change=self.set_timeout))
        topics = params.declare(
            "other_robots", [], "odometry topics of the other robots (absolute names, "
            "e.g. /r2/odom): each one a moving disk to avoid", texts=True,
            on_change=lambda v: self.set_robots(v, self.radii_given))
        self.radii_given = params.declare(
            "other_robot_radii", [], "protective radius of each other robot (m): one per "
            "topic, one for all, or none for our robot_radius", lo=0.0, hi=MAX_RADIUS,
            lo_open=True, on_change=lambda v: self.set_robots(self.topics, v))
        self.own_radius = own
        problem = topics_problem(node, topics)
        radii = robot_radii(topics, self.radii_given, own)
        if problem is not None or isinstance(radii, str):
            raise StartupError(f"parameter {problem or radii}")
        self.topics: list[str] = []
        self.radii: list[float] = []
        self.movers.set_timeout(self.timeout)
        self.set_robots(topics, self.radii_given)
        node.add_on_set_parameters_callback(self.validate)
        node.create_subscription(PointCloud2, "lbcs/tracks", self.on_tracks, TRACKS_QOS)
        if node.lockstep:
            node.create_timer(0.05, self.release, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def wall(self) -> float:
        return time.monotonic()

    def behind(self, t: float) -> str | None:
        """Lockstep: an other robot that publishes but has not reached time t yet."""
        for topic, sub in self.subs.items():
            if sub.get_publisher_count() and self.last.get(topic, -math.inf) < t - 1e-9:
                return topic
        return None

    def hold(self, t: float, pair: Any, answer: Callable[[Any], None]) -> bool:
        """Lockstep: park the answer to odom at t while another robot is behind (True), or
        go on (False); once it is, or after movers_timeout wall s, `answer(pair)` runs."""
        if not self.node.lockstep or not self.subs:
            return False
        if self.parked is not None and self.parked[0] == t:
            since = self.parked[3]
        else:
            since = self.wall()
        late = self.behind(t)
        if late is None:
            self.parked = None
            return False
        if self.wall() - since > self.timeout:
            self.node.get_logger().warning(
                f"{late}: no odometry of t = {t:.3f} s within {self.timeout:g} s "
                "(movers_timeout); answering without it", throttle_duration_sec=5.0)
            self.parked = None
            return False
        self.parked = (t, pair, answer, since)
        return True

    def release(self) -> None:
        if self.parked is not None:
            _, pair, answer, _ = self.parked
            answer(pair)  # parks it again while still behind

    def validate(self, changed: list[Parameter]) -> SetParametersResult:
        values = {p.name: p.value for p in changed}
        topics = list(values.get("other_robots", self.topics))
        radii = list(values.get("other_robot_radii", self.radii_given))
        if "other_robots" not in values and "other_robot_radii" not in values:
            return SetParametersResult(successful=True)
        if not all(isinstance(t, str) for t in topics):
            return SetParametersResult(successful=True)  # the type check says it
        problem = topics_problem(self.node, topics)
        if problem is None:
            given = robot_radii(topics, [float(r) for r in radii], self.own_radius)
            problem = given if isinstance(given, str) else None
        return SetParametersResult(successful=problem is None, reason=problem or "")

    def set_timeout(self, value: float) -> None:
        self.timeout = value
        self.movers.set_timeout(value)

    def set_robots(self, topics: list[str], radii_given: list[float]) -> None:
        radii = robot_radii(topics, radii_given, self.own_radius)
        assert not isinstance(radii, str), radii  # refused by `validate`
        self.radii_given = list(radii_given)
        for topic in list(self.subs):
            if topic not in topics:
                self.node.destroy_subscription(self.subs.pop(topic))
                self.movers.forget(topic)
                self.offsets.pop(topic, None)
        for topic in topics:
            if topic not in self.subs:
                self.subs[topic] = self.node.create_subscription(
                    Odometry, topic, lambda msg, t=topic: self.on_robot(t, msg), self.qos)
        self.topics, self.radii = list(topics), radii

    def own_odometry(self, msg: Odometry) -> None:
        self.frame = frame_name(msg.header.frame_id)
        self.own_stamp = stamp_ns(msg.header.stamp) * 1e-9

    def in_our_frame(self, source: str, frame: str, ns: int, disks: FloatArray
                     ) -> FloatArray | None:
        """`disks` [x, y, r, vx, vy] in `frame` re-expressed in our odom frame at ns, or None
        (said, throttled) while no transform is known."""
        if self.frame is None:
            return None  # our own odometry not heard yet: nothing to command anyway
        if frame == self.frame:
            return disks
        if self.buffer is None:
            self.buffer = TransformBuffer(cache_ns=10 * NS)
            TfListener(self.node, self.buffer)
        try:
            pose = self.buffer.lookup_2d(self.frame, frame, ns)
        except TransformError as exc:
            self.node.get_logger().warning(
                f"{source}: in frame {frame!r}, not our odom frame {self.frame!r}, and no "
                f"transform is known ({exc}); not used", throttle_duration_sec=5.0)
            return None
        out = disks.copy()
        out[:, :2] = pose.apply(disks[:, :2])
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        out[:, 3] = c * disks[:, 3] - s * disks[:, 4]
        out[:, 4] = s * disks[:, 3] + c * disks[:, 4]
        return out

    def on_robot(self, topic: str, msg: Odometry) -> None:
        if topic not in self.subs:
            return  # unsubscribed meanwhile
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        tw = msg.twist.twist.linear
        values = (p.x, p.y, q.x, q.y, q.z, q.w, tw.x, tw.y)
        if not all(math.isfinite(v) for v in values):
            self.node.get_logger().warning(f"{topic}: odometry not finite; dropped",
                                           throttle_duration_sec=5.0)
            return
        yaw = quaternion_to_yaw(q.x, q.y, q.z, q.w)
        vx, vy = planar_motion(yaw, tw.x, tw.y)
        radius = self.radii[self.topics.index(topic)]
        ns = stamp_ns(msg.header.stamp)
        disks = self.in_our_frame(topic, frame_name(msg.header.frame_id), ns,
                                  np.array([[p.x, p.y, radius, vx, vy]]))
        if disks is None or self.own_stamp is None:
            return
        t_s = ns * 1e-9
        self.last[topic] = max(self.last.get(topic, -math.inf), t_s)
        if not self.node.lockstep:
            t_s = self.offsets.setdefault(topic, ClockOffset()).mapped(self.own_stamp, t_s)
        self.movers.put(topic, t_s, disks)
        if self.parked is not None and self.behind(self.parked[0]) is None:
            self.release()

    def on_tracks(self, msg: PointCloud2) -> None:
        try:
            ns, frame, disks = read_tracks(msg)
        except TracksError as exc:
            self.node.get_logger().warning(f"{exc}; dropped", throttle_duration_sec=5.0)
            return
        disks = self.in_our_frame(TRACKS, frame_name(frame), ns, disks)
        if disks is not None:
            self.movers.put(TRACKS, ns * 1e-9, disks)
