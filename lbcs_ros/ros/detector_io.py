# SPDX-License-Identifier: Apache-2.0
"""The landmark detector's rclpy side: its parameters, its plan outputs (lbcs/plan,
lbcs/obstacles, lbcs/plan_markers), its world inputs (/tf and /tf_static, the map on
`map_topic`, the laser on `scan`) and the tracks the scans show (lbcs/tracks), converted
here and handed to `lbcs_ros.runtime.goals` and `lbcs_ros.runtime.detector_scans`."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from geometry_msgs.msg import PoseArray
from nav_msgs.msg import OccupancyGrid, Path
from rclpy.qos import QoSProfile
from sensor_msgs.msg import LaserScan as LaserScanMsg
from sensor_msgs.msg import PointCloud2
from visualization_msgs.msg import MarkerArray

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.core.potentials import FloatArray
from lbcs_ros.maps.cover import cover_disks
from lbcs_ros.perception.scan import Mounting
from lbcs_ros.perception.transforms import Pose2D, TransformBuffer
from lbcs_ros.ros import markers
from lbcs_ros.ros.params import NodeParameters
from lbcs_ros.ros.plan_messages import PLAN_QOS, obstacles_message, path_message
from lbcs_ros.ros.qos import LATCHED_QOS, ODOM_QOS, declare_odom_qos
from lbcs_ros.ros.scan_messages import (
    grid_from_occupancy,
    mounting_from_buffer,
    scan_from_message,
)
from lbcs_ros.ros.scenario_params import ScenarioParameters, declare_control_point_offset
from lbcs_ros.ros.tf_listener import TfListener
from lbcs_ros.ros.track_messages import TRACKS_QOS, tracks_message
from lbcs_ros.runtime.detector_scans import DetectorScans
from lbcs_ros.runtime.goals import GoalPlanner, Plan

if TYPE_CHECKING:
    from lbcs_ros.ros.nodes.landmark_detector import LandmarkDetector


def declare_detector(node: LandmarkDetector) -> QoSProfile:
    """Declare the detector's parameters onto `node` and make its planner; returns the odom
    subscription's QoS."""
    params = node.node_params = NodeParameters(node)
    node.params = ScenarioParameters(params, on_change=node.rebuild)
    scenario = node.params.scenario
    node.offset = float(declare_control_point_offset(
        params, scenario, lambda v: setattr(node, "offset", v)))
    node.goal_timeout = params.declare(
        "goal_timeout", 5.0, "say so when an accepted goal is not in force after this, or a "
        "goal in map is held for map -> odom this long (wall s)", lo=0.0, hi=3600.0,
        lo_open=True, on_change=lambda v: setattr(node, "goal_timeout", v))
    node.marker_period = 1.0 / params.declare(
        "marker_rate", 5.0, "detection marker updates per wall s (Hz)", lo=0.0, hi=1000.0,
        lo_open=True, on_change=lambda v: setattr(node, "marker_period", 1.0 / v))
    node.frame = str(params.declare(
        "frame_id", "odom", "odom frame (REP 105): goals in it, in map_frame, or with no frame"))
    map_frame = str(params.declare(
        "map_frame", "map", "map frame (REP 105): goals in it are kept there and planned in "
        "odom with map -> odom from /tf"))
    node.buffer = TransformBuffer()
    node.planner = GoalPlanner(scenario, node.frame, map_frame, node.buffer)
    node.planner.tolerance = params.declare(
        "map_tolerance", 0.05, "plan again when map -> odom moved the goal in map or the "
        "map's disks this far in odom; a goal in map is planned with the target radius less "
        "this (m; keep it below the clearance planned with)",
        lo=0.0, hi=100.0, lo_open=True,
        on_change=lambda v: setattr(node.planner, "tolerance", v))
    node.map_topic = str(params.declare(
        "map_topic", "map", "OccupancyGrid subscribed (reliable, transient local); its "
        "cells, covered by disks, join the obstacles (empty: none)"))
    world_map = scenario.world_map
    node.map_unknown = bool(params.declare(
        "map_unknown_is_occupied", world_map.unknown_is_occupied if world_map else True,
        "unknown cells (-1) of the map topic block like occupied ones",
        on_change=lambda v: setattr(node, "map_unknown", v)))
    node.map_excess = params.declare(
        "map_excess", (world_map.excess or 0.0) if world_map else 0.0, "m the map's disks "
        "may reach beyond its blocked cells (0: one cell)", lo=0.0, hi=10.0,
        on_change=lambda v: setattr(node, "map_excess", v))
    node.scan_qos = ODOM_QOS[params.declare(
        "scan_qos", "sensor_data", "QoS of the scan subscription: sensor_data (REP 2003), "
        "best_effort or reliable", choices=tuple(ODOM_QOS))]
    node.base_frame = str(params.declare(
        "base_frame_id", "base_link", "body frame: base_frame_id -> the scan's frame on "
        "/tf_static is the laser's mounting"))
    node.laser_mounting = Pose2D(*params.declare(
        "laser_mounting", [0.0, 0.0, 0.0], "the laser on base_frame_id when /tf_static has "
        "no base_frame_id -> laser: x, y (m), yaw (rad)", lo=-100.0, hi=100.0,
        on_change=lambda v: setattr(node, "laser_mounting", Pose2D(*v))))
    odom_qos = declare_odom_qos(params)
    params.refuse_unknown_overrides()
    return odom_qos


class PlanOutputs:
    """lbcs/plan (Path), lbcs/obstacles (PoseArray, the plan's disks beyond the scenario's)
    and lbcs/plan_markers, each plan on all three, stamped with its id."""

    def __init__(self, node: LandmarkDetector) -> None:
        self.node = node
        self.plan = node.create_publisher(Path, "lbcs/plan", PLAN_QOS)
        self.obstacles = node.create_publisher(PoseArray, "lbcs/obstacles", PLAN_QOS)
        self.markers = node.create_publisher(MarkerArray, "lbcs/plan_markers", LATCHED_QOS)

    def publish(self, plan: Plan) -> None:
        frame = self.node.frame
        # The obstacles first: a follower pairs the two by id, in either order.
        self.obstacles.publish(obstacles_message(plan, frame))
        path = path_message(plan, frame)
        self.plan.publish(path)
        self.markers.publish(markers.plan_markers(plan.scenario, path.header.stamp, frame))


class WorldInputs:
    """/tf and /tf_static into the planner's buffer; the map on `map_topic` into the
    planner's disks (a new map replans the goal in force); the laser's scans."""

    def __init__(self, node: LandmarkDetector) -> None:
        self.node = node
        self.tf = TfListener(node, node.buffer)
        if node.map_topic:
            node.create_subscription(OccupancyGrid, node.map_topic, self.on_map, LATCHED_QOS)
        self.tracks = node.create_publisher(PointCloud2, "lbcs/tracks", TRACKS_QOS)
        self.scans = DetectorScans(node.planner, self.on_tracks)
        node.create_subscription(LaserScanMsg, "scan", self.on_scan, node.scan_qos)

    def on_tracks(self, stamp_ns: int, disks: FloatArray) -> None:
        """The confirmed tracks of a scan on lbcs/tracks (an empty cloud: none now)."""
        self.tracks.publish(tracks_message(stamp_ns, self.node.frame, disks))

    def on_scan(self, msg: LaserScanMsg) -> None:
        try:
            scan = scan_from_message(msg)
        except ScenarioError as exc:
            self.node.get_logger().warning(f"scan: ignored: {exc}", throttle_duration_sec=5.0)
            return
        for verdict in self.scans.scan(scan, self.mounting(msg.header.frame_id)):
            self.node.replanned(verdict)

    def on_map(self, msg: OccupancyGrid) -> None:
        node = self.node
        topic = node.map_topic
        try:
            grid = grid_from_occupancy(msg, topic)
            res = grid.resolution
            cover = cover_disks(grid, node.map_unknown, node.map_excess or None)
            w, h = grid.width * res, grid.height * res
            corners = grid.to_world(np.array([[0.0, 0.0], [w, 0.0], [0.0, h], [w, h]]))
            node.planner.set_map(cover.disks, msg.header.frame_id, corners)
        except (ScenarioError, ValueError) as exc:
            node.get_logger().error(f"{topic}: refused: {exc}; keeping the obstacles in force")
            return
        node.get_logger().info(
            f"{topic}: {grid.width} x {grid.height} cells of {res:g} m, {cover.cells} blocked, "
            f"covered by {len(cover.disks)} disks (each within {cover.excess:g} m of a cell)")
        node.replanned(node.planner.again(f"a new map on {topic}"))

    def mounting(self, laser_frame: str) -> Mounting:
        """base_link -> the laser: /tf_static when it has it, else `laser_mounting`."""
        node = self.node
        found = mounting_from_buffer(node.buffer, node.base_frame, laser_frame.lstrip("/"))
        return found if found is not None else Mounting.of(node.laser_mounting)
