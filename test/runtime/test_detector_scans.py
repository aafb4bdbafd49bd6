# SPDX-License-Identifier: Apache-2.0
"""Issue 19, item 4 without DDS: the detector's scans go through the offline loop's
`Sensing`; a scan that shows the plan blocked plans the goal again within that scan, among
the disks found, and the follower rebuilds that plan among the same disks."""

from __future__ import annotations

import numpy as np
import pytest
from goal_world import write_world

from lbcs_ros.maps.cover import cover_disks
from lbcs_ros.maps.grid import OccupancyMap
from lbcs_ros.perception.lidar import Grid, Lidar
from lbcs_ros.perception.scan import LaserScan, Mounting
from lbcs_ros.perception.transforms import Pose2D, TransformBuffer
from lbcs_ros.runtime.detector_scans import DetectorScans
from lbcs_ros.runtime.goals import GoalPlanner, PlanInputs, follow_plan
from lbcs_ros.scenario import load_scenario

pytestmark = pytest.mark.ros_free

DT_NS = 100_000_000
HIDDEN = np.array([[6.4, 0.8, 0.3]])  # on the plan's last leg, not in the file
POSE = (3.19, 1.6, 0.0)  # at the plan's first corner, past the known disk: HIDDEN in view


def scan_at(lidar: Lidar, pose: tuple[float, float, float], disks: np.ndarray,
            stamp: int, grid: Grid | None = None) -> LaserScan:
    ranges = lidar.scan(Pose2D(*pose), disks, grid)
    return LaserScan(lidar.angle_min, lidar.angle_increment, 0.0, lidar.range_min,
                     lidar.range_max, ranges, stamp)


def test_a_scan_that_blocks_the_plan_replans_it_and_the_follower_gets_the_same(
        tmp_path) -> None:
    world = load_scenario(write_world(tmp_path))
    planner = GoalPlanner(world, "odom")
    scans = DetectorScans(planner)
    lidar = Lidar(beams=360, range_max=12.0)
    truth = np.vstack((world.obstacles, HIDDEN))
    pose = POSE
    planner.odom(0, pose)
    assert scans.odom(0, pose) == []
    assert scans.scan(scan_at(lidar, pose, world.obstacles, 0), Mounting.of(
        Pose2D(0.0, 0.0, 0.0))) == []  # only the known disks: nothing new
    said = scans.scan(scan_at(lidar, pose, truth, DT_NS // 2), Mounting.of(
        Pose2D(0.0, 0.0, 0.0)))
    assert said == [] and scans.sensing.watch.waiting  # waits for odometry after it
    (verdict,) = scans.odom(DT_NS, pose)
    assert verdict.accepted and "blocks the plan" in verdict.text
    assert planner.pending is not None
    plan = planner.odom(2 * DT_NS, pose)
    assert plan is not None and len(plan.obstacles) == len(scans.sensing.found) > 0
    found = plan.obstacles
    # every found disk is near the hidden one, and the new path keeps clear of it
    assert np.all(np.hypot(found[:, 0] - HIDDEN[0, 0], found[:, 1] - HIDDEN[0, 1])
                  <= HIDDEN[0, 2] + 0.1)
    scans.follow(plan)
    rebuilt = follow_plan(world, PlanInputs(plan.start, plan.goal, plan.obstacles))
    assert np.array_equal(rebuilt.landmarks, plan.scenario.landmarks)
    assert np.array_equal(rebuilt.obstacles, plan.scenario.obstacles)
    # the same world scanned again: nothing new, no replan
    scans.odom(3 * DT_NS, pose)
    assert scans.scan(scan_at(lidar, pose, truth, 3 * DT_NS), Mounting.of(
        Pose2D(0.0, 0.0, 0.0))) == []
    assert planner.pending is None


MAP_ODOM = Pose2D(0.4, -0.3, 0.1)  # map -> odom: odom points in map
CENTRED = Mounting.of(Pose2D(0.0, 0.0, 0.0))


def wall_map() -> OccupancyMap:
    """A map (in `map`) of one wall, 6 m by 0.3 m, above the plan."""
    data = np.zeros((40, 80), dtype=np.int8)
    data[30:33, 10:70] = 100
    return OccupancyMap(data, 0.1, (0.0, 0.0, 0.0))


def test_the_walls_of_a_map_from_the_topic_are_known_to_the_scans(tmp_path) -> None:
    world = load_scenario(write_world(tmp_path))
    buffer = TransformBuffer()
    buffer.set("map", "odom", 0, MAP_ODOM, static=True)
    planner = GoalPlanner(world, "odom", "map", buffer)
    lidar = Lidar(beams=360, range_max=12.0)
    grid = wall_map()
    # The true wall in odom, for the simulated laser.
    x, y = MAP_ODOM.inverse().apply([[0.0, 0.0]])[0]
    wall = Grid(grid.blocked(), grid.resolution, (x, y, -MAP_ODOM.yaw))
    pose = POSE
    planner.odom(0, pose)
    early = DetectorScans(planner)  # its layer made before the map came: known by `follow`
    early.odom(0, pose)
    assert early.scan(scan_at(lidar, pose, world.obstacles, 0), CENTRED) == []
    cover = cover_disks(grid)
    xmin, xmax, ymin, ymax = grid.extent()
    planner.set_map(cover.disks, "map", [[xmin, ymin], [xmax, ymin], [xmin, ymax],
                                         [xmax, ymax]])
    assert planner.again("a new map on map").accepted
    plan = planner.odom(DT_NS, pose)
    assert plan is not None and len(plan.map_disks) == len(cover.disks)
    early.follow(plan)
    late = DetectorScans(planner)  # its layer made with the map in force: known by `start`
    for k, scans in enumerate((early, late)):
        stamp = (2 + k) * DT_NS
        planner.odom(stamp, pose)
        scans.odom(stamp, pose)
        assert scans.scan(scan_at(lidar, pose, world.obstacles, stamp, wall), CENTRED) == []
        assert len(scans.sensing.found) == 0 and planner.pending is None
    # A disk not on the map is found, among the map's walls.
    stamp = 4 * DT_NS
    planner.odom(stamp, pose)
    late.odom(stamp, pose)
    truth = np.vstack((world.obstacles, HIDDEN))
    late.scan(scan_at(lidar, pose, truth, stamp, wall), CENTRED)
    found = late.sensing.found
    assert len(found) > 0
    assert np.all(np.hypot(found[:, 0] - HIDDEN[0, 0], found[:, 1] - HIDDEN[0, 1])
                  <= HIDDEN[0, 2] + 0.1)
