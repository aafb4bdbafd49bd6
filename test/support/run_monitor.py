# SPDX-License-Identifier: Apache-2.0
"""A listener that keeps the pipeline's messages as `Streams`, to rebuild the run."""

from __future__ import annotations

from typing import Any

import numpy as np
from geometry_msgs.msg import PointStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile
from std_msgs.msg import Float64, Int32

from lbcs_ros.bag.streams import Streams
from lbcs_ros.core.frames import quaternion_to_yaw
from lbcs_ros.ros.cmd_vel import stamped_by_default
from lbcs_ros.ros.qos import STREAM_QOS
from lbcs_ros.runtime.stamps import stamp_ns

# A whole run deep: the monitor is no part of the lockstep loop, so on a loaded machine its
# process can fall more than STREAM_QOS's 100 messages behind it (seen: 51 of 4001 odoms
# lost at load 6 on 2 cores), and a KEEP_LAST reader cache drops the oldest.
MONITOR_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5000,
                         reliability=STREAM_QOS.reliability, durability=STREAM_QOS.durability)


class RunMonitor(Node):
    """Subscribes to odom, cmd_vel, action_landmark, lbcs/subsystem, lbcs/lyapunov and
    lbcs/guard_scale."""

    def __init__(self, stamped: bool | None = None, name: str = "lbcs_monitor",
                 **node_options: Any) -> None:
        super().__init__(name, **node_options)
        if stamped is None:  # as the nodes' default
            stamped = stamped_by_default()
        self.streams = Streams()
        self.create_subscription(Odometry, "odom", self.on_odom, MONITOR_QOS)
        # What the detector and controller publish: matched before the simulator starts.
        self.upstream = [
            self.create_subscription(TwistStamped if stamped else Twist, "cmd_vel",
                                     self.on_cmd, MONITOR_QOS),
            self.create_subscription(PointStamped, "action_landmark", self.on_landmark,
                                     MONITOR_QOS),
            self.create_subscription(Int32, "lbcs/subsystem",
                                     lambda m: self.streams.subsystems.append(m.data),
                                     MONITOR_QOS),
            self.create_subscription(Float64, "lbcs/lyapunov",
                                     lambda m: self.streams.lyapunov.append(m.data),
                                     MONITOR_QOS),
        ]
        self.create_subscription(Float64, "lbcs/guard_scale",
                                 lambda m: self.streams.guard_scales.append(m.data), MONITOR_QOS)

    def connected(self) -> bool:
        """True once the detector's and controller's publishers are matched."""
        return all(s.get_publisher_count() > 0 for s in self.upstream)

    def on_odom(self, msg: Odometry) -> None:
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        self.streams.odom.append((stamp_ns(msg.header.stamp), p.x, p.y,
                                  quaternion_to_yaw(q.x, q.y, q.z, q.w)))

    def on_cmd(self, msg: Twist | TwistStamped) -> None:
        stamp = stamp_ns(msg.header.stamp) if isinstance(msg, TwistStamped) else None
        t = msg.twist if isinstance(msg, TwistStamped) else msg
        self.streams.commands.append((stamp, t.linear.x, t.linear.y, t.angular.z))

    def on_landmark(self, msg: PointStamped) -> None:
        self.streams.landmarks.append((stamp_ns(msg.header.stamp), msg.point.x, msg.point.y))


def poses(odom: list[tuple[int, float, float, float]]) -> np.ndarray:
    """(x, y, yaw) per stamp, in order: an odom the simulator sent again (lockstep, no
    command yet) counts once."""
    by_stamp = {o[0]: o[1:] for o in odom}
    return np.array([by_stamp[k] for k in sorted(by_stamp)])
