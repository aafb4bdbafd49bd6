# SPDX-License-Identifier: Apache-2.0
"""The simulator's map and world messages (messages only, no DDS): the OccupancyGrid as
map_server sends it, the markers without the map's covering disks and with the unknown
obstacles apart."""

from __future__ import annotations

import copy

import numpy as np
from builtin_interfaces.msg import Time
from map_worlds import ROOM, ROOM_SCENARIO

from lbcs_ros.core.frames import quaternion_to_yaw
from lbcs_ros.ros import markers
from lbcs_ros.ros.scan_messages import occupancy_grid_message
from lbcs_ros.runtime.sim_world import own_obstacles
from lbcs_ros.scenario import parse_scenario


def room(**extra: object) -> object:
    world = copy.deepcopy(ROOM_SCENARIO)
    world.update(extra)
    return parse_scenario(world, source=str(ROOM.parent.parent / "room_scenario.yaml"))


def test_the_map_message_holds_the_file_cells_row_0_at_the_bottom() -> None:
    grid = room().world_map.grid()  # type: ignore[attr-defined]
    msg = occupancy_grid_message(grid, "map", Time(sec=0))
    assert (msg.info.width, msg.info.height) == (grid.width, grid.height)
    data = np.asarray(msg.data, dtype=np.int8).reshape(grid.height, grid.width)
    np.testing.assert_array_equal(data, grid.data)
    assert set(np.unique(data)) <= {-1, 0, 100}
    o = msg.info.origin
    assert (o.position.x, o.position.y) == grid.origin[:2]
    q = o.orientation
    assert quaternion_to_yaw(q.x, q.y, q.z, q.w) == grid.origin[2]
    assert msg.header.frame_id == "map" and msg.info.resolution == np.float32(grid.resolution)


def test_world_markers_leave_out_the_map_disks_and_draw_the_unknown_apart() -> None:
    scenario = room(lidar={}, unknown_obstacles=[[1.5, 0.6, 0.1]])
    own = own_obstacles(scenario)  # type: ignore[arg-type]
    np.testing.assert_array_equal(own, [[0.5, -0.2, 0.05]])  # the listed one, not the map's
    assert len(scenario.obstacles) > 10  # type: ignore[attr-defined]
    drawn = markers.world_markers(scenario, Time(), "odom",  # type: ignore[arg-type]
                                  scenario.unknown_obstacles, own)  # type: ignore[attr-defined]
    by_ns: dict[str, list] = {}
    for m in drawn:
        by_ns.setdefault(m.ns, []).append(m)
    assert len(by_ns["obstacles"]) == 1 and len(by_ns["unknown_obstacles"]) == 1
    unknown, listed = by_ns["unknown_obstacles"][0], by_ns["obstacles"][0]
    assert (unknown.pose.position.x, unknown.pose.position.y) == (1.5, 0.6)
    assert unknown.color != listed.color and unknown.color.a < 1.0
