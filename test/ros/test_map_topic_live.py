# SPDX-License-Identifier: Apache-2.0
"""Issue 19, item 3 on a running detector: an OccupancyGrid on `map` (reliable, transient
local, published by this test before or after the detector starts) is covered by disks that
go with the replanned plan on lbcs/obstacles, to the bit; a new map replaces the old. The
grid is in the odom frame here, so no /tf is needed (map -> odom: test_map_goals_live)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import RosHarness
from goal_world import write_world

from lbcs_ros.maps.cover import cover_disks
from lbcs_ros.maps.grid import grid_from_message

pytest.importorskip("rclpy")

from geometry_msgs.msg import PoseArray
from nav_msgs.msg import OccupancyGrid, Odometry

from lbcs_ros.ros.plan_messages import PLAN_QOS
from lbcs_ros.ros.poses import ns_to_stamp
from lbcs_ros.ros.qos import LATCHED_QOS, STREAM_QOS
from lbcs_ros.runtime.goals import obstacles_inputs


def wall_grid(column: int) -> OccupancyGrid:
    """A 40 x 40 grid of 0.1 m from (-2, -6) in odom with a wall of cells at `column`."""
    msg = OccupancyGrid()
    msg.header.frame_id = "odom"
    msg.info.resolution = 0.1
    msg.info.width = msg.info.height = 40
    msg.info.origin.position.x, msg.info.origin.position.y = -2.0, -6.0
    msg.info.origin.orientation.w = 1.0
    cells = np.zeros((40, 40), dtype=np.int8)
    cells[5:15, column] = 100
    msg.data = cells.reshape(-1).tolist()
    return msg


def expected_disks(msg: OccupancyGrid) -> np.ndarray:
    info = msg.info
    # info.resolution is a float32 on the wire: the detector's cells are that size
    origin = (info.origin.position.x, info.origin.position.y)
    grid = grid_from_message(float(np.float32(info.resolution)), origin, (0.0, 0.0, 0.0, 1.0),
                             info.width, info.height, msg.data)
    return cover_disks(grid).disks


def test_a_map_on_the_topic_joins_the_plans_obstacles_and_a_new_one_replaces_it(
        ros: RosHarness, tmp_path) -> None:
    world = write_world(tmp_path)
    maps = ros.node.create_publisher(OccupancyGrid, "map", LATCHED_QOS)
    odom = ros.node.create_publisher(Odometry, "odom", STREAM_QOS)
    got: list[tuple[int, np.ndarray]] = []
    ros.node.create_subscription(PoseArray, "lbcs/obstacles",
                                 lambda m: got.append(obstacles_inputs(m)), PLAN_QOS)
    first = wall_grid(10)
    maps.publish(first)  # before the detector: transient local, it still gets it
    detector = ros.start("landmark_detector", {"scenario": str(world)})
    step = [0]

    def tick() -> None:
        step[0] += 1
        msg = Odometry()
        msg.header.frame_id, msg.child_frame_id = "odom", "base_link"
        msg.header.stamp = ns_to_stamp(step[0] * 100_000_000)
        msg.pose.pose.orientation.w = 1.0
        odom.publish(msg)

    def with_disks(expected: np.ndarray) -> bool:
        return any(ident > 0 and disks.shape == expected.shape
                   and np.array_equal(disks, expected) for ident, disks in got)

    ros.spin_until(lambda: with_disks(expected_disks(first)), timeout=60,
                   what="a plan among the first map's disks", resend=tick, every=0.2)
    assert "map: 40 x 40 cells of 0.1 m, 10 blocked" in detector.text()
    second = wall_grid(25)
    maps.publish(second)
    ros.spin_until(lambda: with_disks(expected_disks(second)), timeout=60,
                   what="a plan among the second map's disks only", resend=tick, every=0.2)
    assert "planned again (a new map on map)" in detector.text()
