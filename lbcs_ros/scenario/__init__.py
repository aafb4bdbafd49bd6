# SPDX-License-Identifier: Apache-2.0
"""Scenarios: the world, the robot, the gains and the run, read from a file and validated.

ROS-free, like the core beneath it. `schema` is the file's contract, `model` the validated
data, `parse` the validator, `random_worlds` the seeded draws, `build` the closed loop and
its run, `serialise` the way back to plain data. Planning a scenario's landmarks
(`plan_scenario`) belongs to `lbcs_ros.planning.landmarks`, the layer below.
"""

from lbcs_ros.planning.landmarks import plan_scenario
from lbcs_ros.scenario.model import Scenario
from lbcs_ros.scenario.parse import load_scenario, parse_scenario

__all__ = ["Scenario", "load_scenario", "parse_scenario", "plan_scenario"]
