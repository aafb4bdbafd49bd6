# SPDX-License-Identifier: Apache-2.0
"""The scenario's `moving_obstacles` (issue 20): its checks, its round trip, its runs."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from conftest import SCENARIOS

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.io.files import read_yaml
from lbcs_ros.scenario import parse_scenario

pytestmark = pytest.mark.ros_free

BASE = read_yaml(SCENARIOS / "example_8_2.yaml", ScenarioError)
CROSSING = {"radius": 0.8, "position": [20.0, 5.0], "velocity": [-0.4, 0.4]}
LOOP = {"radius": 0.5, "waypoints": [[10.0, 10.0], [15.0, 10.0], [15.0, 15.0]], "speed": 0.5}


def scenario(moving: Any, **overrides: Any) -> Any:
    return parse_scenario({**BASE, "moving_obstacles": moving}, overrides)


@pytest.mark.parametrize(("moving", "key", "reason"), [
    ({"radius": 1.0}, "moving_obstacles", "must be a list"),
    ([{"radius": 1.0, "position": [5, 5]}], "moving_obstacles[0]", "{radius, position, "
     "velocity}"),
    ([{**CROSSING, "speed": 1.0}], "moving_obstacles[0]", "got keys"),
    ([{**CROSSING, "colour": 1}], "moving_obstacles[0].colour", "unknown key"),
    ([{**CROSSING, "radius": 0.0}], "moving_obstacles[0].radius", "must be > 0"),
    ([{**CROSSING, "velocity": [1.0]}], "moving_obstacles[0].velocity", ""),
    ([{**LOOP, "waypoints": [[1.0, 1.0]]}], "moving_obstacles[0].waypoints", "at least two"),
    ([{**LOOP, "waypoints": [[1, 1], [1, 1], [2, 2]]}], "moving_obstacles[0].waypoints[0]",
     "length 0"),
    ([{**LOOP, "speed": -1.0}], "moving_obstacles[0].speed", "must be >= 0"),
    ([CROSSING, {"radius": 1.0, "position": [3.5, 2.0], "velocity": [0, 0]}],
     "moving_obstacles[1]", "covers the start at t = 0"),
])
def test_bad_entries_name_the_field(moving: Any, key: str, reason: str) -> None:
    with pytest.raises(ScenarioError) as err:
        scenario(moving)
    assert str(err.value).startswith(key + ":") and reason in str(err.value)


def test_beta_counts_the_moving_obstacles_after_the_still_ones() -> None:
    with pytest.raises(ScenarioError) as err:
        scenario([CROSSING], **{"gains.beta": [0.005] * 15})
    assert "gains.beta" in str(err.value) and "16" in str(err.value)
    s = scenario([CROSSING], **{"gains.beta": [0.005] * 15 + [0.01]})
    assert s.gains.beta[-1] == 0.01 and s.field().data.obstacles.shape[0] == 16


def test_the_section_round_trips_and_runs_are_recorded_with_it() -> None:
    s = scenario([CROSSING, LOOP])
    again = parse_scenario(s.to_mapping())
    assert again.moving_obstacles == s.moving_obstacles
    run = s.run(t_final=2.0)
    assert run.world["moving_obstacles"] == s.to_mapping()["moving_obstacles"]
    assert run.summary()["collisions_robot"] == 0
    # without the section: none of the keys
    plain = parse_scenario(BASE)
    assert "moving_obstacles" not in plain.to_mapping()
    assert "collisions_robot" not in plain.run(t_final=0.5).summary()


def test_a_disk_that_runs_over_a_still_robot_strikes_it() -> None:
    """The robot cannot get out of the way (it is already in the target, but the run goes
    on): the disk reaches it, and the contact is the disk's, not the robot's."""
    coming = {"radius": 0.5, "position": [25.0, 30.0], "velocity": [0.0, -2.0]}
    s = parse_scenario({**BASE, "start": [25.0, 25.0, 0.0], "target": {"position": [25.0, 25.2],
                        "radius": 0.5}, "moving_obstacles": [coming]},
                       {"integration.stop_at_target": False, "integration.t_final": 5.0,
                        "integration.mode": "sampled", "stall.enabled": False})
    run = s.run()
    assert run.status == "collision" and run.collision.kind == "struck"
    assert run.collision.obstacle == len(s.obstacles)
    assert run.summary()["collisions_struck"] == 1 and run.summary()["collisions_robot"] == 0


@pytest.mark.parametrize("mode", ["safe", "sampled"])
def test_the_safe_modes_keep_every_moving_disk_out_over_each_step(mode: str) -> None:
    s = scenario([CROSSING, LOOP], **{"integration.mode": mode})
    run = s.run()
    assert run.status == "reached"
    sys = s.build_system()
    motion = sys.motion
    from lbcs_ros.core.motion import moving_centre
    t = run["t"]
    for j, o in enumerate(s.moving_obstacles):
        c = np.array([moving_centre(motion, j, float(tk))[:2] for tk in t])
        gap = np.hypot(run["x"] - c[:, 0], run["y"] - c[:, 1]) - o.radius - s.robot_radius
        assert gap.min() > 0.0
    assert np.all(run["clearance"] > 0.0)
    assert math.isfinite(run.summary()["closest_approach"])


@pytest.mark.parametrize("velocity", [[0.0, 0.0], [-1.0, -1.0]])
def test_a_paper_step_into_a_moving_disk_is_the_robots_collision(velocity: list) -> None:
    """Paper mode's fixed RK4 step carries the robot into a disk on its way (NOTES), still
    or coming toward it: the robot moved toward it, so the contact is the robot's."""
    s = parse_scenario({**BASE, "landmarks": [], "obstacles": [],
                        "moving_obstacles": [{"radius": 1.0, "position": [14.0, 13.5],
                                              "velocity": velocity}]},
                       {"integration.mode": "paper", "integration.dt": 1.0,
                        "gains.beta": 1e-9, "gains.gamma": 0.05, "stall.enabled": False})
    run = s.run()
    assert run.status == "collision" and run.collision.kind == "robot"
    assert run.summary()["collisions_robot"] == 1
