# SPDX-License-Identifier: Apache-2.0
"""Bad bags that need ROS: the recorder node on a full disk, a run topic of another type
(written with rclpy's serializer), `check-controller --set` read with the files' bounds."""

from __future__ import annotations

import sys

from bag_helpers import DISK_FULL, lbcs, on_full_disk, one_line
from conftest import ROOT
from refusals import refusal

from lbcs_ros.bag import BagWriter

SHIPPED = ROOT / "bags" / "example_9_2"  # the shortest of the lockstep sample bags


def test_recorder_started_on_a_full_disk_says_so_in_one_line_and_leaves_nothing(
        tmp_path, ros_env):
    disk = tmp_path / "disk"
    node = [sys.executable, "-m", "lbcs_ros.ros.nodes.recorder", "--ros-args", "-p",
            f"output:={disk / 'rec'}"]
    how, (done,) = on_full_disk(disk, [node])
    assert done["returncode"] == 2, (how, done)
    line = one_line(done["stderr"], "[FATAL] ")
    assert refusal(line, "recorder").startswith(f"{disk / 'rec'}: cannot write: "), line
    assert any(reason in line for reason in DISK_FULL), line
    assert done["files"] == []


def test_a_run_topic_of_another_type_is_one_line(tmp_path, capsys):
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    bag = tmp_path / "odd"
    with BagWriter(bag) as writer:
        writer.add_topic("/odom", "std_msgs/msg/String")
        writer.write("/odom", serialize_message(String(data="not odometry")), 1)
    code, out, err = lbcs(capsys, "bag", "export", str(bag), "-o", str(tmp_path / "r.csv"))
    assert code == 2 and out == ""
    assert "/odom: std_msgs/msg/String is not what a run records here" in one_line(
        err, "lbcs bag: ")


def test_a_set_value_is_read_with_the_files_bounds(capsys):
    """`bag check-controller --set` parses its value as YAML with the bounds of every file
    (`lbcs_ros.io.files`): an alias bomb or a 70-bit integer is one line naming the key."""
    nested = "&x0 [1, 2, 3, 4, 5, 6, 7, 8, 9]"
    for i in range(1, 9):
        nested = f"&x{i} [" + ", ".join([nested] + [f"*x{i - 1}"] * 8) + "]"
    for value, reason in ((nested, "alias bomb"), ("0x" + "f" * 18, "bits")):
        code, _, err = lbcs(capsys, "bag", "check-controller", str(SHIPPED),
                            "--set", f"gains.mu={value}")
        assert code != 0
        assert reason in one_line(err, "lbcs bag: --set gains.mu: "), err
