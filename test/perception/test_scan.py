# SPDX-License-Identifier: Apache-2.0
"""Scans to points in the odom frame: REP 117 kinds, the pose per beam, the mounting."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.perception.lidar import Lidar
from lbcs_ros.perception.scan import (
    HIT,
    INVALID,
    NO_RETURN,
    TOO_CLOSE,
    LaserScan,
    Mounting,
    classify,
    odometry_at,
    scan_points,
)
from lbcs_ros.perception.transforms import NS, Pose2D, Transform3D, interpolate

pytestmark = pytest.mark.ros_free


def a_scan(lidar: Lidar, ranges: np.ndarray, stamp_ns: int = 0,
           time_increment: float = 0.0) -> LaserScan:
    return LaserScan(lidar.angle_min, lidar.angle_increment, time_increment, lidar.range_min,
                     lidar.range_max, ranges, stamp_ns)


def test_rep117_kinds() -> None:
    r = [0.5, math.inf, -math.inf, math.nan, 0.05, 13.0, 0.12, 12.0]
    assert classify(np.array(r), 0.12, 12.0).tolist() == [
        HIT, NO_RETURN, TOO_CLOSE, INVALID, INVALID, INVALID, HIT, HIT]


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000))
def test_simulated_returns_land_on_the_disks(seed: int) -> None:
    rng = np.random.default_rng(seed)
    disks = np.column_stack((rng.uniform(-6, 6, (5, 2)), rng.uniform(0.3, 1.0, 5)))
    mount = Pose2D(float(rng.uniform(-0.3, 0.3)), float(rng.uniform(-0.3, 0.3)),
                   float(rng.uniform(-3, 3)))
    lidar = Lidar(beams=90, range_max=15.0, mounting=mount)
    pose = Pose2D(float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1)), float(rng.uniform(-3, 3)))
    ranges = lidar.scan(pose, disks)
    points = scan_points(a_scan(lidar, ranges), np.array([0, NS]),
                         np.array([pose, pose]), Mounting.of(mount))
    hit = points.kind == HIT
    gap = np.hypot(points.ends[hit, None, 0] - disks[:, 0], points.ends[hit, None, 1]
                   - disks[:, 1]) - disks[:, 2]
    assert np.abs(gap).min(axis=1).max(initial=0.0) < 1e-9
    laser = pose.compose(mount)
    np.testing.assert_allclose(points.origins, np.tile([laser.x, laser.y], (90, 1)), atol=1e-12)
    np.testing.assert_allclose(points.ranges[hit], ranges[hit], rtol=1e-12)


def test_no_return_reaches_the_clearing_range_and_others_stay_at_the_laser() -> None:
    lidar = Lidar(beams=4, range_max=5.0)
    scan = a_scan(lidar, np.array([math.inf, -math.inf, math.nan, 2.0]))
    points = scan_points(scan, np.array([0, NS]), np.zeros((2, 3)), Mounting.of(Pose2D(0, 0, 0)),
                         clear_range=3.0)
    np.testing.assert_allclose(points.ends, [[-3.0, 0.0], [0, 0], [0, 0], [0.0, 2.0]],
                               atol=1e-12)
    assert points.counts() == {"hit": 1, "no_return": 1, "too_close": 1, "invalid": 1}


def test_each_beam_at_its_own_time_and_pose() -> None:
    # the robot drives +x at 1 m/s and turns at 1 rad/s; a 4-beam scan over 0.3 s
    stamps = np.array([0, NS // 2, NS])
    poses = np.array([[0.0, 0.0, 3.0], [0.5, 0.0, 3.5], [1.0, 0.0, 4.0]])  # yaw past pi
    scan = LaserScan(0.0, 0.0, 0.1, 0.0, 10.0, np.ones(4), 200_000_000)
    points = scan_points(scan, stamps, poses, Mounting.of(Pose2D(0, 0, 0)))
    for i in range(4):
        t = 0.2 + 0.1 * i
        p = interpolate(Pose2D(*poses[0]), Pose2D(*poses[1]), t / 0.5) if t <= 0.5 else \
            interpolate(Pose2D(*poses[1]), Pose2D(*poses[2]), (t - 0.5) / 0.5)
        np.testing.assert_allclose(points.ends[i], [p.x + math.cos(p.yaw), math.sin(p.yaw)],
                                   atol=1e-9)


def test_yaw_interpolates_the_short_way_across_pi() -> None:
    _, _, yaw = odometry_at(np.array([0, 10]), np.array([[0, 0, math.pi - 0.1],
                                                         [0, 0, -math.pi + 0.1]]), np.array([5]))
    assert abs(math.remainder(yaw[0] - math.pi, 2 * math.pi)) < 1e-12


def test_upside_down_laser_mirrors_the_beams() -> None:
    mount = Mounting.of(Transform3D((0.0, 0.0, 0.2), (1.0, 0.0, 0.0, 0.0)))  # roll pi
    scan = LaserScan(math.pi / 2, 0.0, 0.0, 0.0, 5.0, np.array([1.0]), 0)
    points = scan_points(scan, np.array([0, 1]), np.zeros((2, 3)), mount)
    np.testing.assert_allclose(points.ends[0], [0.0, -1.0], atol=1e-12)


def test_beams_outside_the_odometry_are_refused() -> None:
    scan = LaserScan(0.0, 0.01, 0.01, 0.0, 10.0, np.ones(10), 0)
    with pytest.raises(ScenarioError, match=r"^scan.header.stamp: beams from 0\.0+ to 0\.09"):
        scan_points(scan, np.array([0, 50_000_000]), np.zeros((2, 3)),
                    Mounting.of(Pose2D(0, 0, 0)))


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"range_max": 0.0}, "scan.range_max"), ({"angle_increment": math.nan},
                                               "scan.angle_increment"),
    ({"range_min": -1.0}, "scan.range_min"), ({"ranges": np.ones((2, 2))}, "scan.ranges")])
def test_bad_scans_name_the_field(kwargs: dict, field: str) -> None:
    values = {"angle_min": 0.0, "angle_increment": 0.1, "time_increment": 0.0,
              "range_min": 0.1, "range_max": 5.0, "ranges": np.ones(3), "stamp_ns": 0}
    with pytest.raises(ScenarioError, match=rf"^{field}: "):
        LaserScan(**(values | kwargs))
