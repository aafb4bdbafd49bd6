# SPDX-License-Identifier: Apache-2.0
"""Goals and plan pairing without DDS: `lbcs_ros.runtime.goals` and `.pairing` driven directly."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from goal_world import ENCLOSED, GOAL, INSIDE, write_world

from lbcs_ros.core.frames import command_to_body
from lbcs_ros.core.integration import plant_step
from lbcs_ros.planning.landmarks import plan_scenario
from lbcs_ros.runtime.goals import GoalPlanner, follow_plan
from lbcs_ros.runtime.pairing import PlanFollower
from lbcs_ros.scenario import load_scenario

DT_NS = 100_000_000


@pytest.fixture(scope="module")
def world(tmp_path_factory: pytest.TempPathFactory):
    return load_scenario(write_world(tmp_path_factory.mktemp("world")))


def follower_for(scenario):
    def build(inputs):
        planned = scenario if inputs is None else follow_plan(scenario, inputs)
        return planned.build_system()
    return PlanFollower(build)


def test_goals_are_refused_with_one_reason_and_the_goal_is_kept(world) -> None:
    planner = GoalPlanner(world, "odom")
    early = planner.goal(1, "odom", *GOAL)
    assert not early.accepted and "no odometry yet" in early.text
    planner.odom(0, world.start)
    cases = {"frame": (2, "base_link", *GOAL), "inside": (3, "odom", *INSIDE),
             "enclosed": (4, "", *ENCLOSED), "nan": (5, "odom", math.nan, 1.0)}
    texts = {}
    for name, goal in cases.items():
        verdict = planner.goal(*goal)
        assert verdict is not None and not verdict.accepted
        assert "\n" not in verdict.text and verdict.text.endswith("keeping the goal (8, 0)")
        texts[name] = verdict.text
        assert planner.pending is None and planner.current.ident == 0
    assert ("frame 'base_link' is neither the odom frame 'odom' nor the map frame 'map'"
            in texts["frame"])
    assert "inside obstacles[0]" in texts["inside"]
    assert "unreachable" in texts["enclosed"] and "enclosed" in texts["enclosed"]
    assert "not finite" in texts["nan"]
    again = planner.goal(*cases["nan"])  # the same message again is taken again (issue 21)
    assert not again.accepted and "(the same goal again): refused: not finite" in again.text
    assert planner.odom(DT_NS, world.start) is None
    assert planner.current.scenario is world


def test_a_goal_comes_into_force_at_the_next_odom_stamp(world) -> None:
    planner = GoalPlanner(world, "odom")
    pose = (1.0, -1.5, 0.3)
    planner.odom(5 * DT_NS, pose)
    verdict = planner.goal(7, "odom", *GOAL)
    assert verdict.accepted and "planned from (1.000, -1.500)" in verdict.text
    assert planner.odom(5 * DT_NS, pose) is None  # odom 5 sent again: not the next stamp
    assert planner.goal_in_force == GOAL
    plan = planner.odom(6 * DT_NS, (1.01, -1.5, 0.3))
    assert plan is not None and plan.ident == 6 * DT_NS and plan.start == pose
    assert plan.scenario.target == GOAL and plan.scenario.rule == "planned"
    assert planner.pending is None and planner.current is plan
    refused = planner.goal(8, "base_link", 1.0, 1.0)
    assert refused.text.endswith("keeping the goal (0, 6)")
    # A newer goal replaces one not yet in force.
    planner.goal(9, "odom", 8.0, 0.0)
    planner.goal(10, "odom", 0.0, -3.0)
    assert planner.odom(7 * DT_NS, pose).goal == (0.0, -3.0)


def test_the_follower_reads_each_landmark_in_its_own_plan(world) -> None:
    goal_plan = plan_scenario(world, (1.0, -1.5, 0.0), GOAL)
    new_point = tuple(goal_plan.landmarks[0, :2])
    old_point = tuple(world.landmarks[0, :2])
    follower = follower_for(world)
    # No stamps heard: the scenario's own plan.
    (ready,) = follower.add_landmark(0, *old_point)
    assert ready.ident == 0 and ready.sub.landmark == 0
    # Stamps heard: a landmark waits for its stamp, a stamp for its plan.
    assert follower.add_stamp(DT_NS, 0) == []
    assert follower.add_landmark(DT_NS, *old_point)[0].ident == 0
    ident = 2 * DT_NS
    assert follower.add_landmark(ident, *new_point) == []
    assert follower.add_stamp(ident, ident) == []
    (ready,) = follower.add_plan(ident, (1.0, -1.5, 0.0), GOAL)
    assert ready.key == ident and ready.ident == ident
    assert ready.system.target == GOAL
    assert ready.sub.alpha == goal_plan.gains.alpha[0]
    assert follower.add_plan(ident, (1.0, -1.5, 0.0), GOAL) == []  # heard again: once
    # A point its plan does not have is reported, not guessed.
    follower.add_stamp(3 * DT_NS, ident)
    (bad,) = follower.add_landmark(3 * DT_NS, *old_point)
    assert bad.sub is None


def test_landmarks_whose_stamps_were_lost_at_start_up_are_answered(world) -> None:
    """DDS can drop the first plan stamps (the detector's end of the link matched late)
    although the controller sees the publisher: those landmarks must not wait forever."""
    point = tuple(world.landmarks[0, :2])
    follower = follower_for(world)
    follower.expect_stamps()  # the stamp publisher is matched from this end
    # Stamps 0..4 lost: the landmarks wait (a stamp may still be on the way) ...
    for k in range(5):
        assert follower.add_landmark(k * DT_NS, *point) == []
    # ... until a later stamp shows that theirs were lost: the scenario's own plan.
    ready = follower.add_stamp(5 * DT_NS, 0)
    assert [r.key for r in ready] == [k * DT_NS for k in range(5)]
    assert {r.ident for r in ready} == {0} and follower.add_landmark(5 * DT_NS, *point)
    # From then on a landmark waits for its stamp again ...
    assert follower.add_landmark(7 * DT_NS, *point) == []
    # ... and one older than every stamp heard is answered at once.
    assert follower.add_landmark(2 * DT_NS, *point)[0].ident == 0
    # Not where a goal's plan is known in force at or before it: that waits for its stamp.
    follower = follower_for(world)
    follower.expect_stamps()
    follower.add_plan(3 * DT_NS, (1.0, -1.5, 0.0), GOAL)
    assert follower.add_landmark(4 * DT_NS, *point) == []
    assert [r.key for r in follower.add_stamp(6 * DT_NS, 3 * DT_NS)] == []
    assert follower.add_landmark(2 * DT_NS, *point)[0].ident == 0


@pytest.mark.parametrize("delay", [0, 1, 3])
def test_lockstep_over_any_delivery_order_equals_the_plan_in_force(world, delay: int) -> None:
    """The detector (GoalPlanner and its rule) and the controller (PlanFollower) on one
    simulated robot. The goal arrives after step 30; each step's three messages (action
    landmark, plan stamp, the new plan) reach the controller in every order, the plan
    up to `delay` steps late. The commands are those of the plan in force at each stamp."""
    sim = world.build_system()
    model = sim.model

    def reference() -> list[tuple[float, float]]:
        planner = GoalPlanner(world, "odom")
        rule, system = world.build_system().rule, world.build_system()
        state, out = world.start, []
        for k in range(80):
            if k == 31:
                planner.goal(1, "odom", *GOAL)
            plan = planner.odom(k * DT_NS, state)
            if plan is not None:
                rule = plan.scenario.build_system().rule
                system = plan.scenario.build_system()
            control = system.controller_output(state, rule.select(*state[:2]))
            out.append(control)
            state = plant_step(sim, state, command_to_body(control, state[2], model), 0.1)
        return out

    expected = reference()
    for order in itertools.permutations(("landmark", "stamp", "plan")):
        planner = GoalPlanner(world, "odom")
        rule = world.build_system().rule
        follower = follower_for(world)
        follower.expect_stamps()
        state, plans, got = world.start, [], []

        def deliver(name: str, key: int, sub, now: int, follower=follower, planner=planner,
                    plans=plans) -> list:
            if name == "landmark":
                return follower.add_landmark(key, sub.xl, sub.yl)
            if name == "stamp":
                return follower.add_stamp(key, planner.current.ident)
            return [r for due, p in plans if due <= now
                    for r in follower.add_plan(p.ident, p.start, p.goal)]

        for k in range(80):
            key = k * DT_NS
            if k == 31:
                planner.goal(1, "odom", *GOAL)
            plan = planner.odom(key, state)
            if plan is not None:
                rule = plan.scenario.build_system().rule
                plans.append((k + delay, plan))
            sub = rule.select(*state[:2])
            ready, now = [], k
            while not ready:  # the simulator sends odom k again until it is answered
                for name in order:  # what comes after the answer is ignored (answered)
                    ready = ready or deliver(name, key, sub, now)
                now += 1  # and a late plan arrives in the end
            (r,) = ready
            assert r.key == key
            control = r.system.controller_output(state, r.sub)
            got.append(control)
            state = plant_step(sim, state, command_to_body(control, state[2], model), 0.1)
        assert np.array_equal(np.array(got), np.array(expected)), order
    assert expected[40] != expected[20]
