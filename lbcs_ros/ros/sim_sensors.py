# SPDX-License-Identifier: Apache-2.0
"""The simulator's laser, map and frames on the rclpy side: their parameters, `scan`
(sensor_msgs/LaserScan) and `map` (nav_msgs/OccupancyGrid, latched as map_server's).

The logic is `lbcs_ros.runtime.sim_world` (which frame moves, when each beam is taken); this
module reads the parameters into it and turns its scans into messages (docs/scans.md, "What
the nodes do").
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from nav_msgs.msg import OccupancyGrid
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import LaserScan

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.perception.lidar import Grid, Lidar
from lbcs_ros.perception.transforms import Pose2D
from lbcs_ros.ros.params import NodeParameters, StartupError
from lbcs_ros.ros.poses import seconds_to_stamp
from lbcs_ros.ros.qos import LATCHED_QOS, ODOM_QOS
from lbcs_ros.ros.scan_messages import occupancy_grid_message, scan_message
from lbcs_ros.runtime.sim_world import (
    LaserSettings,
    MapOdom,
    SimulatedLaser,
    SimulatedScan,
    SimWorld,
    hidden_field,
    own_obstacles,
)
from lbcs_ros.scenario import Scenario

# The laser's parameters: name, default, description, lo, hi (a number's finite range).
LIDAR_KEYS = ("beams", "field_of_view", "range_min", "range_max", "rate", "noise_std",
              "mounting", "seed")
_DEFAULTS = Lidar()
LIDAR_PARAMS: tuple[tuple[str, Any, str, float, float], ...] = (
    ("beams", _DEFAULTS.beams, "beams per scan", 1, 100_000),
    ("field_of_view", _DEFAULTS.field_of_view, "rad, centred on the laser's x axis",
     1e-6, 2.0 * math.pi),
    ("range_min", _DEFAULTS.range_min, "m: nearer returns read -inf (REP 117)", 0.0, 1000.0),
    ("range_max", _DEFAULTS.range_max, "m: farther returns read +inf", 1e-6, 1000.0),
    ("rate", 10.0, "scans per second of simulated time (Hz)", 1e-3, 1000.0),
    ("noise_std", 0.0, "m, Gaussian noise on returns", 0.0, 10.0),
    ("mounting", [0.0, 0.0, 0.0], "x, y (m), yaw (rad) of the laser on base_link",
     -100.0, 100.0),
    ("seed", 0, "seed of the range noise", 0, 2**31 - 1),
)


def scenario_lidar(scenario: Scenario) -> dict[str, Any] | None:
    """The scenario's `lidar` section as parameter values, or None without one."""
    section = getattr(scenario, "lidar", None)
    if section is None:
        return None
    return {key: getattr(section, key) for key in LIDAR_KEYS if hasattr(section, key)}


def laser_settings(values: dict[str, Any]) -> LaserSettings:
    """LaserSettings from the `lidar.*` values; a bad one raises ScenarioError naming it."""
    mounting = [float(v) for v in values["mounting"]]
    if len(mounting) != 3:
        raise ScenarioError("lidar.mounting", f"must be [x, y, yaw], got {mounting}")
    lidar = Lidar(int(values["beams"]), float(values["field_of_view"]),
                  float(values["range_min"]), float(values["range_max"]),
                  float(values["noise_std"]), Pose2D(*mounting))
    return LaserSettings(lidar, float(values["rate"]), int(values["seed"]))


class SimSensors:
    """The laser (`scan`), the map (`map`) and map -> odom of one simulator node."""

    def __init__(self, node: Node, params: NodeParameters, scenario: Scenario) -> None:
        self.node = node
        self.params = params
        section = scenario_lidar(scenario)
        self.on = bool(params.declare(
            "publish_scan", section is not None, "simulate the laser and publish scan "
            "(default: whether the scenario has a lidar section)"))
        self.frame = params.declare("laser_frame", "laser", "the scan's frame (/tf_static "
                                    "base_link -> it from lidar.mounting)")
        qos = params.declare("scan_qos", "sensor_data", "QoS of scan: sensor_data (REP "
                             "2003, best effort), best_effort or reliable",
                             choices=tuple(ODOM_QOS))
        values = dict(section or {})
        for key, default, text, lo, hi in LIDAR_PARAMS:
            values[key] = params.declare(f"lidar.{key}", values.get(key, default), text, lo=lo,
                                         hi=hi, on_change=self._set_lidar)
        odom = params.declare("map_odom", [0.0, 0.0, 0.0], "map -> odom at t = 0: x, y (m), "
                              "yaw (rad)", lo=-1e4, hi=1e4)
        drift = params.declare("map_odom_drift", [0.0, 0.0, 0.0], "map -> odom's motion: "
                               "vx, vy (m/s), wyaw (rad/s); not 0: on /tf at the odometry "
                               "rate", lo=-10.0, hi=10.0)
        for name, v in (("map_odom", odom), ("map_odom_drift", drift)):
            if len(v) != 3:
                raise StartupError(f"parameter {name}: must be 3 numbers, got {v}")
        self.map_odom = MapOdom(Pose2D(*odom), (drift[0], drift[1], drift[2]))
        try:
            self.settings = laser_settings(values)
        except ScenarioError as exc:
            raise StartupError(f"parameter {exc}") from None
        node.add_on_set_parameters_callback(self._validate)
        unknown = np.asarray(getattr(scenario, "unknown_obstacles", np.zeros((0, 3))),
                             dtype=float).reshape(-1, 3)
        self.unknown = unknown
        self.world = SimWorld(self.map_odom, hidden_field(unknown, scenario.robot_radius)
                              if len(unknown) else None)
        self.laser: SimulatedLaser | None = None
        self.grid = None if scenario.world_map is None else scenario.world_map.grid()
        if self.on:
            blocked = None if self.grid is None else Grid(
                self.grid.blocked(scenario.world_map.unknown_is_occupied),
                self.grid.resolution, self.grid.origin)
            self.laser = SimulatedLaser(self.settings, np.vstack(
                (own_obstacles(scenario), unknown)), blocked, self.map_odom)
            self.scan_pub = node.create_publisher(LaserScan, "scan", ODOM_QOS[qos])
        self.map_pub = None if self.grid is None else node.create_publisher(
            OccupancyGrid, "map", LATCHED_QOS)

    @property
    def mounting(self) -> tuple[str, Pose2D] | None:
        return (self.frame, self.settings.lidar.mounting) if self.on else None

    def publish_map(self, frame_id: str) -> None:
        """The map, once, latched (map_server publishes it so; stamp: sim time 0)."""
        if self.map_pub is not None and self.grid is not None:
            self.map_pub.publish(occupancy_grid_message(self.grid, frame_id,
                                                        seconds_to_stamp(0.0)))

    def publish_scans(self, scans: list[SimulatedScan]) -> None:
        lidar, s = self.settings.lidar, self.settings
        for scan in scans:
            self.scan_pub.publish(scan_message(lidar, scan.ranges, seconds_to_stamp(
                scan.stamp), self.frame, s.scan_time, s.time_increment))

    def _values(self, pending: list[Parameter]) -> dict[str, Any]:
        values = {key: self.node.get_parameter(f"lidar.{key}").value for key in LIDAR_KEYS}
        values.update({p.name[6:]: p.value for p in pending if p.name.startswith("lidar.")})
        return values

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        """A run-time set of lidar.* is refused when the laser it makes is not valid."""
        if not any(p.name.startswith("lidar.") for p in params):
            return SetParametersResult(successful=True)
        try:
            laser_settings(self._values(params))
        except (ScenarioError, TypeError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _set_lidar(self, _value: Any) -> None:
        self.settings = laser_settings(self._values([]))
        if self.laser is not None:
            plant = getattr(self.node, "plant", None)
            self.laser.configure(self.settings, 0.0 if plant is None else plant.t)
            tf = getattr(self.node, "tf", None)
            if tf is not None:
                tf.set_laser((self.frame, self.settings.lidar.mounting))
