# SPDX-License-Identifier: Apache-2.0
"""A node's verdict lines: info and warning from one helper, never one rclpy call site at two
severities (rclpy raises "Logger severity cannot be changed between calls")."""

from __future__ import annotations

import pytest
from conftest import RosHarness

from lbcs_ros.ros.runner import say

pytest.importorskip("rclpy")


def test_a_verdict_is_said_at_either_severity_in_any_order(ros: RosHarness) -> None:
    for accepted in (True, False, True, False):
        say(ros.node, accepted, f"accepted {accepted}")


def test_one_call_site_at_two_severities_is_what_rclpy_refuses(ros: RosHarness) -> None:
    """The pattern `say` replaces: this is why a verdict needs two call sites."""
    log = ros.node.get_logger()
    with pytest.raises(ValueError, match="severity cannot be changed"):
        for accepted in (True, False):
            (log.info if accepted else log.warning)("one site")
