# SPDX-License-Identifier: Apache-2.0
"""`lbcs bag check-controller` limits each replayed command from the recorded one before it
(a bag written with rclpy's serializer)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

from lbcs_ros.bag.export import check_controller
from lbcs_ros.core.controllers import AccelerationLimits
from lbcs_ros.core.frames import command_to_body, measured_yaw
from lbcs_ros.scenario import Scenario, load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "config" / "scenarios"


def _write_run_bag(path: Path, scenario: Scenario) -> None:
    """A lockstep recording of the core's sampled run: odom k, its action landmark (as the
    detector publishes it) and the command that answered it."""
    pytest.importorskip("rclpy")
    from geometry_msgs.msg import PointStamped, Twist
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message

    from lbcs_ros.bag import BagWriter

    run = scenario.run(mode="sampled")
    system = scenario.build_system()
    with BagWriter(path) as writer:
        for topic, kind in (("/odom", "nav_msgs/msg/Odometry"),
                            ("/action_landmark", "geometry_msgs/msg/PointStamped"),
                            ("/cmd_vel", "geometry_msgs/msg/Twist")):
            writer.add_topic(topic, kind)
        for k in range(len(run)):
            ns = k * 100_000_000
            state = (run["x"][k], run["y"][k], run["theta"][k])
            odom = Odometry()
            odom.header.stamp.sec, odom.header.stamp.nanosec = divmod(ns, 1_000_000_000)
            odom.pose.pose.position.x, odom.pose.pose.position.y = state[0], state[1]
            odom.pose.pose.orientation.z = math.sin(state[2] / 2)
            odom.pose.pose.orientation.w = math.cos(state[2] / 2)
            sub = system.select((state[0], state[1], measured_yaw(state[2])))
            point = PointStamped(header=odom.header)
            point.point.x, point.point.y = ((sub.xl, sub.yl) if sub.landmark >= 0
                                            else (math.nan, math.nan))
            twist = Twist()
            twist.linear.x, twist.linear.y, twist.angular.z = command_to_body(
                (run["v"][k], run["w"][k]), measured_yaw(state[2]), system.model)
            for topic, msg in (("/odom", odom), ("/action_landmark", point), ("/cmd_vel", twist)):
                writer.write(topic, serialize_message(msg), ns)


def test_check_controller_replays_the_limit(tmp_path: Path) -> None:
    limited = load_scenario(SCENARIOS / "example_9_4.yaml", {
        "limits.max_accel": 0.5, "limits.max_decel": 1.0, "integration.t_final": 10.0,
        "integration.mode": "sampled"})
    _write_run_bag(tmp_path / "limited", limited)
    check = check_controller(tmp_path / "limited", scenario=limited)
    assert check.passed and check.steps == 101, check
    free = dataclasses.replace(limited, limits=AccelerationLimits())
    assert not check_controller(tmp_path / "limited", scenario=free).passed
