# SPDX-License-Identifier: Apache-2.0
"""LaserScan and TF messages to and from the perception layer (messages only, no DDS)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from builtin_interfaces.msg import Time

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.perception.lidar import Lidar
from lbcs_ros.perception.scan import HIT, Mounting, scan_points
from lbcs_ros.perception.transforms import NS, Pose2D, TransformBuffer
from lbcs_ros.ros.scan_messages import (
    add_transforms,
    mounting_transform,
    scan_from_message,
    scan_message,
    transform_from_message,
)
from lbcs_ros.ros.tf import tf_message_class


def test_a_simulated_scan_round_trips_through_the_message() -> None:
    lidar = Lidar(beams=360, range_max=12.0, mounting=Pose2D(0.1, 0.0, 0.0))
    disks = np.array([[3.0, 0.0, 0.5], [-2.0, 1.0, 0.4], [0.0, 12.5, 1.0]])  # one out of range
    ranges = lidar.scan(Pose2D(0.0, 0.0, 0.0), disks)
    msg = scan_message(lidar, ranges, Time(sec=2, nanosec=5), "laser", 0.1)
    scan = scan_from_message(msg)
    assert scan.stamp_ns == 2 * NS + 5 and len(scan.ranges) == 360
    same = np.isfinite(ranges)
    np.testing.assert_allclose(scan.ranges[same], ranges[same], rtol=1e-7)  # float32
    assert (np.isinf(scan.ranges) == np.isinf(ranges)).all()
    assert (np.sign(scan.ranges[~same]) == np.sign(ranges[~same])).all()
    points = scan_points(scan, np.array([2 * NS, 3 * NS]), np.zeros((2, 3)),
                         Mounting.of(lidar.mounting))
    hits = points.ends[points.kind == HIT]
    gap = np.hypot(hits[:, None, 0] - disks[:, 0], hits[:, None, 1] - disks[:, 1]) - disks[:, 2]
    assert np.abs(gap).min(axis=1).max() < 1e-5


def test_a_bad_scan_message_names_its_field() -> None:
    msg = scan_message(Lidar(beams=4), np.ones(4), Time(), "laser", 0.1)
    msg.range_max = 0.0
    with pytest.raises(ScenarioError, match=r"^scan.range_max: "):
        scan_from_message(msg)


def test_transforms_into_the_buffer() -> None:
    TFMessage, why = tf_message_class()
    if TFMessage is None:
        pytest.skip(why)
    tf = TransformBuffer()
    static = mounting_transform("base_link", "laser", Pose2D(0.2, 0.0, math.pi / 2), 0.3)
    assert add_transforms(tf, TFMessage(transforms=[static]), static=True) == []
    odom = mounting_transform("/odom", "base_link", Pose2D(1.0, 2.0, 0.0))
    odom.header.stamp = Time(sec=1)
    bad = mounting_transform("map", "odom", Pose2D(0.0, 0.0, 0.0))
    bad.transform.rotation.w = 0.0
    refused = add_transforms(tf, TFMessage(transforms=[odom, bad]), static=False)
    assert refused == ["map -> odom: must be a nonzero finite quaternion, got [0.0, 0.0, 0.0, 0.0]"]
    laser = tf.lookup_2d("odom", "laser", NS)
    assert (laser.x, laser.y) == pytest.approx((1.2, 2.0)) and laser.yaw == pytest.approx(
        math.pi / 2)
    parent, child, ns, t = transform_from_message(static)
    assert (parent, child, ns, t.translation) == ("base_link", "laser", 0, (0.2, 0.0, 0.3))


def test_an_occupancy_grid_message_decodes_to_the_maps_cells() -> None:
    """The detector's `map`: the message's cells as `maps` reads them; bad fields named."""
    from nav_msgs.msg import OccupancyGrid

    from lbcs_ros.ros.scan_messages import grid_from_occupancy

    msg = OccupancyGrid()
    msg.header.frame_id = "map"
    msg.info.resolution = 0.05
    msg.info.width, msg.info.height = 3, 2
    msg.info.origin.position.x, msg.info.origin.position.y = -1.0, 2.0
    msg.info.origin.orientation.w = 1.0
    msg.data = [0, 100, -1, 0, 0, 100]
    grid = grid_from_occupancy(msg)
    assert grid.data.tolist() == [[0, 100, -1], [0, 0, 100]] and grid.origin == (-1.0, 2.0, 0.0)
    assert grid.blocked().tolist() == [[False, True, True], [False, False, True]]
    msg.info.resolution = 0.0
    with pytest.raises(ScenarioError, match=r"map: info\.resolution"):
        grid_from_occupancy(msg)


def test_the_lasers_mounting_comes_from_tf_static_only() -> None:
    from lbcs_ros.ros.scan_messages import mounting_from_buffer

    buffer = TransformBuffer()
    assert mounting_from_buffer(buffer, "base_link", "laser") is None
    buffer.set("base_link", "laser", 5 * NS, Pose2D(0.2, 0.0, 0.5))  # on /tf: not taken
    assert mounting_from_buffer(buffer, "base_link", "laser") is None
    buffer.set("base_link", "laser", 0, Pose2D(0.2, 0.1, 0.5), static=True)
    found = mounting_from_buffer(buffer, "base_link", "laser")
    expected = Mounting.of(Pose2D(0.2, 0.1, 0.5))
    np.testing.assert_allclose(found.linear, expected.linear, atol=1e-12)
    np.testing.assert_allclose(found.offset, expected.offset, atol=1e-12)
