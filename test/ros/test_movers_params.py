# SPDX-License-Identifier: Apache-2.0
"""The controller's moving-obstacle parameters over real DDS: other_robots,
other_robot_radii and movers_timeout refused in one line when they cannot hold, settable at
run time (ranges in the descriptor), and a malformed lbcs/tracks cloud one warning line."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import SCENARIOS, RosHarness
from refusals import refusal
from test_node_safety import describe, get_param, one_line_failure, set_param, wait_line

pytest.importorskip("rclpy")

from lbcs_ros.ros.track_messages import TRACKS_QOS, tracks_message

SCENARIO = SCENARIOS / "two_robots_head_on_r1.yaml"


@pytest.mark.parametrize(("params", "text"), [
    ({"other_robots": ["/r2/odom", "/r3/odom"], "other_robot_radii": [0.5, 0.5, 0.5]},
     "parameter other_robot_radii: 3 radii for 2 other_robots (give one per topic, one for "
     "all, or none for our robot_radius)"),
    ({"other_robots": ["/r2/odom here"]}, "parameter other_robots: '/r2/odom here' is no "
     "topic name"),
    ({"other_robots": ["odom"]}, "parameter other_robots: 'odom' is this controller's own "
     "odom"),
    ({"other_robot_radii": [-1.0]}, "parameter other_robot_radii: must be > 0 and <= 100, got -1"),
    ({"movers_timeout": 0.0}, "parameter movers_timeout: must be > 0 and <= 3600, got 0"),
], ids=["lengths", "topic", "own", "radius", "timeout"])
def test_movers_parameters_are_refused_in_one_line(ros: RosHarness, params: dict,
                                                   text: str) -> None:
    line = refusal(one_line_failure(ros.start("controller", {"scenario": str(SCENARIO),
                                                             **params})), "controller")
    assert line.startswith(text), line


def test_movers_parameters_are_set_at_run_time_and_refused_in_one_line(
        ros: RosHarness) -> None:
    ctl = ros.start("controller", {"scenario": str(SCENARIO), "other_robots": ["/r2/odom"]})
    wait_line(ros, ctl, "point_mass laws")
    assert get_param(ros, "controller", "other_robots") == ["/r2/odom"]
    assert list(get_param(ros, "controller", "other_robot_radii")) == []
    described = describe(ros, "controller", ["other_robot_radii", "movers_timeout"])
    for d in described.values():
        assert d.floating_point_range and d.floating_point_range[0].to_value <= 3600.0
    assert set_param(ros, "controller", "other_robots", ["/r2/odom", "/r3/odom"]).successful
    ros.spin_until(lambda: ros.node.count_subscribers("/r3/odom") == 1,
                   what="the controller's /r3/odom subscription")
    bad = set_param(ros, "controller", "other_robot_radii", [0.4, 0.5, 0.6])
    assert not bad.successful and bad.reason.startswith("other_robot_radii: 3 radii for 2")
    assert set_param(ros, "controller", "other_robot_radii", [0.4, 0.6]).successful
    bad = set_param(ros, "controller", "other_robots", ["/r2/odom", "bad name!"])
    assert not bad.successful and "is no topic name" in bad.reason
    assert set_param(ros, "controller", "movers_timeout", 2.5).successful
    assert get_param(ros, "controller", "movers_timeout") == 2.5


def test_a_malformed_tracks_cloud_is_one_warning_line(ros: RosHarness) -> None:
    ctl = ros.start("controller", {"scenario": str(SCENARIO)})
    pub = ros.node.create_publisher(type(tracks_message(0, "odom", np.zeros((0, 5)))),
                                    "lbcs/tracks", TRACKS_QOS)
    ros.spin_until(lambda: pub.get_subscription_count() > 0, what="the controller's tracks")
    msg = tracks_message(0, "odom", np.array([[1.0, 2.0, -0.5, 0.0, 0.0]]))

    def said() -> bool:
        return "lbcs/tracks: radius of point 0 must be >= 0" in ctl.text()

    ros.spin_until(said, what="the warning", resend=lambda: pub.publish(msg))
    line = next(li for li in ctl.text().splitlines() if "lbcs/tracks:" in li)
    assert "[WARN]" in line and line.endswith("got -0.5; dropped")
