# SPDX-License-Identifier: Apache-2.0
"""The disks covering a map's blocked cells: the guarantee and its bound (maps.cover)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from map_worlds import ROOM

from lbcs_ros.maps import OccupancyMap, cover_disks, read_map
from lbcs_ros.maps.cover import MIN_EXCESS_CELLS


def _distance_to_cells(points: np.ndarray, grid: OccupancyMap, blocked: np.ndarray
                       ) -> np.ndarray:
    """Brute force: the distance from each point to the nearest blocked cell (a square)."""
    rows, cols = np.nonzero(blocked)
    g = grid.to_grid(points) / grid.resolution
    dx = np.maximum(np.maximum(cols[None, :] - g[:, 0, None], 0.0),
                    g[:, 0, None] - cols[None, :] - 1.0)
    dy = np.maximum(np.maximum(rows[None, :] - g[:, 1, None], 0.0),
                    g[:, 1, None] - rows[None, :] - 1.0)
    return np.hypot(dx, dy).min(axis=1) * grid.resolution


def _inside_union(points: np.ndarray, disks: np.ndarray) -> np.ndarray:
    d = np.hypot(points[:, None, 0] - disks[None, :, 0], points[:, None, 1] - disks[None, :, 1])
    return (d <= disks[None, :, 2]).any(axis=1)


def _random_grid(seed: int, yaw: float) -> OccupancyMap:
    rng = np.random.default_rng(seed)
    data = np.zeros((40, 50), dtype=np.int8)
    for _ in range(12):  # walls, blocks and lone cells
        r, c = rng.integers(0, 40), rng.integers(0, 50)
        h, w = rng.integers(1, 12), rng.integers(1, 4)
        data[r:r + h, c:c + w] = 100 if rng.random() < 0.8 else -1
        data[rng.integers(0, 40), rng.integers(0, 50)] = 100
    return OccupancyMap(data, 0.05, (1.5, -2.0, yaw))


@pytest.mark.parametrize(("seed", "yaw", "cells"), [(0, 0.0, 1.0), (1, 0.7, 0.5),
                                                    (2, -2.0, 3.0), (3, 0.0, MIN_EXCESS_CELLS)])
def test_every_blocked_cell_is_covered_and_no_disk_reaches_beyond_the_bound(
        seed: int, yaw: float, cells: float) -> None:
    grid = _random_grid(seed, yaw)
    blocked = grid.blocked()
    cover = cover_disks(grid, excess=cells * grid.resolution)
    assert cover.cells == int(blocked.sum())
    # Each blocked cell is in a rectangle, each rectangle's corners in its disk.
    covered = np.zeros_like(blocked)
    for (r, c, h, w), disk in zip(cover.rectangles, cover.disks, strict=True):
        assert blocked[r:r + h, c:c + w].all()
        covered[r:r + h, c:c + w] = True
        corners = grid.to_world(np.array([[c, r], [c + w, r], [c, r + h], [c + w, r + h]],
                                         dtype=float) * grid.resolution)
        assert (np.hypot(*(corners - disk[:2]).T) <= disk[2]).all()
    assert np.array_equal(covered, blocked)
    # Points of the cells (a fine lattice) lie in the union; points of the disks (random,
    # and on their circles) lie within the bound of a blocked cell.
    rows, cols = np.nonzero(blocked)
    u = (np.arange(5) + 0.5) / 5
    lattice = np.array([(c + a, r + b) for r, c in zip(rows, cols, strict=True)
                        for a in (0.0, *u, 1.0) for b in (0.0, *u, 1.0)]) * grid.resolution
    assert _inside_union(grid.to_world(lattice), cover.disks).all()
    rng = np.random.default_rng(seed)
    k = np.repeat(np.arange(len(cover.disks)), 24)
    angle = rng.uniform(0.0, 2.0 * math.pi, len(k))
    radius = cover.disks[k, 2] * np.sqrt(rng.uniform(0.0, 1.0, len(k)))
    radius[::3] = cover.disks[k[::3], 2]  # on the circle, where the excess is largest
    points = cover.disks[k, :2] + radius[:, None] * np.column_stack((np.cos(angle),
                                                                      np.sin(angle)))
    assert _distance_to_cells(points, grid, blocked).max() <= cover.excess + 1e-9


def test_unknown_cells_are_covered_only_by_the_switch() -> None:
    grid = read_map(ROOM)
    unknown = grid.data < 0
    with_unknown = cover_disks(grid, unknown_is_occupied=True)
    without = cover_disks(grid, unknown_is_occupied=False)
    rows, cols = np.nonzero(unknown)
    centres = grid.cell_centres(rows, cols)
    assert _inside_union(centres, with_unknown.disks).all()
    middle = grid.cell_centres(np.array([53]), np.array([6]))  # 4 cells from any wall
    assert grid.data[53, 6] == -1 and not _inside_union(middle, without.disks).any()
    assert without.cells == int((grid.data >= 65).sum())


def test_deep_blocks_take_large_disks() -> None:
    data = np.full((64, 64), -1, dtype=np.int8)
    data[20:30, 20:30] = 0
    cover = cover_disks(OccupancyMap(data, 0.05, (0.0, 0.0, 0.0)))
    # 4,000 unknown cells around a free square: large disks inside, small ones only along
    # the free square and the map's edge (outside the map counts as not blocked).
    assert len(cover.disks) < 150 and cover.disks[:, 2].max() > 0.5


def test_a_bound_below_a_lone_cell_is_refused() -> None:
    grid = _random_grid(0, 0.0)
    with pytest.raises(ValueError, match=r"excess must be >= 0\.2071 cells"):
        cover_disks(grid, excess=0.2 * grid.resolution)
