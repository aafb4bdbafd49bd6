# SPDX-License-Identifier: Apache-2.0
"""The simulator's moving obstacles without ROS: the swept scan sees each disk where it is at
the beam's time, the collision check takes them over each step with the contact's kind
(the robot's, struck), a moving disk's start is no still obstacle, and the controller's
command path commands among them exactly as the sampled loop does."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from lbcs_ros.core.frames import command_to_body
from lbcs_ros.core.motion import MovingObstacle
from lbcs_ros.perception.transforms import Pose2D
from lbcs_ros.planning.landmarks import plan_scenario
from lbcs_ros.runtime.control import ControlPath
from lbcs_ros.runtime.goals import with_obstacles
from lbcs_ros.runtime.plant import Plant
from lbcs_ros.runtime.sim_world import SimulatedLaser, moving_disks
from lbcs_ros.scenario import Scenario, load_scenario, parse_scenario
from lbcs_ros.scenario.lidar import LidarSettings

pytestmark = pytest.mark.ros_free

MOVING_KNOWN = Path(__file__).resolve().parents[2] / "config" / "scenarios" / "moving_known.yaml"
STILL = (0.0, 0.0, 0.0)


def with_moving(moving: list[dict[str, Any]], **changes: Any) -> Scenario:
    """moving_known's world (start (3, 2)) with these `moving_obstacles` instead."""
    data = yaml.safe_load(MOVING_KNOWN.read_text())
    data.update(moving_obstacles=moving, **changes)
    return parse_scenario(data)


def plant_of(scenario: Scenario, dt: float = 0.01, t_final: float = 10.0) -> Plant:
    return Plant(scenario.build_system(), scenario.start, dt, t_final, True)


def run_until_collision(plant: Plant, twist: tuple[float, float, float], steps: int) -> int:
    for k in range(steps):
        plant.step(twist)
        if plant.status() == "collision":
            return k
    return -1


def test_each_beam_sees_a_moving_disk_where_it_is_at_the_beams_time() -> None:
    settings = LidarSettings(beams=90, range_max=10.0, rate=2.0)  # a slow sweep: 0.5 s
    disk = MovingObstacle(0.5, position=(3.0, -3.0), velocity=(0.0, 12.0))  # fast, across
    laser = SimulatedLaser(settings, np.zeros((0, 3)), moving=(disk,))
    system = load_scenario(MOVING_KNOWN).build_system()
    scans = []
    for k in range(12):  # the robot stands at the origin
        scans += laser.advance(system, k * 0.05, STILL, STILL, 0.05)
    (scan,) = scans
    times = laser.beam_time(np.arange(settings.beams)) - settings.period  # scan 0's
    disks = moving_disks((disk,), times)
    lidar = settings.sensor()
    expected = [lidar.true_ranges(Pose2D(*STILL), disks[i])[i] for i in range(settings.beams)]
    seen = np.isfinite(scan.ranges)
    assert seen.sum() >= 2  # the disk crosses the beams that look at it
    np.testing.assert_array_equal(seen, np.isfinite(expected))
    np.testing.assert_allclose(scan.ranges[seen], np.asarray(expected)[seen], rtol=0.0,
                               atol=1e-12)  # the beam's angle composed otherwise: ulps
    held_still = lidar.true_ranges(Pose2D(*STILL), disks[0])  # the disk at t = 0 only
    assert not np.array_equal(np.isfinite(held_still), seen)


def test_a_moving_disk_driven_into_the_still_robot_strikes_it() -> None:
    scenario = with_moving([{"radius": 0.5, "position": [3.0, 6.0], "velocity": [0.0, -2.0]}])
    plant = plant_of(scenario)
    k = run_until_collision(plant, STILL, 400)
    assert 140 <= k <= 150  # gap 3 m to its reach at 2 m/s
    assert plant.hit_name == "moving_obstacles[0] (struck)"
    assert plant.verdict("collision") == "collided with moving_obstacles[0] (struck)"
    assert plant.collision().endswith("the step entered moving_obstacles[0] (struck)")


def test_a_robot_that_drives_into_a_moving_disk_is_the_robots_collision() -> None:
    scenario = with_moving([{"radius": 0.5, "position": [6.0, 2.0], "velocity": [0.0, 0.1]}])
    plant = plant_of(scenario)
    assert run_until_collision(plant, (2.0, 0.0, 0.0), 400) >= 0
    assert plant.hit_name == "moving_obstacles[0] (the robot's)"


def test_where_a_moving_disk_was_at_t_0_is_free_once_it_left() -> None:
    """Its field row starts at o(0): the still check must not take it for an obstacle."""
    scenario = with_moving([{"radius": 0.5, "position": [5.0, 2.5], "velocity": [0.0, 20.0]}])
    plant = plant_of(scenario)
    assert run_until_collision(plant, (2.0, 0.0, 0.0), 200) == -1
    assert plant.state[0] > 6.0


def test_a_moving_disk_strikes_the_robot_standing_after_the_finish() -> None:
    scenario = with_moving([{"radius": 0.5, "position": [3.0, 9.0], "velocity": [0.0, -2.0]}])
    plant = plant_of(scenario)
    for _ in range(50):
        assert plant.stand() == [] and plant.status() is None
    for _ in range(400):
        plant.stand()
        if plant.status() == "collision":
            break
    assert plant.hit_name == "moving_obstacles[0] (struck)"


def test_the_controller_commands_among_moving_obstacles_as_the_sampled_loop() -> None:
    """Each row of `--mode sampled` on moving_known (dt 0.05: the guard scales 5 commands)
    fed to the controller's command path at its time: the same command and guard scale."""
    scenario = load_scenario(MOVING_KNOWN, {"integration.dt": 0.05})
    run = scenario.run(mode="sampled")
    assert run.status == "reached"
    path = ControlPath(scenario, math.inf)  # the point mass unlimited, as the file has it
    system = path.system
    scales = run["guard_scale"]
    assert np.count_nonzero(scales < 1.0) >= 3
    for k in range(len(run) - 1):
        pose = (run["x"][k], run["y"][k], run["theta"][k])
        sub = system.rule.select(pose[0], pose[1])
        out = path.command(pose, sub, run["t"][k], run["t"][k])
        expected = command_to_body((run["v"][k], run["w"][k]), pose[2], system.model)
        assert out.twist == pytest.approx(expected, rel=0.0, abs=1e-12), k
        assert out.guard_scale == pytest.approx(scales[k], rel=0.0, abs=1e-12), k


def test_a_plan_among_more_disks_keeps_the_moving_obstacles_last() -> None:
    """The detector plans among the still obstacles (and the disks a map or scan adds);
    the plan's system keeps the moving ones as its last rows, with their beta_k."""
    scenario = load_scenario(MOVING_KNOWN)
    q = len(scenario.obstacles)
    found = np.array([[10.0, 4.0, 0.5]])
    planned = plan_scenario(with_obstacles(scenario, found), (3.0, 2.0, 0.0), (25.0, 25.0))
    assert planned.moving_obstacles == scenario.moving_obstacles
    system = planned.build_system()
    rows = system.field.data.obstacles
    assert rows.shape[0] == q + 1 + 2 and system.motion.first == q + 1
    assert rows[q, :2].tolist() == [10.0, 4.0]
    assert planned.gains.beta[q + 1:] == scenario.gains.beta[q:]
