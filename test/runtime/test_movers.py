# SPDX-License-Identifier: Apache-2.0
"""The controller's moving obstacles without ROS: Movers (stamps, history, timeout), the
field rows and guard of ControlPath with them, and two controllers meeting head-on and at
90 degrees (pass on the right)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from lbcs_ros.core.guard import moving_guard_scale
from lbcs_ros.core.motion import MovingObstacle, moving_clearance
from lbcs_ros.core.potentials import REACH
from lbcs_ros.runtime import movers as movers_module
from lbcs_ros.runtime.control import ControlPath
from lbcs_ros.runtime.movers import (
    ClockOffset,
    MoverRows,
    Movers,
    pass_on_the_right,
    planar_motion,
    robot_radii,
)
from lbcs_ros.scenario import Scenario, load_scenario, parse_scenario

pytestmark = pytest.mark.ros_free

RADIUS = 0.5
SCENARIOS = Path(__file__).resolve().parents[2] / "config" / "scenarios"


def corridor(name: str, start: tuple[float, float], target: tuple[float, float]) -> Scenario:
    """A point mass driving straight from `start` to `target`, nothing in its way."""
    return parse_scenario({
        "name": name, "model": "point_mass", "rule": "hierarchical",
        "start": [*start, 0.0], "target": {"position": list(target), "radius": 0.3},
        "robot_radius": RADIUS, "v_max": 1.0, "landmarks": [], "obstacles": [],
        "gains": {"alpha": 0.01, "gamma": 0.05, "epsilon": 0.1},
        "integration": {"mode": "safe", "dt": 0.1, "t_final": 120.0, "stop_at_target": True},
    })


def test_a_source_is_extrapolated_at_its_velocity_from_its_stamp() -> None:
    movers = Movers(timeout=5.0)
    movers.put("r2/odom", 1.0, np.array([[2.0, 3.0, 0.4, 1.0, -0.5]]))
    (o,) = movers.obstacles(3.0)
    assert o == MovingObstacle(0.4, (4.0, 2.0), (1.0, -0.5))


def test_a_step_older_than_the_newest_state_uses_the_state_at_or_before_it() -> None:
    movers = Movers(timeout=5.0)
    for k in range(5):  # a robot at 1 m/s along x, stamped every 0.5 s
        movers.put("odom2", 0.5 * k, np.array([[0.5 * k, 0.0, 0.3, 1.0, 0.0]]))
    (o,) = movers.obstacles(1.2)  # the lagging pipeline's step: from the state of t = 1.0
    assert o.position == pytest.approx((1.2, 0.0))
    (o,) = movers.obstacles(0.0)
    assert o.position == (0.0, 0.0)


def test_a_silent_source_is_dropped_with_one_line_and_taken_again() -> None:
    movers = Movers(timeout=0.5)
    movers.put("tracks", 0.0, np.array([[1.0, 1.0, 0.3, 0.0, 0.0],
                                        [4.0, 1.0, 0.3, 0.0, 0.0]]))
    assert len(movers.obstacles(0.4)) == 2 and movers.take_said() == []
    assert movers.obstacles(0.6) == () and movers.obstacles(0.7) == ()
    (line,) = movers.take_said()
    assert line.startswith("tracks: none within 0.5 s") and "\n" not in line
    movers.put("tracks", 0.8, np.zeros((0, 5)))  # an empty cloud: no moving obstacle now
    assert movers.obstacles(0.8) == () and movers.take_said() == ["tracks: receiving again"]


def test_the_bias_moves_a_closing_disk_to_the_robots_left_and_holds_the_true_disk() -> None:
    rows = np.array([[5.0, 0.0, 1.0, -1.0, 0.0],  # head-on, closing
                     [-5.0, 0.0, 1.0, -1.0, 0.0],  # behind, moving away
                     [1.6, 0.0, 1.0, -1.0, 0.0]])  # close: the bias is half the gap
    biased = rows.copy()
    pass_on_the_right(0.0, 0.0, biased)
    assert biased[0, 1] > 0.0 and biased[0, 0] == 5.0  # to the left of the line of sight
    np.testing.assert_array_equal(biased[1], rows[1])
    for true, new in zip(rows, biased, strict=True):
        shift = math.hypot(new[0] - true[0], new[1] - true[1])
        assert new[2] - true[2] == pytest.approx(shift)  # holds the true disk
        assert math.hypot(new[0], new[1]) - new[2] >= 0.5 * (math.hypot(true[0], true[1])
                                                               - true[2]) - 1e-12


def test_with_no_mover_the_command_is_the_plans_own_bit_for_bit() -> None:
    scenario = corridor("alone", (0.0, 0.0), (10.0, 0.0))
    plain, timed_out = ControlPath(scenario, 1.0), ControlPath(scenario, 1.0)
    timed_out.movers.put("r2/odom", -10.0, np.array([[3.0, 0.0, RADIUS, 0.0, 0.0]]))
    pose = scenario.start
    for k in range(10):
        sub = plain.system.rule.select(pose[0], pose[1])
        a, b = plain.command(pose, sub, 0.1 * k, 0.1 * k), timed_out.command(pose, sub,
                                                                             0.1 * k, 0.1 * k)
        assert a.twist == b.twist and a.lyapunov == b.lyapunov
        assert a.guard_scale == b.guard_scale
        pose = (pose[0] + 0.1, pose[1], pose[2])


def test_the_field_and_the_guard_take_the_movers_at_the_commands_time() -> None:
    """A mover moving away (no bias): the rows are W_k (24) at o_k(t), beta the scenario's
    rule, and the guard the core's moving_guard_scale over the hold from t."""
    scenario = corridor("one", (0.0, 0.0), (10.0, 0.0))
    path = ControlPath(scenario, 1.0)
    path.movers.put("r2/odom", 2.0, np.array([[3.0, 0.5, RADIUS, 0.5, 0.0]]))
    pose = (1.0, 0.0, 0.0)
    system, law = path.with_movers(pose, 3.0)
    np.testing.assert_array_equal(system.field.data.obstacles[-1],
                                  [3.5, 0.5, 0.5 * (2 * RADIUS) ** 2, 2 * RADIUS, 0.005])
    assert path.system.field.data.obstacles.shape[0] == 0  # the plan's own field untouched
    sub = path.system.rule.select(pose[0], pose[1])
    out = path.command(pose, sub, 3.0, 3.0)
    control = law.command(pose, sub)
    assert control is not None
    v, w = control[0]
    s = moving_guard_scale(system.field.data.obstacles, system.motion, 0.0, False, 0.0,
                           *pose, v, w, path.guard.hold, scenario.guard.margin)
    assert out.guard_scale == s
    assert out.twist[:2] == pytest.approx((v * s, w * s))


def test_the_guard_stops_a_command_into_a_crossing_mover() -> None:
    scenario = corridor("crossed", (0.0, 0.0), (10.0, 0.0))
    path = ControlPath(dataclasses.replace(scenario, guard=dataclasses.replace(
        scenario.guard, latency_steps=9.0)), 1.0)  # a hold of 1 s
    pose = (0.0, 0.0, 0.0)
    sub = path.system.rule.select(0.0, 0.0)
    assert path.command(pose, sub, 0.0, 0.0).guard_scale == 1.0
    path.movers.put("tracks", 0.0, np.array([[1.6, -1.6, 0.3, 0.0, 1.6]]))  # across ahead
    out = path.command(pose, sub, 0.0, 0.0)
    assert out.guard_scale < 1.0
    system, _ = path.with_movers(pose, 0.0)
    hold = path.guard.hold
    end = (out.twist[0] * hold, out.twist[1] * hold)
    assert moving_clearance(system.field.data.obstacles, system.motion, 0.0, hold, 0.0, 0.0,
                            *end) > 0.0


def meet(geometry: str, bias: float) -> dict[str, Any]:
    """Two point masses under two ControlPaths, each told the other's pose and velocity as
    a mover every step (as the nodes do from odometry): time, least distance, arrivals."""
    robots = [load_scenario(SCENARIOS / f"two_robots_{geometry}_{r}.yaml") for r in ("r1", "r2")]
    paths = [ControlPath(s, 1.0) for s in robots]
    pose = [np.array(s.start, dtype=float) for s in robots]
    velocity = [np.zeros(2), np.zeros(2)]
    dt, least = robots[0].integration.dt, math.inf
    saved = movers_module.PASS_RIGHT_BIAS
    movers_module.PASS_RIGHT_BIAS = bias
    try:
        for k in range(1000):
            t = k * dt
            for i, path in enumerate(paths):
                o = pose[1 - i]
                path.movers.put("other", t, np.array([[o[0], o[1], RADIUS,
                                                       *velocity[1 - i]]]))
            for i, path in enumerate(paths):
                sub = path.system.rule.select(pose[i][0], pose[i][1])
                bx, by, _ = path.command(tuple(pose[i]), sub, t, t).twist  # body frame
                c, s = math.cos(pose[i][2]), math.sin(pose[i][2])  # a point mass keeps yaw
                velocity[i] = np.array([c * bx - s * by, s * bx + c * by])
            for i in range(2):
                pose[i][:2] += velocity[i] * dt
            least = min(least, float(np.hypot(*(pose[0][:2] - pose[1][:2]))))
            if all(p.arrived for p in paths):
                break
    finally:
        movers_module.PASS_RIGHT_BIAS = saved
    return {"least": least, "arrived": [p.arrived for p in paths], "t": k * dt}


@pytest.mark.parametrize("geometry", ["head_on", "crossing"])
def test_two_controllers_pass_on_the_right_and_both_arrive(geometry: str) -> None:
    run = meet(geometry, movers_module.PASS_RIGHT_BIAS)
    assert run["arrived"] == [True, True]
    assert run["least"] > 2 * RADIUS


def test_without_the_tie_break_the_head_on_encounter_is_a_saddle() -> None:
    run = meet("head_on", 0.0)
    assert run["arrived"] == [False, False] and run["least"] > 2 * RADIUS


def test_mover_rows_copy_the_plans_rows_once() -> None:
    base = np.array([[1.0, 2.0, 0.5, 1.0, 0.01]])
    rows = MoverRows()
    a, _ = rows.place(base, np.array([[5.0, 5.0, 0.3, 0.0, 0.0]]), RADIUS, 0.01, 0.0, 0.0)
    b, motion = rows.place(base, np.array([[6.0, 5.0, 0.3, 0.0, 0.0]]), RADIUS, 0.01, 0.0, 0.0)
    assert a is b and motion.first == 1 and b[1, 0] == 6.0 and b[1, REACH] == 0.3 + RADIUS
    np.testing.assert_array_equal(b[:1], base)


def test_other_robot_radii_are_one_per_topic_one_for_all_or_ours() -> None:
    topics = ["/r2/odom", "/r3/odom"]
    assert robot_radii(topics, [0.4, 0.6], 0.5) == [0.4, 0.6]
    assert robot_radii(topics, [0.7], 0.5) == [0.7, 0.7]
    assert robot_radii(topics, [], 0.5) == [0.5, 0.5]
    assert robot_radii([], [0.4, 0.6], 0.5) == []
    assert robot_radii(topics, [0.1, 0.2, 0.3], 0.5) == (
        "other_robot_radii: 3 radii for 2 other_robots (give one per topic, one for all, "
        "or none for our robot_radius)")


def test_an_odometry_twist_is_rotated_from_the_child_frame() -> None:
    vx, vy = planar_motion(math.pi / 2, 1.0, 0.0)  # heading north, driving forward
    assert (vx, vy) == pytest.approx((0.0, 1.0))
    assert planar_motion(math.pi, 0.5, 0.25) == pytest.approx((-0.5, -0.25))


def test_another_clock_is_mapped_onto_ours_by_the_least_delayed_arrival() -> None:
    """Their clock runs 3 s behind ours; our newest odom is 0-0.1 s old at each arrival."""
    offset = ClockOffset()
    ages = [0.07, 0.02, 0.09, 0.0, 0.05]
    mapped = [offset.mapped(t + 3.0 - age, t) for t, age in zip(np.arange(5) * 0.1, ages,
                                                                 strict=True)]
    assert mapped[-1] == pytest.approx(0.4 + 3.0)  # once an arrival saw a fresh odom of ours
    assert all(m <= t + 3.0 + 1e-12 for m, t in zip(mapped, np.arange(5) * 0.1, strict=True))


def test_the_scenarios_moving_obstacles_and_the_movers_share_one_time_base() -> None:
    """A scenario's own moving obstacles (placed at o_k(t)) and a mover (at its position at
    t) in one field and one motion: every moving row is where its motion says at t, and a
    hold later where its velocity takes it."""
    scenario = load_scenario(SCENARIOS / "moving_known.yaml")
    path = ControlPath(scenario, limit=1.0)
    t = 2.0
    path.movers.put("r2/odom", 1.5, np.array([[10.0, 4.0, 0.3, -0.5, 0.2]]))
    system, _ = path.with_movers(np.array([3.0, 2.0, 0.0]), t)
    motion, rows = system.motion, system.field.data.obstacles
    own = len(scenario.moving_obstacles)
    assert motion.count.shape[0] == own + 1 and rows.shape[0] == motion.first + own + 1
    for j, obstacle in enumerate(scenario.moving_obstacles):
        x0, y0 = obstacle.start()
        vx, vy = obstacle.velocity
        assert rows[motion.first + j, :2] == pytest.approx((x0 + vx * t, y0 + vy * t))
    mover = motion.first + own
    ox, oy = motion.origin[own] + motion.velocity[own] * t
    assert (ox, oy) == pytest.approx(tuple(rows[mover, :2]))
    assert motion.velocity[own] == pytest.approx((-0.5, 0.2))
    # the guard sees all of them over the hold from t
    scale = path.guard.scaled(system, np.array([3.0, 2.0, 0.0]), (0.5, 0.0), t)
    assert all(math.isfinite(c) for c in scale)


def test_with_a_lidar_the_scenarios_moving_disks_reach_the_controller_only_as_tracks() -> None:
    """moving_scanned: the simulator holds the moving disks, the controller knows only the
    still ones (its movers come from lbcs/tracks), as the offline loop's Sensing does."""
    scenario = load_scenario(SCENARIOS / "moving_scanned.yaml")
    assert scenario.lidar is not None and scenario.moving_obstacles
    path = ControlPath(scenario, limit=1.0)
    assert not path.system.moving
    assert path.system.field.data.obstacles.shape[0] == len(scenario.obstacles)
    known = ControlPath(load_scenario(SCENARIOS / "moving_known.yaml"), limit=1.0)
    assert known.system.moving  # without a lidar they are known exactly
