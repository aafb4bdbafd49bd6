# SPDX-License-Identifier: Apache-2.0
"""The simulator's transforms (REP 105): odom -> base_link on /tf, optionally map -> odom.

`tf2_msgs` has no PyPI wheel: a ROS 2 install has it, and `scripts/ros2_tools.sh` builds it
into a venv from its interface definition. Without it the simulator warns once and runs
without /tf.
"""

from __future__ import annotations

from typing import Any

from builtin_interfaces.msg import Time
from geometry_msgs.msg import TransformStamped
from rclpy.node import Node

from lbcs_ros.ros.qos import LATCHED_QOS, STREAM_QOS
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


class TfBroadcaster:
    """odom -> base_link on /tf, each pose once; an identity map -> odom on /tf_static.

    The static transform is published once, latched, as tf2's StaticTransformBroadcaster
    does (Nav2's loopback simulator publishes the same identity on /tf, where it can move
    with an initial pose; here it never moves).
    """

    def __init__(self, node: Node, frame_id: str, child_frame_id: str,
                 map_frame_id: str | None) -> None:
        self.node = node
        self.pub: Any = None
        self.last_ns: int | None = None
        cls, why = tf_message_class()
        if cls is None:
            node.get_logger().warning(f"{why}: running without /tf")
            return
        try:
            self.pub = node.create_publisher(cls, "/tf", TF_QOS)
            if map_frame_id:
                self.static_pub = node.create_publisher(cls, "/tf_static", TF_STATIC_QOS)
                self.static_pub.publish(cls(transforms=[
                    transform(map_frame_id, frame_id, Time())]))
        except Exception as exc:  # the type support library did not load
            self.pub = None
            node.get_logger().warning(f"tf2_msgs cannot be used ({exc}): running without /tf")
            return
        self.msg = cls(transforms=[transform(frame_id, child_frame_id, Time())])
        self.body = self.msg.transforms[0]

    def publish(self, stamp: Time, x: float, y: float,
                quaternion: tuple[float, float, float, float]) -> None:
        """The body pose at `stamp`; a pose sent again with the same stamp is not repeated
        (tf2 drops it with a TF_REPEATED_DATA warning)."""
        ns = stamp_ns(stamp)
        if self.pub is None or ns == self.last_ns:
            return
        self.last_ns = ns
        self.body.header.stamp = stamp
        t = self.body.transform
        t.translation.x, t.translation.y = x, y
        r = t.rotation
        r.x, r.y, r.z, r.w = quaternion
        self.pub.publish(self.msg)
