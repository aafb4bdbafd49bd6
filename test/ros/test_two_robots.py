# SPDX-License-Identifier: Apache-2.0
"""Two robots under /r1 and /r2 on one domain (issue 20, acceptance 3): each its own
simulator, detector and controller, each controller listing the other's odometry
(`other_robots`). Their straight paths cross head-on and at 90 degrees; in lockstep and in
real time x2 both arrive and are never closer than the sum of their protective radii,
measured from the recorded odometry of both.

One world frame: both simulators stamp odom in frame `odom` (child frames r1/base_link and
r2/base_link), each starting at its scenario's start; neither publishes /clock. Each case
runs about 48 simulated seconds: lockstep, two pipelines that step together; real time,
24 wall seconds at x2 (at x5 a loaded machine's scheduling delays are five times as long in
the robots' time: beside four suites and a busy loop the head-on pair once stalled face to
face). A case takes longer than most node tests (about 50 s on a loaded two-core machine,
most of it six node processes starting): two full pipelines are what the acceptance asks
for. Three of the four cases are Jazzy only (`one_distro`): the logic is ours, the same on
each distro, and the head-on lockstep case runs on both.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from conftest import SCENARIOS, RosHarness

pytest.importorskip("rclpy")

from nav_msgs.msg import Odometry

from lbcs_ros.ros.processes import pipeline_params
from lbcs_ros.ros.qos import STREAM_QOS
from lbcs_ros.scenario import load_scenario

ROBOTS = ("r1", "r2")
# The other robot's disk (0.5 m) and 0.1 m for what it may do that its odometry does not
# tell yet: in real time its newest odometry is up to a period (0.1 s at 1 m/s) older than
# our command, and it may change its velocity meanwhile (docs/ros.md, "Two robots").
OTHER_RADIUS = 0.6
TIME_SCALE = 2.0


class Track:
    """One robot's odometry as published: (stamp ns, publisher's wall time ns, x, y) each,
    the wall time from DDS (the sample's source timestamp)."""

    def __init__(self) -> None:
        self.rows: dict[int, tuple[int, float, float]] = {}  # by stamp: a resend replaces

    def on_odom(self, msg: Odometry, info: Any) -> None:
        p = msg.pose.pose.position
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        self.rows[stamp] = (int(info["source_timestamp"]), float(p.x), float(p.y))

    def array(self) -> np.ndarray:
        """(n, 4) [stamp s, wall s, x, y] in stamp order."""
        return np.array([[k * 1e-9, w * 1e-9, x, y]
                         for k, (w, x, y) in sorted(self.rows.items())])


def start_pair(ros: RosHarness, geometry: str, lockstep: bool) -> tuple[dict[str, Track], dict]:
    """The six nodes; returns each robot's odometry (`Track`) and its simulator."""
    from run_monitor import RunMonitor

    monitors, sims = {}, {}
    for robot in ROBOTS:
        other = ROBOTS[1 - ROBOTS.index(robot)]
        monitors[robot] = RunMonitor(context=ros.context, name=f"monitor_{robot}",
                                     namespace=f"/{robot}")
        ros.executor.add_node(monitors[robot])
        path = SCENARIOS / f"two_robots_{geometry}_{robot}.yaml"
        params = pipeline_params(path, lockstep, {
            "controller": {"other_robots": [f"/{other}/odom"],
                           "other_robot_radii": [OTHER_RADIUS]},
            # its detector and controller, the other's controller, this test's two
            "simulator": {"wait_for_subscribers": 5, "publish_clock": False,
                          "child_frame_id": f"{robot}/base_link",
                          **({} if lockstep else {"time_scale": TIME_SCALE})}})
        for node in ("landmark_detector", "controller"):
            ros.start(node, params[node], name=f"{robot}_{node}", remaps={"__ns": f"/{robot}"})
        sims[robot] = params["simulator"]
    ros.spin_until(lambda: all(m.connected() for m in monitors.values()),
                   what="both robots' detectors and controllers")
    started = {robot: ros.start("simulator", sims[robot], name=f"{robot}_simulator",
                                remaps={"__ns": f"/{robot}"}) for robot in ROBOTS}
    # Both simulators wait for one more odom subscriber: this test's, made once both are
    # up, so that they take step 0 together (in real time each clock starts at its own).
    ros.spin_until(lambda: all(ros.node.count_publishers(f"/{r}/odom") for r in ROBOTS),
                   what="both simulators' odom")
    tracks = {robot: Track() for robot in ROBOTS}
    for robot in ROBOTS:
        ros.node.create_subscription(Odometry, f"/{robot}/odom", tracks[robot].on_odom,
                                     STREAM_QOS)
    return tracks, started


def least_distance(tracks: dict[str, Track], lockstep: bool) -> float:
    """The least distance between the robots' centres over the run."""
    a, b = (tracks[r].array() for r in ROBOTS)
    if lockstep:  # one clock: step k of both is stamped k dt
        at = {round(row[0] / 1e-3): row[2:] for row in a}
        both = [(at[round(row[0] / 1e-3)], row[2:]) for row in b if round(row[0] / 1e-3) in at]
        assert len(both) > 100
        return min(math.hypot(p[0] - q[0], p[1] - q[1]) for p, q in both)
    # Real time: each simulator's clock starts at its own step 0, so the poses are paired by
    # the wall time they were published at; at every odom of either the other is
    # interpolated (standing at its first pose before its step 0 and at its last after its
    # simulator stopped: np.interp holds the ends).
    times = np.union1d(a[:, 1], b[:, 1])
    xa = np.column_stack([np.interp(times, a[:, 1], a[:, i]) for i in (2, 3)])
    xb = np.column_stack([np.interp(times, b[:, 1], b[:, i]) for i in (2, 3)])
    return float(np.min(np.hypot(*(xa - xb).T)))


ONE_DISTRO = pytest.mark.one_distro


@pytest.mark.parametrize(("geometry", "lockstep"), [
    ("head_on", True),
    pytest.param("head_on", False, marks=ONE_DISTRO),
    pytest.param("crossing", True, marks=ONE_DISTRO),
    pytest.param("crossing", False, marks=ONE_DISTRO),
], ids=["head_on-lockstep", "head_on-real_time_x2", "crossing-lockstep",
        "crossing-real_time_x2"])
def test_two_robots_cross_and_both_arrive_apart(ros: RosHarness, geometry: str,
                                                 lockstep: bool) -> None:
    tracks, sims = start_pair(ros, geometry, lockstep)
    for robot in ROBOTS:
        ros.spin_until(lambda r=robot: sims[r].popen.poll() is not None, timeout=150,
                       what=f"{robot}'s simulator")
    ros.spin_for(0.5)  # the last odometry in this process's readers
    for robot in ROBOTS:
        scenario = load_scenario(SCENARIOS / f"two_robots_{geometry}_{robot}.yaml")
        assert sims[robot].popen.returncode == 0, sims[robot].text()
        assert "reached the target" in sims[robot].text(), ros.logs()
        _, _, x, y = tracks[robot].array()[-1]
        assert scenario.build_system().in_target((x, y, 0.0)), (robot, x, y, ros.logs())
    radii = 2 * load_scenario(SCENARIOS / f"two_robots_{geometry}_r1.yaml").robot_radius
    least = least_distance(tracks, lockstep)
    print(f"least distance {least:.4f} m (sum of radii {radii:g} m)")
    assert least > radii, (least, ros.logs())
