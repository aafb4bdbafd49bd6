# SPDX-License-Identifier: Apache-2.0
"""lbcs/tracks (detector -> controller): the confirmed tracks of moving obstacles as a
sensor_msgs/PointCloud2.

One point per confirmed track, fields FLOAT32 in this order (point_step 20): `x, y, vx, vy,
radius` (m, m/s; the radius is the track's disk without the robot's). header.stamp is the
time the track states are at (the scan's middle beam), header.frame_id the odom frame. An
empty cloud (width 0) means "no moving obstacle now". Reliable, keep last 1: only the
newest states matter.
"""

from __future__ import annotations

import sys

import numpy as np
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2, PointField

from lbcs_ros.core.potentials import FloatArray
from lbcs_ros.ros.poses import ns_to_stamp
from lbcs_ros.runtime.stamps import stamp_ns

TRACKS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
TRACK_FIELDS = ("x", "y", "vx", "vy", "radius")
POINT_STEP = 4 * len(TRACK_FIELDS)
# Tracks.disks columns [x, y, r, vx, vy] in the cloud's field order, and back.
_TO_CLOUD = [0, 1, 3, 4, 2]
_TO_DISKS = [0, 1, 4, 2, 3]


class TracksError(ValueError):
    """A malformed lbcs/tracks cloud; the message names the field and the reason."""


def tracks_message(stamp_ns: int, frame_id: str, disks: FloatArray) -> PointCloud2:
    """lbcs/tracks of `disks` ((k, 5) [x, y, r, vx, vy] as `Tracks.disks`) at `stamp_ns`."""
    rows = np.asarray(disks, dtype=np.float64).reshape(-1, 5)
    msg = PointCloud2()
    msg.header.stamp = ns_to_stamp(int(stamp_ns))
    msg.header.frame_id = frame_id
    msg.height = 1
    msg.width = len(rows)
    msg.fields = [PointField(name=name, offset=4 * i, datatype=PointField.FLOAT32, count=1)
                  for i, name in enumerate(TRACK_FIELDS)]
    msg.is_bigendian = sys.byteorder == "big"
    msg.point_step = POINT_STEP
    msg.row_step = POINT_STEP * len(rows)
    msg.is_dense = True
    msg.data = np.ascontiguousarray(rows[:, _TO_CLOUD], dtype=np.float32).tobytes()
    return msg


def _check_layout(msg: PointCloud2) -> None:
    names = [f.name for f in msg.fields]
    if names != list(TRACK_FIELDS):
        raise TracksError(f"lbcs/tracks: fields must be {list(TRACK_FIELDS)}, got {names}")
    for i, f in enumerate(msg.fields):
        if f.datatype != PointField.FLOAT32 or f.offset != 4 * i or f.count != 1:
            raise TracksError(f"lbcs/tracks: field {f.name} must be FLOAT32 at offset {4 * i}"
                              f" count 1, got datatype {f.datatype} offset {f.offset}"
                              f" count {f.count}")
    if msg.point_step != POINT_STEP:
        raise TracksError(f"lbcs/tracks: point_step must be {POINT_STEP}, got {msg.point_step}")
    if msg.is_bigendian != (sys.byteorder == "big"):
        raise TracksError("lbcs/tracks: is_bigendian must match this machine's byte order")
    points = int(msg.width) * int(msg.height)
    if points and msg.row_step != POINT_STEP * msg.width:
        raise TracksError(f"lbcs/tracks: row_step must be point_step * width"
                          f" ({POINT_STEP * msg.width}), got {msg.row_step}")
    if len(msg.data) != POINT_STEP * points:
        raise TracksError(f"lbcs/tracks: data must hold {POINT_STEP * points} bytes"
                          f" (width {msg.width} x height {msg.height}), got {len(msg.data)}")


def read_tracks(msg: PointCloud2) -> tuple[int, str, FloatArray]:
    """(stamp ns, frame id, disks (k, 5) [x, y, r, vx, vy]) of an lbcs/tracks cloud; a
    malformed one raises TracksError naming the field (fields, point_step, a non-finite
    value, a negative radius)."""
    _check_layout(msg)
    values = np.frombuffer(bytes(msg.data), dtype=np.float32).reshape(-1, 5)
    bad = ~np.isfinite(values)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise TracksError(f"lbcs/tracks: {TRACK_FIELDS[col]} of point {row} must be finite,"
                          f" got {values[row, col]}")
    negative = np.flatnonzero(values[:, 4] < 0.0)
    if len(negative):
        row = int(negative[0])
        raise TracksError(f"lbcs/tracks: radius of point {row} must be >= 0,"
                          f" got {values[row, 4]}")
    disks = values[:, _TO_DISKS].astype(np.float64)
    return stamp_ns(msg.header.stamp), msg.header.frame_id, disks
