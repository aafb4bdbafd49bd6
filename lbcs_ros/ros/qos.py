# SPDX-License-Identifier: Apache-2.0
"""QoS of the nodes' topics, and the odom subscription's choice of them."""

from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

from lbcs_ros.ros.params import NodeParameters

# Reliable and deep enough that lockstep never drops a step; REP 2003 asks sensor data to
# be best effort, but these are one message per control period and must all arrive.
STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
# Latched: the world and its markers reach RViz, Foxglove and a recorder that start late.
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)

# Odometry QoS choices (the `odom_qos` parameter of the detector and the controller).
ODOM_QOS = {
    "reliable": STREAM_QOS,
    "best_effort": QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=STREAM_QOS.depth,
                              reliability=ReliabilityPolicy.BEST_EFFORT,
                              durability=DurabilityPolicy.VOLATILE),
    "sensor_data": qos_profile_sensor_data,
}

def declare_odom_qos(params: NodeParameters) -> QoSProfile:
    name = params.declare(
        "odom_qos", "reliable", "QoS of the odom subscription: reliable (the simulator, most "
        "bases), best_effort or sensor_data (for a robot that publishes odometry best effort)",
        choices=tuple(ODOM_QOS))
    return ODOM_QOS[name]
