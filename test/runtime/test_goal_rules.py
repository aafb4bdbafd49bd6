# SPDX-License-Identifier: Apache-2.0
"""Issue 21, items 3, 4, 6 without DDS: when a goal comes into force (`GoalPlanner`) and
which plan a follower keeps after a restart (`PlanFollower`)."""

from __future__ import annotations

import time

import pytest
from goal_world import GOAL, write_world

from lbcs_ros.runtime.goals import GoalPlanner, follow_plan
from lbcs_ros.runtime.pairing import PlanFollower
from lbcs_ros.scenario import load_scenario

pytestmark = pytest.mark.ros_free

DT_NS = 100_000_000


@pytest.fixture(scope="module")
def world(tmp_path_factory: pytest.TempPathFactory):
    return load_scenario(write_world(tmp_path_factory.mktemp("world")))


def test_the_same_goal_with_the_same_stamp_is_taken_again_with_a_line(world) -> None:
    """Item 6: the README's way out of a local minimum is to send the goal again."""
    planner = GoalPlanner(world, "odom")
    planner.odom(0, world.start)
    first = planner.goal(7, "odom", *GOAL)
    assert first.accepted and "same goal again" not in first.text
    assert planner.odom(DT_NS, (0.1, 0.0, 0.0)).goal == GOAL
    planner.odom(2 * DT_NS, (0.3, 0.2, 0.0))
    again = planner.goal(7, "odom", *GOAL)  # the same message: stamp, frame and point
    assert again.accepted and "\n" not in again.text
    assert again.text.startswith("goal_pose (0, 6) (the same goal again): planned from "
                                 "(0.300, 0.200)")
    plan = planner.odom(3 * DT_NS, (0.3, 0.2, 0.0))
    assert plan is not None and plan.start == (0.3, 0.2, 0.0) and plan.ident == 3 * DT_NS


def test_a_goal_while_odometry_is_untrusted_is_refused_in_one_line(world) -> None:
    """Item 3: a second publisher made every later goal be planned from the rogue's pose."""
    planner = GoalPlanner(world, "odom")
    planner.odom(0, world.start)
    planner.untrusted("2 publishers on odom, none trusted")
    refused = planner.goal(1, "odom", *GOAL)
    assert not refused.accepted and planner.pending is None
    assert refused.text == ("goal_pose (0, 6): refused: 2 publishers on odom, none trusted; "
                            "keeping the goal (8, 0)")
    planner.odom(DT_NS, (0.2, 0.0, 0.0))  # trusted again
    assert planner.goal(2, "odom", *GOAL).accepted


def test_after_a_restart_a_goal_is_planned_from_the_pose_after_it(world) -> None:
    """Item 4: stamps from 0 again; the next goal was planned from the pose before."""
    planner = GoalPlanner(world, "odom")
    planner.odom(218 * DT_NS, (6.0, 1.0, 0.0))
    planner.restart()
    planner.odom(0, world.start)
    verdict = planner.goal(1, "odom", *GOAL)
    assert verdict.accepted and "planned from (0.000, 0.000)" in verdict.text
    plan = planner.odom(DT_NS, world.start)  # in force at once, not 21.8 s later
    assert plan is not None and plan.ident == DT_NS and plan.start == world.start


def test_a_goal_waiting_at_a_restart_is_planned_again_from_the_first_pose_after(world) -> None:
    planner = GoalPlanner(world, "odom")
    planner.odom(218 * DT_NS, (6.0, 1.0, 0.0))
    assert planner.goal(1, "odom", *GOAL).accepted
    planner.restart()
    assert planner.pending is None and planner.goal_in_force == GOAL
    again = planner.replan(0, world.start)
    assert again is not None and again.accepted
    assert again.text.startswith("goal_pose (0, 6): planned again after the restart from "
                                 "(0.000, 0.000)")
    assert planner.odom(0, world.start) is None  # planned from odom 0: in force after it
    assert planner.replan(DT_NS, world.start) is None
    plan = planner.odom(DT_NS, world.start)
    assert plan is not None and plan.start == world.start and plan.goal == GOAL


def test_a_goal_not_in_force_within_the_bound_says_so_once(world) -> None:
    """Item 5: a robot that stopped publishing odometry left a goal 'in force from the next
    odom' for ever, without a word."""
    planner = GoalPlanner(world, "odom")
    planner.odom(5 * DT_NS, world.start)
    assert planner.goal(1, "odom", *GOAL).accepted
    now = time.monotonic()
    assert planner.overdue(now, 5.0) is None
    late = planner.overdue(now + 5.1, 5.0)
    assert late == ("goal_pose (0, 6): not in force after 5 s: no odometry newer than "
                    "t = 0.500 s, the pose it was planned from (is the robot's odometry "
                    "running?); it comes into force with the next odom")
    assert planner.overdue(now + 60.0, 5.0) is None  # once
    assert planner.odom(6 * DT_NS, world.start) is not None
    assert planner.overdue(now + 120.0, 5.0) is None


def test_a_follower_takes_a_new_plan_that_reuses_an_old_plan_id_after_a_restart(world) -> None:
    """After a restart the stamps, and so the plan ids, start again from 0: a new goal's
    plan can have the id of one of the run before, and was ignored as heard before."""
    def build(inputs):
        return (world if inputs is None else follow_plan(world, inputs)).build_system()

    follower = PlanFollower(build)
    follower.add_plan(5 * DT_NS, (6.0, 1.0, 0.0), (8.0, 0.0))
    old = follower.systems[5 * DT_NS]
    follower.restart()
    assert follower.add_plan(5 * DT_NS, (6.0, 1.0, 0.0), (8.0, 0.0)) == []  # the same: kept
    assert follower.systems[5 * DT_NS] is old
    follower.add_plan(5 * DT_NS, world.start, GOAL)
    assert follower.systems[5 * DT_NS] is not old
    assert follower.systems[5 * DT_NS].target == GOAL
    assert follower.first_stamp is None and not follower.points and not follower.stamps
