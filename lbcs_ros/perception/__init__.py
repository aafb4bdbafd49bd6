# SPDX-License-Identifier: Apache-2.0
"""What the robot senses, without ROS: stamped transforms (transforms), laser scans as points
in the odom frame (scan), the simulated lidar (lidar), the obstacle layer and the plan check
(obstacle_layer). Above core and maps, below planning/scenario and runtime; docs/scans.md."""
