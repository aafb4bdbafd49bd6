# SPDX-License-Identifier: Apache-2.0
"""Every topic the nodes publish or subscribe, in one table (no ROS imports).

The RViz config and the Foxglove layout may name only these (test/test_viz_configs.py), and
a test compares the table with the graph of the running nodes (test/test_ros2_cli.py).
Names are absolute, as the nodes resolve them in the root namespace.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Topic:
    name: str
    msgtype: str
    publishers: tuple[str, ...] = ()
    subscribers: tuple[str, ...] = ()
    latched: bool = False  # transient local: a late subscriber gets the last message
    other_type: str = ""  # the type under a parameter (cmd_vel: TwistStamped)
    only_with: str = ""  # the scenario section without which the topic is not created

    @property
    def msgtypes(self) -> tuple[str, ...]:
        return (self.msgtype, self.other_type) if self.other_type else (self.msgtype,)


SIMULATOR, DETECTOR, CONTROLLER = "simulator", "landmark_detector", "controller"

TOPICS: tuple[Topic, ...] = (
    Topic("/odom", "nav_msgs/msg/Odometry", (SIMULATOR,), (DETECTOR, CONTROLLER)),
    # TwistStamped with the nodes' `stamped` / `enable_stamped_cmd_vel` (default from Kilted on).
    Topic("/cmd_vel", "geometry_msgs/msg/Twist", (CONTROLLER,), (SIMULATOR,),
          other_type="geometry_msgs/msg/TwistStamped"),
    Topic("/clock", "rosgraph_msgs/msg/Clock", (SIMULATOR,)),
    Topic("/tf", "tf2_msgs/msg/TFMessage", (SIMULATOR,), (DETECTOR,)),
    Topic("/tf_static", "tf2_msgs/msg/TFMessage", (SIMULATOR,), (DETECTOR,), latched=True),
    # The simulated laser (`publish_scan`, default on with a lidar section); base_link ->
    # laser goes on /tf_static with it. The map as map_server sends it, with a `map:`. On a
    # robot its laser and map_server (or slam_toolbox) publish them.
    Topic("/scan", "sensor_msgs/msg/LaserScan", (SIMULATOR,), (DETECTOR,), only_with="lidar"),
    Topic("/map", "nav_msgs/msg/OccupancyGrid", (SIMULATOR,), (DETECTOR,), latched=True,
          only_with="map"),
    Topic("/lbcs/world_markers", "visualization_msgs/msg/MarkerArray", (SIMULATOR,),
          latched=True),
    Topic("/action_landmark", "geometry_msgs/msg/PointStamped", (DETECTOR,), (CONTROLLER,)),
    Topic("/lbcs/detection_markers", "visualization_msgs/msg/MarkerArray", (DETECTOR,)),
    Topic("/lbcs/scenario", "std_msgs/msg/String", (DETECTOR,), latched=True),
    Topic("/lbcs/lyapunov", "std_msgs/msg/Float64", (CONTROLLER,)),
    Topic("/lbcs/subsystem", "std_msgs/msg/Int32", (CONTROLLER,)),
    Topic("/lbcs/guard_scale", "std_msgs/msg/Float64", (CONTROLLER,)),  # 1: as the law said
    Topic("/lbcs/stalled", "std_msgs/msg/Bool", (CONTROLLER,), latched=True),
    # Published by the user (RViz's "2D Goal Pose"), so in a bag only when one was sent.
    Topic("/goal_pose", "geometry_msgs/msg/PoseStamped", (), (DETECTOR,)),
    Topic("/lbcs/plan", "nav_msgs/msg/Path", (DETECTOR,), (SIMULATOR, CONTROLLER), latched=True),
    # A plan's disks beyond the scenario's (the map's, the scan's), stamped with its id.
    Topic("/lbcs/obstacles", "geometry_msgs/msg/PoseArray", (DETECTOR,), (CONTROLLER,),
          latched=True),
    Topic("/lbcs/plan_markers", "visualization_msgs/msg/MarkerArray", (DETECTOR,), latched=True),
    Topic("/lbcs/plan_stamp", "sensor_msgs/msg/TimeReference", (DETECTOR,), (CONTROLLER,)),
    # The scans' confirmed tracks of moving obstacles (`ros.track_messages`), one cloud per
    # scan once the laser is heard, to the controller's movers.
    Topic("/lbcs/tracks", "sensor_msgs/msg/PointCloud2", (DETECTOR,), (CONTROLLER,)),
)

BY_NAME = {t.name: t for t in TOPICS}
