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
    ident, start, goal = plan_inputs(msg)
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
