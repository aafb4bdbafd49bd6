# SPDX-License-Identifier: Apache-2.0
"""Issue 19: a goal in `map` reached at the right place through the three nodes in lockstep,
with a map -> odom that is not the identity (static, on /tf_static) and one that drifts (on
/tf), both published by the simulator (`map_odom`, `map_odom_drift`). The detector hears
them through its /tf listener; the check is made in map coordinates, with the simulator's
own map -> odom at the last odom stamp. Each test is one whole lockstep run of three node
processes (about 150 steps): 60-80 s of wall time on the shared machine, which no shorter
run can give (the goal must be planned through /tf, followed and reached).
Needs tf2_msgs (no wheel): skipped with the reason where scripts/ros2_tools.sh has not run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import RosHarness
from tf_nodes import with_tf2_msgs

from lbcs_ros.perception.transforms import Pose2D
from lbcs_ros.ros.processes import pipeline_params
from lbcs_ros.runtime.sim_world import MapOdom
from lbcs_ros.scenario import load_scenario

pytest.importorskip("rclpy")

from geometry_msgs.msg import PoseStamped
from run_monitor import RunMonitor

WORLD = """\
name: map_goal_world
description: Point mass, open ground (one far disk, so the map's disks have a beta)
model: point_mass
rule: hierarchical
start: [0.0, 0.0, 0.0]
target: {position: [30.0, 0.0], radius: 0.3}
robot_radius: 0.3
landmarks: []
obstacles: [[-30.0, -30.0, 0.5]]
v_max: 1.0
gains: {mu: 0.7, varphi: 0.7, alpha: 0.05, gamma: 0.5, beta: 0.005, epsilon: 0.1}
planning: {enabled: true, margin: 0.3, spacing: 2.0, capture: 0.5}
integration: {mode: sampled, dt: 0.1, t_final: 300.0}
"""
GOAL_IN_MAP = (2.0, 5.0)


@pytest.fixture
def ros_tf(ros: RosHarness, ros2_tools: dict[str, str]) -> RosHarness:
    """The harness whose node processes have tf2_msgs."""
    return with_tf2_msgs(ros, ros2_tools)


def goal_in_map(x: float, y: float) -> PoseStamped:
    msg = PoseStamped()
    msg.header.frame_id = "map"
    msg.header.stamp.sec = 1
    msg.pose.position.x, msg.pose.position.y = x, y
    msg.pose.orientation.w = 1.0
    return msg


def run_to_goal(ros: RosHarness, tmp_path: Path, map_odom: MapOdom, tolerance: float = 0.05
                ) -> tuple[str, list]:
    world = tmp_path / "world.yaml"
    world.write_text(WORLD)
    monitor = RunMonitor(context=ros.context)
    ros.executor.add_node(monitor)
    goals = ros.node.create_publisher(PoseStamped, "goal_pose", 10)
    sim = {"wait_for_subscribers": 3, "map_odom": list(map_odom.offset),
           "map_odom_drift": list(map_odom.drift)}
    params = pipeline_params(world, True, {"simulator": sim, "landmark_detector": {
        "map_tolerance": tolerance}})
    detector = ros.start("landmark_detector", params["landmark_detector"])
    ros.start("controller", params["controller"])
    ros.spin_until(monitor.connected, what="the detector's and controller's publishers")
    simulator = ros.start("simulator", params["simulator"])
    # Sent until planned: before the first odom it is refused ("no odometry yet").
    ros.spin_until(lambda: any("in 'map'" in line and ": planned" in line
                               for line in detector.text().splitlines()), timeout=60,
                   what="the goal in map planned", resend=lambda: goals.publish(
                       goal_in_map(*GOAL_IN_MAP)))
    ros.spin_until(lambda: simulator.popen.poll() is not None, timeout=240,
                   what="the simulator")
    assert simulator.popen.returncode == 0 and "reached the target" in simulator.text(), (
        ros.logs())
    return detector.text(), list(monitor.streams.odom)


def distance_in_map(map_odom: MapOdom, odom: list) -> float:
    stamp, x, y, _ = odom[-1]
    in_map = map_odom.at(stamp * 1e-9).apply(np.array([[x, y]]))[0]
    return float(np.hypot(*(in_map - np.array(GOAL_IN_MAP))))


def test_a_goal_in_map_is_reached_there_with_a_map_to_odom_that_is_not_the_identity(
        ros_tf: RosHarness, tmp_path: Path) -> None:
    map_odom = MapOdom(Pose2D(1.5, -1.0, 0.5))
    log, odom = run_to_goal(ros_tf, tmp_path, map_odom)
    radius = load_scenario(tmp_path / "world.yaml").target_radius
    distance = distance_in_map(map_odom, odom)
    print(f"static: {distance:.4f} m from the goal in map (radius {radius:g} m)")
    assert distance <= radius, log
    # In odom the goal is elsewhere: planned there, not at the map's numbers.
    expected = map_odom.offset.inverse().apply(np.array([GOAL_IN_MAP]))[0]
    assert f"to ({expected[0]:.3f}, {expected[1]:.3f}) in odom" in log
    _, x, y, _ = odom[-1]
    assert np.hypot(x - GOAL_IN_MAP[0], y - GOAL_IN_MAP[1]) > 3 * radius  # not the identity's


def test_a_goal_in_map_is_reached_there_while_map_to_odom_drifts(
        ros_tf: RosHarness, tmp_path: Path) -> None:
    """map -> odom slides 2.2 cm/s and turns 0.004 rad/s: planned again each time that moved
    the goal more than map_tolerance (1 cm) in odom, so the robot ends where the goal is in
    map at the end, not where it was at the start. The goal as last planned is at most
    map_tolerance from where it is now, and it is planned with the target radius less
    map_tolerance: so the robot ends within the radius of the goal in map."""
    tolerance = 0.01
    map_odom = MapOdom(Pose2D(1.0, 0.5, 0.3), (0.02, -0.01, 0.004))
    log, odom = run_to_goal(ros_tf, tmp_path, map_odom, tolerance)
    radius = load_scenario(tmp_path / "world.yaml").target_radius
    distance = distance_in_map(map_odom, odom)
    print(f"drift: {distance:.4f} m from the goal in map (radius {radius:g} m)")
    assert distance <= radius, log
    assert log.count("planned again (map -> odom moved it") >= 3, log
    # The goal moved in odom by several tolerances over the run: followed, not left behind.
    first, last = (map_odom.at(t).inverse().apply(np.array([GOAL_IN_MAP]))[0]
                   for t in (0.0, odom[-1][0] * 1e-9))
    moved = float(np.hypot(*(last - first)))
    print(f"drift: the goal moved {moved:.3f} m in odom over the run")
    assert moved > 3 * tolerance, log
