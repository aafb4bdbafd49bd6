# SPDX-License-Identifier: Apache-2.0
"""The node executables are wiring: at most 200 lines each (ros2/examples size), their logic
in ROS-free modules (`lbcs_ros.runtime`, and `lbcs_ros.bag` for the bag nodes) and their
shared rclpy plumbing in `lbcs_ros.ros`."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros_free

PACKAGE = Path(__file__).resolve().parents[2] / "lbcs_ros"
MAX_LINES = 200


NODES = sorted(p.stem for p in (PACKAGE / "ros" / "nodes").glob("*.py") if p.stem != "__init__")


def test_every_executable_is_a_node_file() -> None:
    assert NODES == ["controller", "landmark_detector", "player", "recorder", "simulator"]


@pytest.mark.parametrize("node", NODES)
def test_a_node_file_is_at_most_200_lines(node: str) -> None:
    path = PACKAGE / "ros" / "nodes" / f"{node}.py"
    lines = len(path.read_text(encoding="utf-8").splitlines())
    assert lines <= MAX_LINES, f"{path.name}: {lines} lines, at most {MAX_LINES} (wiring only)"


@pytest.mark.parametrize("module", ["recording", "playback"])
def test_the_bag_nodes_logic_imports_no_ros(module: str) -> None:
    path = PACKAGE / "bag" / f"{module}.py"
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            names.add(node.module.split(".")[0])
    ros = sorted(n for n in names if n in ("rclpy", "rosidl_runtime_py") or n.endswith("_msgs"))
    assert not ros, f"bag/{module}.py imports {', '.join(ros)}"
