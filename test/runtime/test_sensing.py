# SPDX-License-Identifier: Apache-2.0
"""runtime.sensing: a scan of the true world -> the disks the robot knows -> blocked -> a
new plan among every disk known now."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import SCENARIOS

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.perception.transforms import Pose2D
from lbcs_ros.planning.blocked import blocked_pieces
from lbcs_ros.planning.landmarks import LandmarkPlan
from lbcs_ros.runtime.sensing import Sensing, TrueWorld
from lbcs_ros.scenario import load_scenario

pytestmark = pytest.mark.ros_free

EXAMPLE = SCENARIOS / "example_9_4.yaml"
PLANNED = {"planning.enabled": True, "car.steering": "feasible", "lidar": {}}
# Across the first leg of example 9.4's planned path, (3, 2) -> (15.3, 2.4).
ACROSS = [[9.0, 2.2, 1.0]]


def test_an_unknown_disk_across_the_path_blocks_it_and_the_new_plan_avoids_it() -> None:
    scenario = load_scenario(EXAMPLE, {**PLANNED, "unknown_obstacles": ACROSS})
    assert not len(blocked_pieces(scenario.plan, scenario.obstacles, scenario.robot_radius,
                                  scenario.landmark_plan.margin))
    sensing, world = Sensing(scenario), TrueWorld(scenario)
    pose = Pose2D(*scenario.start)
    sensing.add_odometry(0, pose)
    seen = sensing.add_scan(world.scan(pose, 0))
    assert seen is not None and seen.blocked and sensing.scans == 1
    assert len(sensing.found) > 0
    assert len(sensing.disks()) == len(scenario.obstacles) + len(sensing.found)
    assert len(sensing.world().gains.beta) == len(sensing.disks())
    # every disk found covers a point of the unknown obstacle's surface
    gap = np.hypot(sensing.found[:, 0] - 9.0, sensing.found[:, 1] - 2.2) - 1.0
    assert (np.abs(gap) <= sensing.found[:, 2] + 1e-9).all()
    plan = sensing.replan(*scenario.start[:2])
    assert isinstance(plan, LandmarkPlan) and sensing.replans == 1
    assert not len(blocked_pieces(plan.path, sensing.disks(), scenario.robot_radius,
                                  plan.margin))
    # the true disk too: the found cells cover the side the robot will pass
    assert not len(blocked_pieces(plan.path, np.array(ACROSS), scenario.robot_radius, 0.0))


def test_a_disk_off_the_path_does_not_block() -> None:
    scenario = load_scenario(EXAMPLE, {**PLANNED, "unknown_obstacles": [[3.0, 12.0, 1.0]]})
    sensing, world = Sensing(scenario), TrueWorld(scenario)
    pose = Pose2D(*scenario.start)
    sensing.add_odometry(0, pose)
    seen = sensing.add_scan(world.scan(pose, 0))
    assert seen is not None and not seen.blocked and len(sensing.found) > 0


def test_without_a_lidar_there_is_no_true_world_to_scan() -> None:
    with pytest.raises(ScenarioError, match=r"^lidar: needed"):
        TrueWorld(load_scenario(EXAMPLE))


@pytest.mark.parametrize("remember", [False, True])
def test_a_cell_found_again_is_new_only_without_memory(remember: bool) -> None:
    """Seen, cleared (the disk is gone from the scan), seen again: the third scan adds its
    cells again unless the sensing remembers them (a static world's grazing beams)."""
    scenario = load_scenario(EXAMPLE, {**PLANNED, "unknown_obstacles": ACROSS})
    sensing, world = Sensing(scenario, remember=remember), TrueWorld(scenario)
    pose = Pose2D(*scenario.start)
    empty = world.disks[:0]
    added = []
    for k, disks in enumerate((world.disks, empty, world.disks)):
        world.disks = disks
        sensing.add_odometry(k, pose)
        seen = sensing.add_scan(world.scan(pose, k))
        assert seen is not None
        added.append(len(seen.result.added_disks))
    assert added[0] > 0
    assert added[2] == (0 if remember else added[0])
    assert len(sensing.found) == (added[0] if remember else added[2])
