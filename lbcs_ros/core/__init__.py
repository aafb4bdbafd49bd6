# SPDX-License-Identifier: Apache-2.0
"""The ROS-free core: the paper's potentials, switching rules, vehicles, laws and integrators.

Nothing under this package imports rclpy; it needs numpy, numba and PyYAML only.
"""

from lbcs_ros.core.errors import ScenarioError, UnreachableError
from lbcs_ros.core.integration import MODES, simulate
from lbcs_ros.core.potentials import NO_LANDMARK, LyapunovField, Subsystem
from lbcs_ros.core.record import Run, format_switching_record
from lbcs_ros.core.system import System

__all__ = [
    "MODES", "NO_LANDMARK", "LyapunovField", "Run", "ScenarioError", "Subsystem",
    "System", "UnreachableError", "format_switching_record", "simulate",
]
