# SPDX-License-Identifier: Apache-2.0
"""Scenarios: the world, the robot, the gains and the run, read from a file and validated.

ROS-free, like the core beneath it.
"""

from lbcs_ros.scenario.model import Scenario, load_scenario, parse_scenario, plan_scenario

__all__ = ["Scenario", "load_scenario", "parse_scenario", "plan_scenario"]
