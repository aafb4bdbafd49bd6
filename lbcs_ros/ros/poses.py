# SPDX-License-Identifier: Apache-2.0
"""Odometry in, stamps out: the paper's pose from nav_msgs/Odometry, times as stamps."""

from __future__ import annotations

from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry
from rclpy.node import Node

from lbcs_ros.runtime.safety import pose_from_odometry
from lbcs_ros.runtime.stamps import ns_parts, seconds_ns


def seconds_to_stamp(t: float) -> Time:
    """Simulation time t (seconds) as a message stamp."""
    return ns_to_stamp(seconds_ns(t))


def ns_to_stamp(ns: int) -> Time:
    """A time in ns as a message stamp."""
    sec, nanosec = ns_parts(ns)
    return Time(sec=sec, nanosec=nanosec)


def odometry_pose(msg: Odometry, offset: float = 0.0) -> tuple[float, float, float] | None:
    """The paper's (x, y, theta) from odometry, or None if it is no pose (`pose_from_odometry`).

    `offset` moves a pose reported at the rear axle forward to the vehicle's centre.
    """
    p = msg.pose.pose.position
    q = msg.pose.pose.orientation
    return pose_from_odometry(p.x, p.y, q.x, q.y, q.z, q.w, offset)


def checked_pose(node: Node, msg: Odometry, offset: float) -> tuple[float, float, float] | None:
    """`odometry_pose`, with a throttled warning when the pose is not finite.

    NaN or inf odometry is dropped here, so it never reaches a command or a landmark.
    """
    pose = odometry_pose(msg, offset)
    if pose is None:
        node.get_logger().warning("odom: ignoring a pose with NaN or inf (or a quaternion of "
                                  "zero norm)", throttle_duration_sec=5.0)
    return pose
