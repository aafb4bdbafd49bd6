# SPDX-License-Identifier: Apache-2.0
"""Issue 20 on a running detector: scans of a disk moving at 0.5 m/s past a still robot
(odometry and scans from this test, all beams at the scan's stamp) give tracks on
lbcs/tracks (reliable, keep last 1; `ros.track_messages`) with the disk's velocity, in the
odom frame. No timing is asserted: each scan goes when the last one was answered, and the
test spins until such a cloud arrives."""

from __future__ import annotations

import time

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
    lidar = LidarSettings(range_max=12.0).sensor()
    # Lockstep: the next scan goes when the detector has answered this one, so the disk
    # never outruns a detector slowed by load (at 10 Hz of wall time it once drove out to
    # the edge of the laser's range, seen in a few beams and fitted small). Until the first
    # answer the links may still be matching: a new scan every 0.2 s, the disk standing.
    run = {"step": 0, "moving_from": -1, "sent": 0.0}

    def disk_x(step: int) -> float:
        start = run["moving_from"]
        return -2.0 + SPEED * max(0, step - start) * PERIOD_NS * 1e-9 if start >= 0 else -2.0

    def send() -> None:
        run["step"] += 1
        run["sent"] = time.monotonic()
        stamp = ns_to_stamp(run["step"] * PERIOD_NS)
        msg = Odometry()
        msg.header.frame_id, msg.child_frame_id = "odom", "base_link"
        msg.header.stamp = stamp
        msg.pose.pose.orientation.w = 1.0
        odom.publish(msg)
        disk = np.array([[disk_x(run["step"]), -4.0, 0.4]])
        ranges = lidar.scan(Pose2D(0.0, 0.0, 0.0), disk, None, None)
        scans.publish(scan_message(lidar, ranges, stamp, "base_link", 0.1))

    def on_tracks(message: PointCloud2) -> None:
        got.append(read_tracks(message))
        if run["moving_from"] < 0:
            run["moving_from"] = run["step"]
        if got[-1][0] == run["step"] * PERIOD_NS:
            send()

    def stalled() -> None:
        # a scan the detector did not answer (none seen, but never wait on it)
        if time.monotonic() - run["sent"] > (0.2 if run["moving_from"] < 0 else 2.0):
            send()

    ros.node.create_subscription(PointCloud2, "lbcs/tracks", on_tracks, TRACKS_QOS)
    ros.start("landmark_detector", {"scenario": str(world)})

    def moving_track() -> bool:
        return any(len(d) == 1 and d[0, 3] == pytest.approx(SPEED, abs=0.15)
                   and abs(d[0, 4]) < 0.15 for _, _, d in got)

    ros.spin_until(moving_track, timeout=60, what="a track at the disk's velocity",
                   resend=stalled, every=0.05)
    stamp_ns, frame, disks = next((s, f, d) for s, f, d in reversed(got) if len(d) == 1)
    assert frame == "odom" and stamp_ns % PERIOD_NS == 0  # the scan's time, no skew
    x, y, r = disks[0, 0], disks[0, 1], disks[0, 2]
    # the centre fitted to the side seen, filtered: within a few tenths of the truth
    assert x == pytest.approx(disk_x(stamp_ns // PERIOD_NS), abs=0.4)
    assert y == pytest.approx(-4.0, abs=0.3) and r >= 0.3
