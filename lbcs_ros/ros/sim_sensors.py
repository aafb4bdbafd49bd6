# SPDX-License-Identifier: Apache-2.0
"""The simulator's laser, map and frames on the rclpy side: their parameters, `scan`
(sensor_msgs/LaserScan) and `map` (nav_msgs/OccupancyGrid, latched as map_server's).

The logic is `lbcs_ros.runtime.sim_world` (which frame moves, when each beam is taken); this
module reads the parameters into it and turns its scans into messages (docs/scans.md, "What
the nodes do"). The laser itself is the scenario's `lidar` section, whose keys are the
scenario's parameters (`lidar.beams`, ...; start-up only, as the scenario's world is).
"""

from __future__ import annotations

import numpy as np
from nav_msgs.msg import OccupancyGrid
from rclpy.node import Node
from sensor_msgs.msg import LaserScan

from lbcs_ros.perception.lidar import Grid
from lbcs_ros.perception.transforms import Pose2D
from lbcs_ros.ros.params import NodeParameters, StartupError
from lbcs_ros.ros.poses import seconds_to_stamp
from lbcs_ros.ros.qos import LATCHED_QOS, ODOM_QOS
from lbcs_ros.ros.scan_messages import occupancy_grid_message, scan_message
from lbcs_ros.runtime.sim_world import (
    MapOdom,
    SimulatedLaser,
    SimulatedScan,
    SimWorld,
    hidden_field,
    own_obstacles,
    time_increment,
)
from lbcs_ros.scenario import Scenario
from lbcs_ros.scenario.lidar import LidarSettings


class SimSensors:
    """The laser (`scan`), the map (`map`) and map -> odom of one simulator node."""

    def __init__(self, node: Node, params: NodeParameters, scenario: Scenario) -> None:
        self.on = bool(params.declare(
            "publish_scan", scenario.lidar is not None, "simulate the laser and publish scan "
            "(default: whether the scenario has a lidar section; without one, its defaults)"))
        self.frame = params.declare("laser_frame", "laser", "the scan's frame (/tf_static "
                                    "base_link -> it from lidar.mounting)")
        qos = params.declare("scan_qos", "sensor_data", "QoS of scan: sensor_data (REP "
                             "2003, best effort), best_effort or reliable",
                             choices=tuple(ODOM_QOS))
        # Start-up only: /tf_static or /tf for map -> odom is chosen once (a latched static
        # transform cannot be taken back from a late joiner).
        odom = params.declare("map_odom", [0.0, 0.0, 0.0], "map -> odom at t = 0: x, y (m), "
                              "yaw (rad)", lo=-1e4, hi=1e4)
        drift = params.declare("map_odom_drift", [0.0, 0.0, 0.0], "map -> odom's motion: "
                               "vx, vy (m/s), wyaw (rad/s); not 0: on /tf with each odometry "
                               "stamp", lo=-10.0, hi=10.0)
        for name, v in (("map_odom", odom), ("map_odom_drift", drift)):
            if len(v) != 3:
                raise StartupError(f"parameter {name}: must be 3 numbers, got {v}")
        self.map_odom = MapOdom(Pose2D(*odom), (drift[0], drift[1], drift[2]))
        self.settings = scenario.lidar or LidarSettings()
        unknown = self.unknown = scenario.unknown_obstacles.reshape(-1, 3)
        self.world = SimWorld(self.map_odom, hidden_field(unknown, scenario.robot_radius)
                              if len(unknown) else None)
        self.laser: SimulatedLaser | None = None
        self.grid = None if scenario.world_map is None else scenario.world_map.grid()
        if self.on:
            blocked = None
            if scenario.world_map is not None and self.grid is not None:
                blocked = Grid(self.grid.blocked(scenario.world_map.unknown_is_occupied),
                               self.grid.resolution, self.grid.origin)
            walls = own_obstacles(scenario)
            self.laser = SimulatedLaser(self.settings, np.vstack((walls, unknown)), blocked,
                                        self.map_odom, scenario.moving_obstacles)
            self.scan_pub = node.create_publisher(LaserScan, "scan", ODOM_QOS[qos])
        self.map_pub = None if self.grid is None else node.create_publisher(
            OccupancyGrid, "map", LATCHED_QOS)

    @property
    def mounting(self) -> tuple[str, Pose2D] | None:
        return (self.frame, Pose2D(*self.settings.mounting)) if self.on else None

    def publish_map(self, frame_id: str) -> None:
        """The map, once, latched (map_server publishes it so; stamp: sim time 0)."""
        if self.map_pub is not None and self.grid is not None:
            self.map_pub.publish(occupancy_grid_message(self.grid, frame_id,
                                                        seconds_to_stamp(0.0)))

    def publish_scans(self, scans: list[SimulatedScan]) -> None:
        assert self.laser is not None
        lidar, s = self.laser.lidar, self.settings
        for scan in scans:
            self.scan_pub.publish(scan_message(lidar, scan.ranges, seconds_to_stamp(
                scan.stamp), self.frame, s.period, time_increment(s)))
