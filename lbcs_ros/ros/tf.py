# SPDX-License-Identifier: Apache-2.0
"""The simulator's transforms (REP 105): odom -> base_link on /tf; map -> odom and
base_link -> laser.

`tf2_msgs` has no PyPI wheel: a ROS 2 install has it, and `scripts/ros2_tools.sh` builds it
into a venv from its interface definition. Without it the simulator warns once and runs
without /tf.

Everything static goes in one latched TFMessage on /tf_static: with transient local depth 1
a second message would replace the first for a subscriber that joins late, as tf2's
StaticTransformBroadcaster keeps all its transforms in one message for that reason. A
map -> odom that drifts is not static: it goes on /tf beside odom -> base_link, with the
same stamp.
"""

from __future__ import annotations

from typing import Any

from builtin_interfaces.msg import Time
from geometry_msgs.msg import TransformStamped
from rclpy.node import Node

from lbcs_ros.core.frames import yaw_to_quaternion
from lbcs_ros.perception.transforms import Pose2D
from lbcs_ros.ros.qos import LATCHED_QOS, STREAM_QOS
from lbcs_ros.ros.scan_messages import mounting_transform
from lbcs_ros.runtime.sim_world import MapOdom
from lbcs_ros.runtime.stamps import stamp_ns

# tf2_ros' DynamicBroadcasterQoS (keep last 100, reliable, volatile) and StaticBroadcasterQoS
# (keep last 1, reliable, transient local) are the nodes' stream and latched profiles.
TF_QOS = STREAM_QOS
TF_STATIC_QOS = LATCHED_QOS


def tf_message_class() -> tuple[Any, str]:
    """(tf2_msgs.msg.TFMessage, "") or (None, why it cannot be used)."""
    try:
        from tf2_msgs.msg import TFMessage
    except ImportError as exc:
        return None, f"tf2_msgs is not installed ({exc})"
    return TFMessage, ""


def transform(parent: str, child: str, stamp: Time) -> TransformStamped:
    """An identity transform from `parent` to `child`, to be refilled."""
    out = TransformStamped()
    out.header.frame_id = parent
    out.header.stamp = stamp
    out.child_frame_id = child
    out.transform.rotation.w = 1.0
    return out


def set_pose(out: TransformStamped, pose: Pose2D) -> None:
    t = out.transform
    t.translation.x, t.translation.y = float(pose.x), float(pose.y)
    r = t.rotation
    r.x, r.y, r.z, r.w = yaw_to_quaternion(float(pose.yaw))


class TfBroadcaster:
    """odom -> base_link on /tf, each pose once; map -> odom (when `map_frame_id` is given)
    on /tf_static, or on /tf with each pose when `map_odom` drifts; base_link -> laser (when
    `laser` is given) on /tf_static, in the same message as a static map -> odom."""

    def __init__(self, node: Node, frame_id: str, child_frame_id: str,
                 map_frame_id: str | None, map_odom: MapOdom | None = None,
                 laser: tuple[str, Pose2D] | None = None) -> None:
        self.node = node
        self.pub: Any = None
        self.static_pub: Any = None
        self.last_ns: int | None = None
        self.frame_id, self.child_frame_id = frame_id, child_frame_id
        self.map_frame_id = map_frame_id or None
        self.map_odom = map_odom or MapOdom()
        self.laser = laser
        cls, why = tf_message_class()
        if cls is None:
            node.get_logger().warning(f"{why}: running without /tf")
            return
        self.cls = cls
        self.drifting = self.map_frame_id is not None and self.map_odom.moving
        try:
            self.pub = node.create_publisher(cls, "/tf", TF_QOS)
            self.publish_static()
        except Exception as exc:  # the type support library did not load
            self.pub = None
            node.get_logger().warning(f"tf2_msgs cannot be used ({exc}): running without /tf")
            return
        self.msg = cls(transforms=[transform(frame_id, child_frame_id, Time())])
        self.body = self.msg.transforms[0]
        if self.drifting:
            assert self.map_frame_id is not None
            self.map_tf = transform(self.map_frame_id, frame_id, Time())
            self.msg.transforms.append(self.map_tf)

    def static_transforms(self) -> list[TransformStamped]:
        """What /tf_static holds (stamp 0: each holds at every time)."""
        out = []
        if self.map_frame_id is not None and not self.drifting:
            map_tf = transform(self.map_frame_id, self.frame_id, Time())
            set_pose(map_tf, self.map_odom.at(0.0))
            out.append(map_tf)
        if self.laser is not None:
            out.append(mounting_transform(self.child_frame_id, *self.laser))
        return out

    def publish_static(self) -> None:
        """The one /tf_static message, latched."""
        transforms = self.static_transforms()
        if not transforms:
            return
        if self.static_pub is None:
            self.static_pub = self.node.create_publisher(self.cls, "/tf_static",
                                                         TF_STATIC_QOS)
        self.static_pub.publish(self.cls(transforms=transforms))

    def publish(self, stamp: Time, x: float, y: float,
                quaternion: tuple[float, float, float, float], t: float = 0.0) -> None:
        """The body pose at `stamp` (sim time `t`) and a drifting map -> odom then; a pose
        sent again with the same stamp is not repeated (tf2 drops it with a
        TF_REPEATED_DATA warning)."""
        ns = stamp_ns(stamp)
        if self.pub is None or ns == self.last_ns:
            return
        self.last_ns = ns
        self.body.header.stamp = stamp
        tr = self.body.transform
        tr.translation.x, tr.translation.y = x, y
        r = tr.rotation
        r.x, r.y, r.z, r.w = quaternion
        if self.drifting:
            self.map_tf.header.stamp = stamp
            set_pose(self.map_tf, self.map_odom.at(t))
        self.pub.publish(self.msg)
