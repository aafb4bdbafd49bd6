# SPDX-License-Identifier: Apache-2.0
"""Complete message definitions in the rosbag2 ``ros2msg`` layout."""

from __future__ import annotations

import re

import pytest
from bag_helpers import assert_same, sample_messages
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import serialize_message

from lbcs_ros.bag import BagError, get_definition, message_definition, type_hash
from lbcs_ros.bag.msgdefs import DELIMITER, interface_file

ODOMETRY_DEPS = {
    "std_msgs/Header",
    "builtin_interfaces/Time",
    "geometry_msgs/PoseWithCovariance",
    "geometry_msgs/Pose",
    "geometry_msgs/Point",
    "geometry_msgs/Quaternion",
    "geometry_msgs/TwistWithCovariance",
    "geometry_msgs/Twist",
    "geometry_msgs/Vector3",
}


def _sections(text: str) -> list[tuple[str, str]]:
    parts = text.split("\n" + DELIMITER)
    out = [("", parts[0])]
    for part in parts[1:]:
        header, _, body = part.partition("\n")
        out.append((header, body))
    return out


def test_odometry_definition_has_root_then_every_dependency_once():
    text = message_definition("nav_msgs/msg/Odometry")
    sections = _sections(text)
    root = interface_file("nav_msgs/msg/Odometry", ".msg")
    assert root is not None
    assert sections[0][1] == root.read_text()  # root verbatim, no header
    headers = [h for h, _ in sections[1:]]
    assert all(h.startswith("MSG: ") for h in headers)
    names = [h[len("MSG: ") :] for h in headers]
    assert sorted(names) == sorted(ODOMETRY_DEPS)
    for name, body in sections[1:]:
        pkg, typ = name[len("MSG: ") :].split("/")
        dep = interface_file(f"{pkg}/msg/{typ}", ".msg")
        assert dep is not None and body == dep.read_text()
    # rosbag2 puts each delimiter on its own line of exactly 80 '='.
    assert re.findall(r"^=+$", text, flags=re.M) == ["=" * 80] * len(ODOMETRY_DEPS)


def test_dependencies_are_depth_first_in_sorted_order():
    names = [h for h, _ in _sections(message_definition("nav_msgs/msg/Odometry"))[1:]]
    # Odometry's own deps sorted: geometry_msgs/PoseWithCovariance < .../TwistWithCovariance
    # < std_msgs/Header; each one's deps follow it before the next.
    assert names == [
        "MSG: geometry_msgs/PoseWithCovariance",
        "MSG: geometry_msgs/Pose",
        "MSG: geometry_msgs/Point",
        "MSG: geometry_msgs/Quaternion",
        "MSG: geometry_msgs/TwistWithCovariance",
        "MSG: geometry_msgs/Twist",
        "MSG: geometry_msgs/Vector3",
        "MSG: std_msgs/Header",
        "MSG: builtin_interfaces/Time",
    ]


@pytest.mark.parametrize("index", range(8))
def test_mcap_ros2_decodes_cdr_with_our_definition(index):
    _topic, msgtype, msg = sample_messages()[index]
    definition = get_definition(msgtype)
    assert definition.encoding == "ros2msg"
    schema = Schema(id=1, name=msgtype, encoding="ros2msg", data=definition.text.encode())
    decoder = DecoderFactory().decoder_for("cdr", schema)
    assert decoder is not None
    assert_same(msg, decoder(serialize_message(msg)))


def test_short_type_name_and_cache():
    assert message_definition("std_msgs/String") == message_definition("std_msgs/msg/String")
    assert get_definition("nav_msgs/msg/Odometry") is get_definition("nav_msgs/msg/Odometry")


def test_type_hash_is_the_installed_rihs01():
    digest = type_hash("nav_msgs/msg/Odometry")
    assert re.fullmatch(r"RIHS01_[0-9a-f]{64}", digest)
    assert type_hash("std_msgs/msg/String") != digest


@pytest.mark.parametrize(
    ("msgtype", "fragment"),
    [("nav_msgs/msg/NoSuchType", "no .msg or .idl file"), ("not a type", "not a ROS type name")],
)
def test_unknown_type_is_a_one_line_bag_error(msgtype, fragment):
    with pytest.raises(BagError) as err:
        get_definition(msgtype)
    assert fragment in str(err.value)
    assert "\n" not in str(err.value)
    assert str(err.value).startswith(msgtype)
