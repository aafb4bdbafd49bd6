# SPDX-License-Identifier: Apache-2.0
"""Node processes with tf2_msgs (it has no wheel: scripts/ros2_tools.sh builds it into the
venv): the harness's DDS domain with the ros2 tools' environment."""

from __future__ import annotations

from typing import Any

from lbcs_ros.ros import dds


def with_tf2_msgs(ros: Any, tools: dict[str, str]) -> Any:
    """`ros` (a RosHarness) whose node processes run in `tools`' environment, in its domain."""
    domain = {k: ros.env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE",
                                      "PYTHONUNBUFFERED", *dds.PROFILE_VARIABLES)
              if k in ros.env}
    ros.env = dict(tools, **domain)
    return ros
