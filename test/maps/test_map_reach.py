# SPDX-License-Identifier: Apache-2.0
"""The flood fill of a map's cells, the planner on its disks, and the motion check."""

from __future__ import annotations

import math

import numpy as np
import pytest
from map_worlds import ROOM

from lbcs_ros.maps import OccupancyMap, Reach, cell_clearance, cover_disks, draw_pairs, read_map
from lbcs_ros.planning.paths import PlannedPath, Unreachable, plan_path

# The room's frame: origin (-1, -0.5); the closet is x in [2.7, 3.9], y in [1.5, 2.4].
IN_ROOM, OTHER_SIDE, IN_CLOSET = (-0.4, 0.1), (2.9, 0.2), (3.3, 2.0)


def test_components_of_the_room() -> None:
    grid = read_map(ROOM)
    reach = Reach.of(grid, 0.2)
    a = np.array([IN_ROOM, IN_ROOM, IN_ROOM])
    b = np.array([OTHER_SIDE, IN_CLOSET, (-5.0, -5.0)])  # through the door; closed; outside
    assert reach.connected(a, b).tolist() == [True, False, False]
    # A disk wider than the 0.8 m door no longer passes it.
    assert not Reach.of(grid, 0.45).connected(a[:1], b[:1])[0]


def test_unknown_cells_block_only_by_the_switch() -> None:
    data = np.zeros((20, 30), dtype=np.int8)
    data[:, 14:16] = -1  # an unknown band splits the map
    grid = OccupancyMap(data, 0.05, (0.0, 0.0, 0.0))
    a, b = np.array([[0.2, 0.5]]), np.array([[1.3, 0.5]])
    # With the band blocked the two sides still meet around the map (the plane outside).
    assert Reach.of(grid, 0.1).connected(a, b)[0]
    data[:, 14:16] = 100
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100  # walls all round
    data[1:-1, 14:16] = -1
    walled = OccupancyMap(data, 0.05, (0.0, 0.0, 0.0))
    assert not Reach.of(walled, 0.1).connected(a, b)[0]
    assert Reach.of(walled, 0.1, unknown_is_occupied=False).connected(a, b)[0]


def test_the_planner_on_the_disks_answers_to_the_flood_fill() -> None:
    """Separated pairs are unreachable (a proof, for the cells); connected ones planned,
    and each planned path keeps the robot's radius from every cell."""
    grid = read_map(ROOM)
    cover = cover_disks(grid)
    for radius in (0.1, 0.2, 0.3):
        reach = Reach.of(grid, radius)
        starts, goals = draw_pairs(reach, 25, radius + cover.excess + 1e-3,
                                   np.random.default_rng(int(radius * 10)))
        connected = reach.connected(starts, goals)
        assert 0 < connected.sum() < len(connected)  # the closet separates some pairs
        for s, g, linked in zip(starts, goals, connected, strict=True):
            path = plan_path(s, g, cover.disks, radius)
            if not linked:
                assert isinstance(path, Unreachable), (s, g)
                continue
            assert isinstance(path, PlannedPath), (s, g, path)
            # Chords of 2 mm cut into the arcs by at most 0.002^2 / (8 radius) = 5e-6 m.
            clear, _ = cell_clearance(grid, path.polyline(0.002), radius + 0.1)
            assert clear >= radius - 1e-5


def test_motion_clearance_is_exact() -> None:
    data = np.zeros((10, 10), dtype=np.int8)
    data[5, 5] = 100  # the cell [5, 6] x [5, 6] in cells, 0.1 m each
    grid = OccupancyMap(data, 0.1, (0.0, 0.0, 0.0))
    above = np.array([[0.2, 0.63], [0.9, 0.63]])  # 0.03 m above the cell's top
    assert cell_clearance(grid, above, 0.2)[0] == pytest.approx(0.03)
    diagonal = np.array([[0.8, 0.6], [0.6, 0.8]])  # nearest the corner (0.6, 0.6), at (0.7, 0.7)
    assert cell_clearance(grid, diagonal, 0.2)[0] == pytest.approx(0.2 / math.sqrt(2.0))
    through = np.array([[0.4, 0.4], [0.7, 0.7]])  # no vertex inside, crosses the cell
    assert cell_clearance(grid, through, 0.2)[0] == 0.0
    path = np.vstack((above, through))
    assert cell_clearance(grid, path, 0.2) == (0.0, 2)


def test_draw_pairs_are_in_free_space() -> None:
    grid = read_map(ROOM)
    reach = Reach.of(grid, 0.2)
    starts, goals = draw_pairs(reach, 50, 0.3, np.random.default_rng(3))
    for points in (starts, goals):
        clear, _ = cell_clearance(grid, np.repeat(points, 2, axis=0).reshape(-1, 2)[:2], 1.0)
        assert clear >= 0.3 - 1e-9
    assert (np.hypot(*(starts - goals).T) >= 1.0).all()


def test_a_ring_of_wall_disks_is_named_in_one_short_line() -> None:
    cover = cover_disks(read_map(ROOM))
    plan = plan_path(IN_ROOM, IN_CLOSET, cover.disks, 0.2)
    assert isinstance(plan, Unreachable)
    assert plan.reason.startswith("the target is enclosed: no way between obstacles ")
    assert len(plan.reason) < 200 and "disks) for a disk of radius 0.2" in plan.reason
