# SPDX-License-Identifier: Apache-2.0
"""The scan pipeline: an obstacle the plan does not know, seen by the simulated lidar,
blocks the plan within the scan that shows it; goals kept in map follow map -> odom."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lbcs_ros.perception.lidar import Lidar
from lbcs_ros.perception.obstacle_layer import ObstacleLayer
from lbcs_ros.perception.scan import LaserScan, Mounting
from lbcs_ros.perception.transforms import NS, Pose2D, TransformBuffer
from lbcs_ros.planning.paths import PlannedPath, plan_path
from lbcs_ros.runtime.goals import FramedGoal
from lbcs_ros.runtime.scans import ScanWatch

pytestmark = pytest.mark.ros_free

RADIUS = 0.2
MOUNT = Pose2D(0.1, 0.0, 0.0)


def simulated(lidar: Lidar, pose: Pose2D, disks: np.ndarray, stamp_ns: int) -> LaserScan:
    return LaserScan(lidar.angle_min, lidar.angle_increment, 0.0, lidar.range_min,
                     lidar.range_max, lidar.scan(pose, disks), stamp_ns)


def watch() -> ScanWatch:
    return ScanWatch(ObstacleLayer.around((5.0, 0.0), 8.0, 0.05), Mounting.of(MOUNT), RADIUS)


def test_an_unknown_disk_on_the_plan_triggers_a_replan_in_its_scan() -> None:
    known = np.array([[5.0, 3.0, 1.0]])
    unknown = np.array([[6.0, 0.0, 0.5]])
    path = plan_path((0.0, 0.0), (10.0, 0.0), known, RADIUS)
    assert isinstance(path, PlannedPath) and len(path.vertices) == 2  # straight: it hits
    w = watch()
    w.set_path(path)
    lidar = Lidar(beams=360, range_max=12.0, mounting=MOUNT)
    pose = Pose2D(0.0, 0.0, 0.0)
    assert w.add_scan(simulated(lidar, pose, np.vstack((known, unknown)), 0)) is None  # waits
    (result,) = w.add_odometry(0, pose)
    assert result.replan and result.blocked.tolist() == [0]
    replanned = plan_path((0.0, 0.0), (10.0, 0.0), np.vstack((known, result.added_disks)),
                          RADIUS)
    assert isinstance(replanned, PlannedPath)
    # the same world seen again adds nothing: no second replan
    assert w.add_odometry(NS // 10, pose) == []
    again = w.add_scan(simulated(lidar, pose, np.vstack((known, unknown)), NS // 10))
    assert again is not None and again.added_disks.size == 0 and not again.replan


def test_a_disk_off_the_plan_does_not() -> None:
    path = plan_path((0.0, 0.0), (10.0, 0.0), np.zeros((0, 3)), RADIUS)
    w = watch()
    w.set_path(path)
    w.add_odometry(0, Pose2D(0.0, 0.0, 0.0))
    lidar = Lidar(beams=360, range_max=12.0, mounting=MOUNT)
    result = w.add_scan(simulated(lidar, Pose2D(0, 0, 0), np.array([[5.0, 2.0, 0.5]]), 0))
    assert result is not None and result.added_disks.size and not result.replan


def test_passed_pieces_are_not_checked() -> None:
    path = plan_path((0.0, 0.0), (10.0, 0.0), np.array([[5.0, 0.0, 1.0]]), RADIUS)
    assert isinstance(path, PlannedPath)
    w = watch()
    w.set_path(path, ahead=1)
    w.add_odometry(0, Pose2D(9.5, 0.0, 0.0))
    lidar = Lidar(beams=360, range_max=12.0, mounting=MOUNT)
    first = path.vertices[:2].mean(axis=0)
    result = w.add_scan(simulated(lidar, Pose2D(9.5, 0, 0), np.array([[*first, 0.3]]), 0))
    assert result is not None and result.added_disks.size and not result.replan


def test_a_scan_while_the_robot_moves_waits_for_odometry_after_its_last_beam() -> None:
    w = watch()
    w.add_odometry(0, Pose2D(0.0, 0.0, 0.0))
    scan = LaserScan(0.0, 0.1, 0.01, 0.1, 12.0, np.full(10, 3.0), NS // 100)
    assert w.add_scan(scan) is None
    assert w.add_odometry(NS // 20, Pose2D(0.05, 0.0, 0.0)) == []  # 0.05 s < last beam 0.1 s
    (result,) = w.add_odometry(NS // 5, Pose2D(0.2, 0.0, 0.0))
    # beam i at 0.01 + 0.01 i s, the robot at 1 m/s
    np.testing.assert_allclose(result.points.origins[:, 0], 0.1 + 0.01 + 0.01 * np.arange(10),
                               atol=1e-9)


def test_a_goal_in_map_follows_map_to_odom() -> None:
    tf = TransformBuffer()
    goal = FramedGoal("map", 4.0, 1.0)
    tf.set("map", "odom", 0, Pose2D(1.0, 0.0, 0.0))
    assert goal.in_frame(tf, "odom", None) == pytest.approx((3.0, 1.0))
    # localization corrects: odom turned by 90 degrees in map
    tf.set("map", "odom", NS, Pose2D(1.0, 0.0, math.pi / 2))
    assert goal.in_frame(tf, "odom", None) == pytest.approx((1.0, -3.0))
    assert goal.in_frame(tf, "odom", NS // 2) == pytest.approx(
        Pose2D(1.0, 0.0, math.pi / 4).inverse().apply(np.array([[4.0, 1.0]]))[0].tolist())
    assert FramedGoal("odom", 2.0, 2.0).in_frame(tf, "odom", None) == (2.0, 2.0)


def test_a_scan_older_than_the_odometry_kept_is_dropped_and_counted() -> None:
    w = watch()
    for k in range(40):
        w.add_odometry(k * NS // 10, Pose2D(0.0, 0.0, 0.0))
    assert w.add_scan(LaserScan(0.0, 0.1, 0.0, 0.1, 12.0, np.full(4, 3.0), 0)) is None
    assert w.dropped == 1 and not w.waiting
