# SPDX-License-Identifier: Apache-2.0
"""sensor_msgs/LaserScan and /tf messages to and from the perception layer's plain values.

The nodes only convert here and call `lbcs_ros.runtime.scans` / `runtime.goals`; the QoS of
`scan` is one of `common.ODOM_QOS` (`sensor_data` by default, REP 2003).
"""

from __future__ import annotations

import math
from array import array
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import OccupancyGrid
from sensor_msgs.msg import LaserScan as LaserScanMsg

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.core.frames import yaw_to_quaternion
from lbcs_ros.maps.grid import OccupancyMap, grid_from_message
from lbcs_ros.perception.lidar import Lidar
from lbcs_ros.perception.scan import LaserScan, Mounting
from lbcs_ros.perception.transforms import Pose2D, Transform3D, TransformBuffer
from lbcs_ros.runtime.stamps import stamp_ns


def frame_name(frame_id: str) -> str:
    """A frame id as tf2 keys it (no leading slash)."""
    return frame_id.lstrip("/")


def scan_from_message(msg: LaserScanMsg) -> LaserScan:
    """The fields that place a scan's points; bad values raise ScenarioError naming them."""
    return LaserScan(float(msg.angle_min), float(msg.angle_increment),
                     float(msg.time_increment), float(msg.range_min), float(msg.range_max),
                     np.asarray(msg.ranges, dtype=np.float64), stamp_ns(msg.header.stamp))


def scan_message(lidar: Lidar, ranges: np.ndarray, stamp: Time, frame_id: str,
                 scan_time: float, time_increment: float = 0.0) -> LaserScanMsg:
    """A simulated scan: beam i taken at `stamp` + i * `time_increment` (0: every beam at
    `stamp`), `scan_time` the period between scans."""
    msg = LaserScanMsg()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.angle_min = lidar.angle_min
    msg.angle_max = lidar.angle_max
    msg.angle_increment = lidar.angle_increment
    msg.time_increment = float(time_increment)
    msg.scan_time = float(scan_time)
    msg.range_min = lidar.range_min
    msg.range_max = lidar.range_max
    msg.ranges = np.asarray(ranges, dtype=np.float32).tolist()
    return msg


def transform_from_message(t: TransformStamped) -> tuple[str, str, int, Transform3D]:
    """(parent, child, stamp ns, transform) of one TransformStamped."""
    tr, q = t.transform.translation, t.transform.rotation
    values = (tr.x, tr.y, tr.z, q.x, q.y, q.z, q.w)
    parent, child = frame_name(t.header.frame_id), frame_name(t.child_frame_id)
    if not all(math.isfinite(v) for v in values):
        raise ScenarioError(f"{parent} -> {child}", f"must be finite, got {list(values)}")
    return (parent, child, stamp_ns(t.header.stamp),
            Transform3D((tr.x, tr.y, tr.z), (q.x, q.y, q.z, q.w)))


def add_transforms(buffer: TransformBuffer, msg: Any, static: bool) -> list[str]:
    """Every transform of a tf2_msgs/TFMessage into `buffer`; the one-line reasons of those
    refused (the node logs each once), the rest kept."""
    refused = []
    for t in msg.transforms:
        try:
            parent, child, ns, transform = transform_from_message(t)
            buffer.set(parent, child, ns, transform, static=static)
        except ScenarioError as exc:
            refused.append(str(exc))
    return refused


def mounting_transform(parent: str, child: str, mounting: Pose2D, z: float = 0.0
                       ) -> TransformStamped:
    """base_link -> laser for /tf_static (stamp 0: it holds at every time)."""
    out = TransformStamped()
    out.header.frame_id = parent
    out.child_frame_id = child
    tr = out.transform.translation
    tr.x, tr.y, tr.z = float(mounting.x), float(mounting.y), float(z)
    q = out.transform.rotation
    q.x, q.y, q.z, q.w = yaw_to_quaternion(float(mounting.yaw))
    return out


def occupancy_grid_message(grid: OccupancyMap, frame_id: str, stamp: Time) -> OccupancyGrid:
    """The map as map_server publishes it: the cells' values as read (trinary 0/100/-1,
    scale 0..100 and -1, raw), row 0 at the bottom, `origin` the lower-left cell's corner."""
    msg = OccupancyGrid()
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp
    info = msg.info
    info.map_load_time = stamp
    info.resolution = float(grid.resolution)
    info.width, info.height = grid.width, grid.height
    x, y, yaw = grid.origin
    info.origin.position.x, info.origin.position.y = float(x), float(y)
    q = info.origin.orientation
    q.x, q.y, q.z, q.w = yaw_to_quaternion(float(yaw))
    msg.data = array("b", np.ascontiguousarray(grid.data, dtype=np.int8).tobytes())
    return msg


# --- decoding for the detector and the controller --------------------------------------


def grid_from_occupancy(msg: OccupancyGrid, topic: str = "map") -> OccupancyMap:
    """The cells of an OccupancyGrid (`maps.grid_from_message`); bad fields raise
    ScenarioError naming them (`map: info.resolution: ...`)."""
    info = msg.info
    p, q = info.origin.position, info.origin.orientation
    data = (np.frombuffer(msg.data, dtype=np.int8) if isinstance(msg.data, array)
            else np.asarray(msg.data, dtype=np.int64))
    return grid_from_message(info.resolution, (p.x, p.y, p.z), (q.x, q.y, q.z, q.w),
                             int(info.width), int(info.height), data, topic, ScenarioError)


def mounting_from_buffer(buffer: TransformBuffer, base_frame: str, laser_frame: str
                         ) -> Mounting | None:
    """base_link -> laser from the buffer's /tf_static edge, None while it is not there
    (a dynamic one is not taken: a laser does not move on its robot)."""
    edge = buffer.edges.get(laser_frame)
    if edge is None or not edge.static or edge.parent != base_frame:
        return None
    return Mounting.of(buffer.lookup(base_frame, laser_frame, None))
