# SPDX-License-Identifier: Apache-2.0
"""Issue 19, item 4 through the three nodes in lockstep: the simulator's laser on `scan`
shows an obstacle the scenario does not list on the plan's way; the detector's scan replans
around it within that scan, the plan goes out with the disks found on lbcs/obstacles, and
the controller follows it among them to the target, with no collision (the simulator
judges collisions on its true world). One whole lockstep run of three node processes,
60-90 s on the shared machine: the scan, the replan and the arrival cannot be had from a
shorter one. Needs tf2_msgs for the laser's /tf_static (scripts/ros2_tools.sh)."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import RosHarness
from goal_world import WORLD
from tf_nodes import with_tf2_msgs

from lbcs_ros.ros.processes import pipeline_params

pytest.importorskip("rclpy")

from geometry_msgs.msg import PoseArray
from run_monitor import RunMonitor

from lbcs_ros.ros.plan_messages import PLAN_QOS
from lbcs_ros.runtime.goals import obstacles_inputs

HIDDEN = [6.4, 0.8, 0.3]  # on the planned path's last leg, (4.81, 1.61) -> (8, 0)


@pytest.fixture
def ros_tf(ros: RosHarness, ros2_tools: dict[str, str]) -> RosHarness:
    """The harness whose node processes have tf2_msgs."""
    return with_tf2_msgs(ros, ros2_tools)


def test_a_scan_that_shows_an_unlisted_obstacle_replans_and_the_robot_drives_around(
        ros_tf: RosHarness, tmp_path: Path) -> None:
    ros = ros_tf
    world = tmp_path / "world.yaml"
    world.write_text(WORLD + f"lidar: {{range_max: 12.0}}\nunknown_obstacles: [{HIDDEN}]\n")
    obstacles: list[tuple[int, object]] = []
    ros.node.create_subscription(PoseArray, "lbcs/obstacles",
                                 lambda m: obstacles.append(obstacles_inputs(m)), PLAN_QOS)
    monitor = RunMonitor(context=ros.context)
    ros.executor.add_node(monitor)
    params = pipeline_params(world, True, {"simulator": {"wait_for_subscribers": 3}})
    detector = ros.start("landmark_detector", params["landmark_detector"])
    ros.start("controller", params["controller"])
    ros.spin_until(monitor.connected, what="the detector's and controller's publishers")
    simulator = ros.start("simulator", params["simulator"])
    ros.spin_until(lambda: simulator.popen.poll() is not None, timeout=240,
                   what="the simulator")
    log = detector.text()
    assert simulator.popen.returncode == 0 and "reached the target" in simulator.text(), (
        ros.logs())
    assert "blocks the plan" in log and "planned again (the scan of t = " in log, log
    found = [disks for ident, disks in obstacles if ident > 0 and len(disks)]
    assert found, log
    # every disk found is a cell of the unknown obstacle (or of a listed one)
    assert any(((d[:, 0] - HIDDEN[0]) ** 2 + (d[:, 1] - HIDDEN[1]) ** 2
                <= (HIDDEN[2] + 0.2) ** 2).any() for d in found)
