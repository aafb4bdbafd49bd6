# SPDX-License-Identifier: Apache-2.0
"""Occupancy maps: map_server files and OccupancyGrid data, covered by the obstacle disks of
(24), and the flood fill that says which start and goal cells a robot's disk connects.

ROS-free; above `lbcs_ros.core`, below perception, planning and scenarios.
"""

from lbcs_ros.maps.cover import MapObstacles, cover_disks
from lbcs_ros.maps.grid import OccupancyMap, grid_from_message, read_map
from lbcs_ros.maps.reach import Reach, cell_clearance, draw_pairs

__all__ = [
           "MapObstacles",
           "OccupancyMap",
           "Reach",
           "cell_clearance",
           "cover_disks",
           "draw_pairs",
           "grid_from_message",
           "read_map",
]
