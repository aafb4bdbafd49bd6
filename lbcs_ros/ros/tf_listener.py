# SPDX-License-Identifier: Apache-2.0
"""/tf and /tf_static into a `TransformBuffer`, as tf2's TransformListener fills its buffer.

rclpy has no tf2_ros wheel (`lbcs_ros.ros.tf`); the buffer and the chaining are
`lbcs_ros.perception.transforms`, the messages `lbcs_ros.ros.scan_messages`. The QoS is
tf2's: /tf volatile, reliable, keep last 100 (DynamicListenerQoS); /tf_static transient
local, reliable, keep last 100 (StaticListenerQoS), so a listener that starts late still
gets every static transform. A transform the buffer refuses (not finite, a second parent)
is said once per reason.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from lbcs_ros.perception.transforms import TransformBuffer
from lbcs_ros.ros.qos import STREAM_QOS
from lbcs_ros.ros.scan_messages import add_transforms
from lbcs_ros.ros.tf import tf_message_class

# tf2's DynamicListenerQoS is the nodes' stream profile (keep last 100, reliable, volatile).
TF_LISTENER_QOS = STREAM_QOS
TF_STATIC_LISTENER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                                    reliability=ReliabilityPolicy.RELIABLE,
                                    durability=DurabilityPolicy.TRANSIENT_LOCAL)


class TfListener:
    """Fills `buffer` from /tf and /tf_static; `on_static` runs after each /tf_static
    message (a laser's mounting may have come). Without tf2_msgs it says so once and the
    buffer stays empty (a goal in map is then held, and said so)."""

    def __init__(self, node: Node, buffer: TransformBuffer,
                 on_static: Callable[[], None] | None = None) -> None:
        self.node = node
        self.buffer = buffer
        self.on_static = on_static
        self.said: set[str] = set()
        cls, why = tf_message_class()
        self.available = cls is not None
        if cls is None:
            node.get_logger().warning(f"{why}: /tf not heard (goals in map are held)")
            return
        node.create_subscription(cls, "/tf", self.on_tf, TF_LISTENER_QOS)
        node.create_subscription(cls, "/tf_static", self.on_tf_static, TF_STATIC_LISTENER_QOS)

    def on_tf(self, msg: Any) -> None:
        self.refused(add_transforms(self.buffer, msg, static=False), "/tf")

    def on_tf_static(self, msg: Any) -> None:
        self.refused(add_transforms(self.buffer, msg, static=True), "/tf_static")
        if self.on_static is not None:
            self.on_static()

    def refused(self, reasons: list[str], topic: str) -> None:
        for reason in reasons:
            if reason not in self.said:
                self.said.add(reason)
                self.node.get_logger().warning(f"{topic}: {reason}; ignored")
