# SPDX-License-Identifier: Apache-2.0
"""The shipped RViz config and Foxglove layout parse, and name only topics and types that the
nodes create (lbcs_ros.runtime.topics, checked against the running nodes in test_ros2_cli) and
that a shipped bag holds with that type and durability.

Topics that no node publishes (goal_pose comes from the user) are in a bag only when one was
sent: for them the table is required, not the bag. The plan topics come from the planned
sample bag. `scan` and `map` exist only for a scenario with a lidar or a map, which no sample
bag has (a map bag would hold the map file's path): their type and durability are checked
against the table here, and against a recording in test/ros/test_sim_scan_map.py.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
import yaml

from lbcs_ros.bag import BagReader
from lbcs_ros.runtime.topics import BY_NAME

ROOT = Path(__file__).resolve().parents[2]
RVIZ = ROOT / "rviz" / "lbcs_ros.rviz"
FOXGLOVE = ROOT / "foxglove" / "lbcs_ros.foxglove.json"
BAGS = (ROOT / "bags" / "example_9_4", ROOT / "bags" / "planned_9_4")
# RViz display and tool classes -> the message type each subscribes to or publishes.
RVIZ_TYPES = {
    "rviz_default_plugins/LaserScan": "sensor_msgs/msg/LaserScan",
    "rviz_default_plugins/Map": "nav_msgs/msg/OccupancyGrid",
    "rviz_default_plugins/MarkerArray": "visualization_msgs/msg/MarkerArray",
    "rviz_default_plugins/Odometry": "nav_msgs/msg/Odometry",
    "rviz_default_plugins/Path": "nav_msgs/msg/Path",
    "rviz_default_plugins/PointStamped": "geometry_msgs/msg/PointStamped",
    "rviz_default_plugins/SetGoal": "geometry_msgs/msg/PoseStamped",
}
NO_TOPIC = {"rviz_default_plugins/Grid", "rviz_default_plugins/TF",
            "rviz_default_plugins/Interact", "rviz_default_plugins/MoveCamera",
            "rviz_default_plugins/Select", "rviz_default_plugins/FocusCamera",
            "rviz_default_plugins/Measure"}


def rviz_topics(config: dict[str, Any]) -> list[tuple[str, str, str]]:
    """(topic, type, durability) of every display and tool of an RViz config."""
    manager = config["Visualization Manager"]
    out = []
    for item in [*manager["Displays"], *manager["Tools"]]:
        cls = item["Class"]
        if cls in NO_TOPIC:
            assert "Topic" not in item, item
            continue
        assert cls in RVIZ_TYPES, f"{cls}: no type known for this RViz class"
        topic = item["Topic"]
        out.append((topic["Value"], RVIZ_TYPES[cls], topic["Durability Policy"]))
    return out


def foxglove_topics(layout: dict[str, Any]) -> list[tuple[str, str | None]]:
    """(topic, type or None) of every panel of a Foxglove layout."""
    out: list[tuple[str, str | None]] = []
    for panel_id, config in layout["configById"].items():
        kind = panel_id.split("!")[0]
        if kind == "3D":
            out += [(topic, None) for topic in config["topics"]]
            out.append((config["publish"]["poseTopic"], "geometry_msgs/msg/PoseStamped"))
        elif kind == "Plot":
            for path in config["paths"]:
                topic, _, field = path["value"].partition(".")
                assert field == "data", path
                out.append((topic, None))
        elif kind == "Publish":
            out.append((config["topicName"], config["datatype"]))
        else:
            pytest.fail(f"{FOXGLOVE.name}: panel {panel_id} not checked by this test")
    return out


@pytest.fixture(scope="module")
def bag_topics() -> dict[str, Any]:
    topics: dict[str, Any] = {}
    for bag in BAGS:
        topics.update(BagReader(bag).open().topics)
    return topics


def check_topic(topic: str, msgtype: str | None, bag_topics: dict[str, Any],
                where: str) -> None:
    assert topic in BY_NAME, f"{where}: {topic} is no topic of the nodes"
    known = BY_NAME[topic]
    assert msgtype in (None, known.msgtype), f"{where}: {topic} is {known.msgtype}"
    if not known.publishers or known.only_with:
        return
    assert topic in bag_topics, f"{where}: {topic} is in none of {[b.name for b in BAGS]}"
    assert bag_topics[topic].msgtype == known.msgtype
    durabilities = {q["durability"] for q in bag_topics[topic].offered_qos_profiles}
    assert durabilities == {"transient_local" if known.latched else "volatile"}, topic


def test_rviz_config_names_existing_topics(bag_topics: dict[str, Any]) -> None:
    config = yaml.safe_load(RVIZ.read_text())
    assert config["Visualization Manager"]["Global Options"]["Fixed Frame"] == "odom"
    named = rviz_topics(config)
    assert {t for t, _, _ in named} >= {"/lbcs/world_markers", "/lbcs/detection_markers",
                                        "/odom", "/lbcs/plan", "/goal_pose", "/map", "/scan"}
    for topic, msgtype, durability in named:
        check_topic(topic, msgtype, bag_topics, RVIZ.name)
        want = "Transient Local" if BY_NAME[topic].latched else "Volatile"
        assert durability == want, f"{RVIZ.name}: {topic} needs {want} durability"


def test_foxglove_layout_names_existing_topics(bag_topics: dict[str, Any]) -> None:
    layout = json.loads(FOXGLOVE.read_text())
    kinds = {panel.split("!")[0] for panel in layout["configById"]}
    assert kinds == {"3D", "Plot", "Publish"}
    named = foxglove_topics(layout)
    assert {"/lbcs/lyapunov", "/lbcs/subsystem", "/goal_pose", "/map", "/scan"} <= {
        t for t, _ in named}
    for topic, msgtype in named:
        check_topic(topic, msgtype, bag_topics, FOXGLOVE.name)
    # Every panel in the layout tree is configured, and every configured one is shown.
    def leaves(node: Any) -> list[str]:
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(
            node["second"])
    assert sorted(leaves(layout["layout"])) == sorted(layout["configById"])
