# SPDX-License-Identifier: Apache-2.0
"""Issue 19 without DDS: a goal in map and the map's disks kept in map, planned in odom with
map -> odom (`runtime.map_frame`, `GoalPlanner`), and a plan's disks rebuilt by a follower."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from goal_world import write_world

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.perception.transforms import NS, Pose2D, TransformBuffer
from lbcs_ros.runtime.goals import GoalPlanner, Plan, PlanInputs, follow_plan, with_obstacles
from lbcs_ros.runtime.map_frame import disks_in, displacement
from lbcs_ros.scenario import load_scenario

pytestmark = pytest.mark.ros_free

DT_NS = 100_000_000
MAP_ODOM = Pose2D(1.5, -1.0, 0.5)  # map -> odom: odom points in map


@pytest.fixture(scope="module")
def world(tmp_path_factory: pytest.TempPathFactory):
    return load_scenario(write_world(tmp_path_factory.mktemp("world")))


def in_odom(transform: Pose2D, x: float, y: float) -> tuple[float, float]:
    p = transform.inverse().apply(np.array([[x, y]]))[0]
    return float(p[0]), float(p[1])


def test_a_goal_in_map_is_held_until_map_to_odom_comes_then_planned_in_odom(world) -> None:
    buffer = TransformBuffer()
    planner = GoalPlanner(world, "odom", "map", buffer)
    planner.odom(0, world.start)
    held = planner.goal(1, "map", 0.0, 6.0)
    assert held.accepted and planner.pending is None and planner.held
    assert held.text == ("goal_pose (0, 6) in 'map': held until map -> odom is known (none on "
                         "/tf yet); keeping the goal (8, 0) until then")
    assert planner.replan(DT_NS, world.start) is None  # still no transform
    # Said once after the bound, in one line.
    assert planner.overdue(math.inf, 5.0).startswith(
        "goal_pose (0, 6) in 'map': not planned after 5 s: no map -> odom on /tf")
    assert planner.overdue(math.inf, 5.0) is None
    buffer.set("map", "odom", 0, MAP_ODOM, static=True)
    planned = planner.replan(2 * DT_NS, world.start)
    assert planned is not None and planned.accepted
    assert "planned now that map -> odom is known, to (" in planned.text
    plan = planner.odom(3 * DT_NS, world.start)
    assert plan is not None and not planner.held
    np.testing.assert_allclose(plan.goal, in_odom(MAP_ODOM, 0.0, 6.0), atol=1e-12)
    assert planner.replan(4 * DT_NS, world.start) is None  # static: nothing moved


def test_a_drifting_map_to_odom_replans_past_the_tolerance_only(world) -> None:
    buffer = TransformBuffer()
    planner = GoalPlanner(world, "odom", "map", buffer, tolerance=0.05)
    buffer.set("map", "odom", 0, MAP_ODOM)
    planner.odom(0, world.start)
    assert planner.goal(1, "map", 0.0, 6.0).accepted
    planner.odom(DT_NS, world.start)
    # 3 cm: within the tolerance, the plan stays.
    buffer.set("map", "odom", 1 * NS, Pose2D(1.53, -1.0, 0.5))
    assert planner.replan(2 * DT_NS, world.start) is None
    # And a turn of 0.02 rad: the goal, 7 m from odom's origin, moves 11 cm in odom.
    moved = Pose2D(1.53, -1.0, 0.52)
    buffer.set("map", "odom", 2 * NS, moved)
    again = planner.replan(3 * DT_NS, world.start)
    assert again is not None and again.accepted
    assert "planned again (map -> odom moved it 0.114 m) to (2.150, 6.835)" in again.text
    plan = planner.odom(4 * DT_NS, world.start)
    np.testing.assert_allclose(plan.goal, in_odom(moved, 0.0, 6.0), atol=1e-12)


def test_a_goal_kept_in_map_is_planned_with_the_radius_less_the_tolerance(world) -> None:
    """The plan in force has the goal up to map_tolerance from where it is in map: planned
    with radius - tolerance, arriving there is arriving within the radius in map; the
    follower rebuilds that plan, with that radius, to the bit."""
    buffer = TransformBuffer()
    buffer.set("map", "odom", 0, MAP_ODOM, static=True)
    planner = GoalPlanner(world, "odom", "map", buffer, tolerance=0.05)
    planner.odom(0, world.start)
    verdict = planner.goal(1, "map", 0.0, 6.0)
    assert verdict.accepted and "too small" not in verdict.text
    plan = planner.odom(DT_NS, world.start)
    r = world.target_radius
    assert plan.target_radius == plan.scenario.target_radius == pytest.approx(r - 0.05)
    assert plan.scenario.build_system().target_radius == pytest.approx(r - 0.05)
    rebuilt = follow_plan(world, plan_inputs_of(plan))
    assert np.array_equal(rebuilt.landmarks, plan.scenario.landmarks)
    assert rebuilt.target_radius == plan.scenario.target_radius
    # A tolerance the radius cannot take: floored at half of it, said in the line.
    planner.tolerance = 0.4
    again = planner.again("a test")
    assert again is not None and again.accepted
    assert again.text.endswith(f"; target radius {r:g} m too small for map_tolerance 0.4 m: "
                               f"planned with {r / 2:g} m, so within {r / 2 + 0.4:g} m of "
                               "the goal in map")
    assert planner.odom(2 * DT_NS, world.start).target_radius == r / 2
    # A goal in odom is not moved by map -> odom: its own radius.
    assert planner.goal(2, "odom", 0.0, 6.0).accepted
    plan = planner.odom(3 * DT_NS, world.start)
    assert plan.target_radius == 0.0 and plan.scenario.target_radius == r


def test_goals_in_odom_never_look_at_tf(world) -> None:
    planner = GoalPlanner(world, "odom", "map", TransformBuffer())
    planner.odom(0, world.start)
    assert planner.goal(1, "/odom", 0.0, 6.0).accepted  # tf2's leading slash
    assert planner.odom(DT_NS, world.start).goal == (0.0, 6.0)


def test_the_map_disks_move_with_map_to_odom_and_the_follower_plans_among_them(world) -> None:
    buffer = TransformBuffer()
    buffer.set("map", "odom", 0, MAP_ODOM, static=True)
    planner = GoalPlanner(world, "odom", "map", buffer)
    planner.odom(0, world.start)
    disks = np.array([[3.0, 3.0, 0.3], [4.0, 3.0, 0.3]])
    corners = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0], [10.0, 10.0]])
    planner.set_map(disks, "map", corners)
    verdict = planner.again("a new map on map")
    assert verdict is not None and verdict.accepted
    assert "planned again (a new map on map)" in verdict.text
    plan = planner.odom(DT_NS, world.start)
    expected = disks_in(MAP_ODOM.inverse(), disks)
    np.testing.assert_allclose(plan.obstacles, expected, atol=1e-12)
    assert plan.goal == world.target  # no goal given: the scenario's target, planned again
    # The follower's rebuild is the detector's plan to the bit.
    rebuilt = follow_plan(world, plan_inputs_of(plan))
    assert np.array_equal(rebuilt.landmarks, plan.scenario.landmarks)
    assert np.array_equal(rebuilt.obstacles, plan.scenario.obstacles)
    assert rebuilt.gains.beta == plan.scenario.gains.beta
    assert len(rebuilt.obstacles) == len(world.obstacles) + 2
    with pytest.raises(ScenarioError, match="frame 'base_link' is neither"):
        planner.set_map(disks, "base_link", corners)


def plan_inputs_of(plan: Plan) -> PlanInputs:
    return PlanInputs(plan.start, plan.goal, plan.obstacles, plan.target_radius)


def test_with_obstacles_takes_beta_found_and_needs_one(world) -> None:
    extra = np.array([[20.0, 20.0, 1.0]])
    joined = with_obstacles(world, extra)
    assert joined.gains.beta[-1] == world.gains.beta_found > 0.0
    assert with_obstacles(world, np.zeros((0, 3))) is world
    bare = dataclasses.replace(world, obstacles=np.zeros((0, 3)),
                               gains=dataclasses.replace(world.gains, beta=(), beta_found=0.0))
    with pytest.raises(ScenarioError, match=r"gains\.beta: the scenario has no obstacles"):
        with_obstacles(bare, extra)


def test_displacement_bounds_the_motion_at_the_corners() -> None:
    a, b = Pose2D(0.0, 0.0, 0.0), Pose2D(0.0, 0.0, 0.01)
    corners = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0], [10.0, 10.0]])
    inside = np.random.default_rng(0).uniform(0.0, 10.0, (200, 2))
    assert displacement(a, b, inside) <= displacement(a, b, corners)
    assert displacement(a, b, corners) == pytest.approx(2 * math.sin(0.005) * math.hypot(10, 10))
