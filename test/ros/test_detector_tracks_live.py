# SPDX-License-Identifier: Apache-2.0
"""Issue 20 on a running detector: scans of a disk moving at 0.5 m/s past a still robot
(odometry and scans from this test, all beams at the scan's stamp) give tracks on
lbcs/tracks (reliable, keep last 1; `ros.track_messages`) with the disk's velocity, in the
odom frame. No timing is asserted: the test spins until such a cloud arrives."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import RosHarness
from goal_world import write_world

pytest.importorskip("rclpy")

from nav_msgs.msg import Odometry
from sensor_msgs.msg import LaserScan as LaserScanMsg
from sensor_msgs.msg import PointCloud2

from lbcs_ros.perception.transforms import Pose2D
from lbcs_ros.ros.poses import ns_to_stamp
from lbcs_ros.ros.qos import STREAM_QOS
from lbcs_ros.ros.scan_messages import scan_message
from lbcs_ros.ros.track_messages import TRACKS_QOS, read_tracks
from lbcs_ros.scenario.lidar import LidarSettings

PERIOD_NS = 100_000_000
SPEED = 0.5  # m/s along +x, off the plan's way (the plan runs along y = 0)


def test_scans_of_a_moving_disk_give_its_track_on_lbcs_tracks(ros: RosHarness,
                                                               tmp_path) -> None:
    world = write_world(tmp_path)
    odom = ros.node.create_publisher(Odometry, "odom", STREAM_QOS)
    scans = ros.node.create_publisher(LaserScanMsg, "scan", STREAM_QOS)
    got: list[tuple[int, str, np.ndarray]] = []
    ros.node.create_subscription(PointCloud2, "lbcs/tracks",
                                 lambda m: got.append(read_tracks(m)), TRACKS_QOS)
    ros.start("landmark_detector", {"scenario": str(world)})
    lidar = LidarSettings(range_max=12.0).sensor()
    step = [0]

    def tick() -> None:
        step[0] += 1
        stamp = ns_to_stamp(step[0] * PERIOD_NS)
        msg = Odometry()
        msg.header.frame_id, msg.child_frame_id = "odom", "base_link"
        msg.header.stamp = stamp
        msg.pose.pose.orientation.w = 1.0
        odom.publish(msg)
        disk = np.array([[-2.0 + SPEED * step[0] * PERIOD_NS * 1e-9, -4.0, 0.4]])
        ranges = lidar.scan(Pose2D(0.0, 0.0, 0.0), disk, None, None)
        scans.publish(scan_message(lidar, ranges, stamp, "base_link", 0.1))

    def moving_track() -> bool:
        return any(len(d) == 1 and d[0, 3] == pytest.approx(SPEED, abs=0.15)
                   and abs(d[0, 4]) < 0.15 for _, _, d in got)

    ros.spin_until(moving_track, timeout=60, what="a track at the disk's velocity",
                   resend=tick, every=0.1)
    stamp_ns, frame, disks = next((s, f, d) for s, f, d in reversed(got) if len(d) == 1)
    assert frame == "odom" and stamp_ns % PERIOD_NS == 0  # the scan's time, no skew
    x, y, r = disks[0, 0], disks[0, 1], disks[0, 2]
    # the centre fitted to the side seen, filtered: within a few tenths of the truth
    assert x == pytest.approx(-2.0 + SPEED * stamp_ns * 1e-9, abs=0.4)
    assert y == pytest.approx(-4.0, abs=0.3) and r >= 0.3
