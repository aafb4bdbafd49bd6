# SPDX-License-Identifier: Apache-2.0
"""lbcs/tracks as sensor_msgs/PointCloud2: round trip through the distro's serializer, and
malformed clouds refused with one line naming the field (messages only, no DDS)."""

from __future__ import annotations

import copy
from collections.abc import Callable

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import PointCloud2, PointField

from lbcs_ros.ros.track_messages import (
    POINT_STEP,
    TRACK_FIELDS,
    TracksError,
    read_tracks,
    tracks_message,
)

DISKS = np.array([[1.5, -2.25, 0.4, 0.5, -0.125], [10.0, 3.0, 0.3, 0.0, 0.0],
                  [-4.0, 7.5, 0.0, -1.0, 2.0]])


def test_tracks_round_trip_through_the_serializer() -> None:
    msg = tracks_message(12_345_678_901, "odom", DISKS)
    assert [f.name for f in msg.fields] == list(TRACK_FIELDS)
    assert msg.point_step == POINT_STEP == 20 and msg.width == 3 and msg.height == 1
    back = deserialize_message(serialize_message(msg), PointCloud2)
    stamp, frame, disks = read_tracks(back)
    assert stamp == 12_345_678_901 and frame == "odom"
    assert disks.shape == (3, 5) and disks.dtype == np.float64
    np.testing.assert_allclose(disks, DISKS, rtol=1e-7)  # float32 on the wire


def test_the_cloud_holds_x_y_vx_vy_radius_in_that_order() -> None:
    msg = tracks_message(0, "odom", DISKS[:1])
    values = np.frombuffer(bytes(msg.data), dtype=np.float32)
    np.testing.assert_array_equal(values, np.float32([1.5, -2.25, 0.5, -0.125, 0.4]))


def test_an_empty_cloud_is_no_moving_obstacle() -> None:
    msg = tracks_message(5, "odom", np.zeros((0, 5)))
    assert msg.width == 0 and len(msg.data) == 0
    stamp, frame, disks = read_tracks(deserialize_message(serialize_message(msg),
                                                          PointCloud2))
    assert (stamp, frame) == (5, "odom") and disks.shape == (0, 5)


def _with_value(field: int, value: float) -> PointCloud2:
    msg = tracks_message(0, "odom", DISKS)
    values = np.frombuffer(bytes(msg.data), dtype=np.float32).reshape(-1, 5).copy()
    values[1, field] = value
    msg.data = values.tobytes()
    return msg


def _renamed() -> PointCloud2:
    msg = tracks_message(0, "odom", DISKS)
    msg.fields[4] = PointField(name="r", offset=16, datatype=PointField.FLOAT32, count=1)
    return msg


def _float64_field() -> PointCloud2:
    msg = tracks_message(0, "odom", DISKS)
    msg.fields[2] = PointField(name="vx", offset=8, datatype=PointField.FLOAT64, count=1)
    return msg


def _point_step() -> PointCloud2:
    msg = tracks_message(0, "odom", DISKS)
    msg.point_step = 24
    return msg


def _short_data() -> PointCloud2:
    msg = tracks_message(0, "odom", DISKS)
    msg.data = bytes(msg.data)[:-4]
    return msg


def _no_fields() -> PointCloud2:
    msg = copy.deepcopy(tracks_message(0, "odom", DISKS))
    msg.fields = []
    return msg


@pytest.mark.parametrize(("make", "named"), [
    (_renamed, "fields must be"),
    (_no_fields, "fields must be"),
    (_float64_field, "field vx must be FLOAT32"),
    (_point_step, "point_step must be 20"),
    (_short_data, "data must hold"),
    (lambda: _with_value(0, float("nan")), "x of point 1 must be finite"),
    (lambda: _with_value(3, float("inf")), "vy of point 1 must be finite"),
    (lambda: _with_value(4, -0.5), "radius of point 1 must be >= 0"),
])
def test_a_malformed_cloud_is_one_line_naming_the_field(make: Callable[[], PointCloud2],
                                                         named: str) -> None:
    with pytest.raises(TracksError) as info:
        read_tracks(make())
    text = str(info.value)
    assert named in text and text.startswith("lbcs/tracks: ") and "\n" not in text
