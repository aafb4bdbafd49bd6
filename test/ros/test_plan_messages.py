# SPDX-License-Identifier: Apache-2.0
"""A plan rebuilt from its nav_msgs/Path is the detector's, to the bit; its markers."""

from __future__ import annotations

import numpy as np
import pytest
from goal_world import GOAL, write_world

from lbcs_ros.planning.landmarks import plan_scenario
from lbcs_ros.runtime.goals import GoalPlanner
from lbcs_ros.scenario import load_scenario

DT_NS = 100_000_000


@pytest.fixture(scope="module")
def world(tmp_path_factory: pytest.TempPathFactory):
    return load_scenario(write_world(tmp_path_factory.mktemp("world")))


def test_a_plan_rebuilt_from_its_path_message_is_the_detectors_to_the_bit(world) -> None:
    pytest.importorskip("rclpy")
    from visualization_msgs.msg import Marker

    from lbcs_ros.ros.markers import plan_markers
    from lbcs_ros.ros.plan_messages import path_message
    from lbcs_ros.runtime.goals import plan_inputs

    planner = GoalPlanner(world, "odom")
    planner.odom(0, (1.0, -1.5, 2.5))
    planner.goal(1, "", *GOAL)
    plan = planner.odom(DT_NS, (1.0, -1.4, 2.5))
    msg = path_message(plan, "odom")
    assert msg.header.frame_id == "odom" and msg.header.stamp.nanosec == DT_NS
    ident, start, goal, radius = plan_inputs(msg)
    assert radius == 0.0  # a goal in odom: the scenario's target radius
    assert ident == plan.ident and start[:2] == plan.start[:2] and goal == GOAL
    assert start[2] == pytest.approx(2.5, abs=1e-12)
    rebuilt = plan_scenario(world, start, goal)
    assert np.array_equal(rebuilt.landmarks, plan.scenario.landmarks)
    assert rebuilt.gains.alpha == plan.scenario.gains.alpha
    markers = plan_markers(plan.scenario, msg.header.stamp, "odom").markers
    assert markers[0].action == Marker.DELETEALL
    spaces = [m.ns for m in markers[1:]]
    assert spaces.count("plan_landmarks") == len(plan.scenario.landmarks)
    assert spaces.count("plan_path") == spaces.count("plan_goal") == 1


def test_a_plans_obstacles_round_trip_and_pair_with_its_path_in_either_order(world) -> None:
    """lbcs/obstacles carries the disks beyond the scenario's to the bit (float64), and a
    follower takes a plan only with both its messages, whichever comes first."""
    pytest.importorskip("rclpy")
    from lbcs_ros.ros.plan_messages import obstacles_message, path_message
    from lbcs_ros.runtime.goals import follow_plan, obstacles_inputs, plan_inputs
    from lbcs_ros.runtime.pairing import PlanParts

    planner = GoalPlanner(world, "odom")
    planner.odom(0, (1.0, -1.5, 2.5))
    planner.sensed = np.array([[0.1 + 1e-13, 3.3, 0.25], [-2.0 / 3.0, 4.0, 0.5]])
    assert planner.goal(1, "", *GOAL).accepted
    plan = planner.odom(DT_NS, (1.0, -1.4, 2.5))
    ident, disks = obstacles_inputs(obstacles_message(plan, "odom"))
    assert ident == plan.ident and np.array_equal(disks, planner.sensed)
    path = plan_inputs(path_message(plan, "odom"))
    for first in ("path", "obstacles"):
        parts = PlanParts()
        if first == "path":
            assert parts.path(*path) is None
            whole = parts.obstacles(ident, disks)
        else:
            assert parts.obstacles(ident, disks) is None
            whole = parts.path(*path)
        assert whole is not None and whole[0] == ident
        assert np.array_equal(whole[3], disks) and not parts.paths and not parts.disks
    rebuilt = follow_plan(world, plan_inputs_of(path, disks))
    assert np.array_equal(rebuilt.landmarks, plan.scenario.landmarks)
    assert np.array_equal(rebuilt.obstacles, plan.scenario.obstacles)


def plan_inputs_of(path, disks):
    from lbcs_ros.runtime.goals import PlanInputs
    _, start, goal, radius = path
    return PlanInputs(start, goal, disks, radius)


def test_a_goal_in_maps_target_radius_goes_with_its_path_to_the_follower(world) -> None:
    """A goal kept in map is planned with the radius less map_tolerance: the Path carries
    that radius (the last pose's z), so the controller and `lbcs bag check-controller`
    (both `PlanParts` -> `PlanFollower.add_plan`) rebuild the same plan."""
    pytest.importorskip("rclpy")
    from lbcs_ros.perception.transforms import Pose2D, TransformBuffer
    from lbcs_ros.ros.plan_messages import obstacles_message, path_message
    from lbcs_ros.runtime.goals import follow_plan, obstacles_inputs, plan_inputs
    from lbcs_ros.runtime.pairing import PlanFollower, PlanParts

    buffer = TransformBuffer()
    buffer.set("map", "odom", 0, Pose2D(1.5, -1.0, 0.5), static=True)
    planner = GoalPlanner(world, "odom", "map", buffer, tolerance=0.1)
    planner.odom(0, world.start)
    assert planner.goal(1, "map", 0.0, 6.0).accepted
    plan = planner.odom(DT_NS, world.start)
    assert plan.scenario.target_radius == pytest.approx(world.target_radius - 0.1)
    parts = PlanParts()
    parts.path(*plan_inputs(path_message(plan, "odom")))
    whole = parts.obstacles(*obstacles_inputs(obstacles_message(plan, "odom")))
    assert whole is not None and whole[4] == plan.target_radius
    built = []
    follower = PlanFollower(lambda inputs: built.append(
        None if inputs is None else follow_plan(world, inputs)) or world.build_system())
    follower.add_plan(*whole)
    rebuilt = built[-1]
    assert rebuilt.target_radius == plan.scenario.target_radius
    assert np.array_equal(rebuilt.landmarks, plan.scenario.landmarks)
