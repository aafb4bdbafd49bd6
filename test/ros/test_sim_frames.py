# SPDX-License-Identifier: Apache-2.0
"""The simulator's frames: a drifting map -> odom on /tf with each odometry stamp, the laser's
base_link -> laser alone on /tf_static; a fixed map -> odom with the laser in one latched
message. Real time, standing at the start (no controller): what is published, not a run."""

from __future__ import annotations

import math

import pytest
from conftest import SCENARIOS, RosHarness

from lbcs_ros.core.frames import quaternion_to_yaw
from lbcs_ros.ros.tf import TF_QOS, TF_STATIC_QOS, tf_message_class
from lbcs_ros.runtime.stamps import stamp_ns

pytest.importorskip("rclpy")

WORLD = SCENARIOS / "example_9_4.yaml"
BASE = {"scenario": str(WORLD), "wait_for_subscribers": 0, "publish_scan": True,
        "lidar.mounting": [0.2, 0.0, 0.5], "time_scale": 5.0}


def listen(ros: RosHarness) -> tuple[list, list]:
    tf_message, why = tf_message_class()
    if tf_message is None:
        pytest.skip(why)
    dynamic: list = []
    static: list = []
    ros.node.create_subscription(tf_message, "/tf", dynamic.append, TF_QOS)
    ros.node.create_subscription(tf_message, "/tf_static", static.append, TF_STATIC_QOS)
    return dynamic, static


def edges(msg) -> dict[tuple[str, str], object]:
    return {(t.header.frame_id, t.child_frame_id): t for t in msg.transforms}


def test_a_drifting_map_odom_goes_on_tf_with_the_odometry_stamp(ros: RosHarness) -> None:
    dynamic, static = listen(ros)
    sim = ros.start("simulator", {**BASE, "map_odom": [1.0, -2.0, 0.3],
                                  "map_odom_drift": [0.1, 0.0, 0.01]})
    ros.spin_until(lambda: len(dynamic) >= 3 and static, timeout=60, what="/tf and /tf_static")
    assert sim.popen.poll() is None, sim.text()
    (latched,) = static
    assert set(edges(latched)) == {("base_link", "laser")}  # map -> odom moves: not static
    laser = edges(latched)["base_link", "laser"]
    assert laser.transform.translation.x == pytest.approx(0.2)
    r = laser.transform.rotation
    assert quaternion_to_yaw(r.x, r.y, r.z, r.w) == pytest.approx(0.5)
    for msg in dynamic:
        both = edges(msg)
        assert set(both) == {("odom", "base_link"), ("map", "odom")}
        body, drift = both["odom", "base_link"], both["map", "odom"]
        assert stamp_ns(drift.header.stamp) == stamp_ns(body.header.stamp)
        t = stamp_ns(drift.header.stamp) * 1e-9
        q = drift.transform.rotation
        assert drift.transform.translation.x == pytest.approx(1.0 + 0.1 * t)
        assert drift.transform.translation.y == pytest.approx(-2.0)
        assert quaternion_to_yaw(q.x, q.y, q.z, q.w) == pytest.approx(0.3 + 0.01 * t)
    assert any(stamp_ns(m.transforms[0].header.stamp) > 0 for m in dynamic)  # time went on


def test_a_fixed_map_odom_shares_the_latched_message_with_the_laser(ros: RosHarness) -> None:
    dynamic, static = listen(ros)
    ros.start("simulator", {**BASE, "map_odom": [0.0, 0.0, math.pi / 2]})
    ros.spin_until(lambda: static and dynamic, timeout=60, what="/tf_static and /tf")
    (latched,) = static
    both = edges(latched)
    assert set(both) == {("map", "odom"), ("base_link", "laser")}
    q = both["map", "odom"].transform.rotation
    assert quaternion_to_yaw(q.x, q.y, q.z, q.w) == pytest.approx(math.pi / 2)
    assert all(set(edges(m)) == {("odom", "base_link")} for m in dynamic)


@pytest.mark.parametrize(("params", "message"), [
    ({"map_odom": [1.0, 2.0]}, "parameter map_odom: must be 3 numbers, got [1.0, 2.0]"),
    ({"map_odom_drift": [0.0, 0.0, 11.0]}, "parameter map_odom_drift"),
    ({"scan_qos": "fast"}, "parameter scan_qos: must be one of"),
])
def test_a_bad_frame_or_scan_parameter_is_one_line(ros: RosHarness, params: dict,
                                                   message: str) -> None:
    proc = ros.start("simulator", {"scenario": str(WORLD), **params})
    assert proc.popen.wait(timeout=30) == 2
    lines = [line for line in proc.text().splitlines() if line.strip()]
    assert len(lines) == 1 and message in lines[0], proc.text()
