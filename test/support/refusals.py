# SPDX-License-Identifier: Apache-2.0
"""A node's start-up refusal as it prints it (`lbcs_ros.ros.runner.refuse`): one FATAL line of
the node's rclpy logger, `[FATAL] [time] [name]: text`, the control and the bag nodes alike."""

from __future__ import annotations

import re

REFUSAL = re.compile(r"\[FATAL\] \[\d+\.\d+\] \[(\w+)\]: (.+)")


def refusal(line: str, node: str) -> str:
    """The text of `node`'s refusal `line` (an assertion error if it is not one)."""
    found = REFUSAL.fullmatch(line.strip())
    assert found is not None and found.group(1) == node, line
    return found.group(2)
