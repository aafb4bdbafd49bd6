# SPDX-License-Identifier: Apache-2.0
"""The obstacle layer's rules: mark returns, clear what beams pass, cells to disks."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from lbcs_ros.perception.lidar import CENTRED, Lidar
from lbcs_ros.perception.obstacle_layer import CELL_DISK_EXCESS, ObstacleLayer, cell_disks
from lbcs_ros.perception.scan import LaserScan, Mounting, scan_points
from lbcs_ros.perception.transforms import NS, Pose2D

pytestmark = pytest.mark.ros_free

STILL = np.array([0, NS])


def beams(ranges: list[float], angles: list[float], at: Pose2D = CENTRED,
          range_max: float = 10.0):
    """A scan of beams at the given angles (one beam per reading)."""
    out = []
    for r, a in zip(ranges, angles, strict=True):
        scan = LaserScan(a, 0.0, 0.0, 0.1, range_max, np.array([r]), 0)
        out.append(scan_points(scan, STILL, np.array([at, at]), Mounting.of(Pose2D(0, 0, 0))))
    return out


def merged(parts):
    from lbcs_ros.perception.scan import ScanPoints
    return ScanPoints(*(np.concatenate([getattr(p, f) for p in parts])
                        for f in ("origins", "ends", "ranges", "kind")))


def layer() -> ObstacleLayer:
    return ObstacleLayer((20, 20), 0.5, (-5.0, -5.0))  # 10 x 10 m around the origin


def test_a_return_marks_its_cell_and_a_later_beam_through_it_clears_it() -> None:
    grid = layer()
    first = grid.update(merged(beams([2.2], [0.0])))
    assert first.added.tolist() == [[10, 14]]  # x = 2.2 is column 14, y = 0 row 10
    # a later scan sees farther along the same beam: the cell is crossed, cleared
    second = grid.update(merged(beams([4.2], [0.0])))
    assert second.removed.tolist() == [[10, 14]] and second.added.tolist() == [[10, 18]]
    assert grid.cells().tolist() == [[10, 18]]


def test_in_one_scan_marks_win_over_clearing() -> None:
    grid = layer()
    # beam 1 ends in cell (10, 14); beam 2 passes that cell on its way farther out
    grid.update(merged(beams([2.2, 4.2], [0.0, 0.0])))
    assert grid.cells().tolist() == [[10, 14], [10, 18]]


def test_no_return_clears_to_the_clearing_range_and_not_beyond() -> None:
    grid = layer()
    grid.update(merged(beams([1.2, 3.7], [0.0, 0.0])))
    grid.update(merged(beams([math.inf], [0.0], range_max=10.0)), clear_range=2.0)
    assert grid.cells().tolist() == [[10, 17]]  # 1.2 cleared, 3.7 beyond 2 m kept
    grid.update(merged(beams([math.inf], [0.0])))
    assert grid.cells().size == 0


def test_too_close_nan_and_out_of_range_neither_mark_nor_clear() -> None:
    grid = layer()
    grid.update(merged(beams([2.2], [math.pi / 2])))
    before = grid.marked.copy()
    grid.update(merged(beams([-math.inf, math.nan, 0.05, 11.0], [math.pi / 2] * 4)))
    np.testing.assert_array_equal(grid.marked, before)


def test_mark_range_and_cells_outside_the_grid() -> None:
    grid = layer()
    update = grid.update(merged(beams([3.2, 7.0], [0.0, math.pi / 2])), mark_range=3.0)
    assert update.added.size == 0  # 3.2 beyond mark_range; 7 m is off the grid


def test_known_cells_are_not_new() -> None:
    known = np.zeros((20, 20), dtype=bool)
    known[10, 14] = True
    grid = ObstacleLayer((20, 20), 0.5, (-5.0, -5.0), known=known)
    assert grid.update(merged(beams([2.2, 3.2], [0.0, math.pi / 2]))).added.tolist() == [
        [16, 10]]


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000))
def test_every_scanned_disk_return_is_inside_the_cover(seed: int) -> None:
    rng = np.random.default_rng(seed)
    disks = np.column_stack((rng.uniform(-4, 4, (4, 2)), rng.uniform(0.3, 0.8, 4)))
    disks = disks[np.hypot(disks[:, 0], disks[:, 1]) > disks[:, 2] + 0.5]
    lidar = Lidar(beams=180, range_max=8.0)
    scan = LaserScan(lidar.angle_min, lidar.angle_increment, 0.0, lidar.range_min,
                     lidar.range_max, lidar.scan(Pose2D(0, 0, 0), disks), 0)
    points = scan_points(scan, STILL, np.zeros((2, 3)), Mounting.of(Pose2D(0, 0, 0)))
    grid = ObstacleLayer.around((0.0, 0.0), 6.0, 0.1)
    grid.update(points)
    cover = grid.disks()
    hits = points.ends[points.kind == 0]
    gap = np.hypot(hits[:, None, 0] - cover[:, 0], hits[:, None, 1] - cover[:, 1]) - cover[:, 2]
    assert (gap.min(axis=1) <= 1e-12).all()


def test_cell_disk_cover_contains_the_cell_with_the_stated_excess() -> None:
    res = 0.2
    disk = cell_disks(np.array([[3, 7]]), res, (1.0, -2.0))[0]
    corners = np.array([[1.0 + 7 * res + dx, -2.0 + 3 * res + dy]
                        for dx in (0, res) for dy in (0, res)])
    assert np.hypot(*(corners - disk[:2]).T).max() <= disk[2] + 1e-12
    # the farthest point of the disk from the cell: beyond an edge's midpoint
    assert disk[2] - res / 2 == pytest.approx(CELL_DISK_EXCESS * res)


def test_lbcs_warm_compiles_the_perception_kernels() -> None:
    from lbcs_ros.core import jit
    if not jit.ENABLED:
        pytest.skip("LBCS_JIT=0: nothing is compiled")
    # a process of its own: here the other tests have compiled the kernels already
    code = ("from lbcs_ros.cli.warm import warm_perception\n"
            "from lbcs_ros.perception import lidar, obstacle_layer\n"
            "warm_perception()\n"
            "print([bool(k.signatures) for k in (lidar.ray_disks, lidar.ray_grid,"
            " obstacle_layer._update)])\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[True, True, True]"


def walled_grid():
    from lbcs_ros.perception.lidar import Grid
    blocked = np.zeros((60, 80), dtype=bool)  # 0.05 m cells from (0, 0): 4 x 3 m
    blocked[:2], blocked[-2:], blocked[:, :2], blocked[:, -2:] = True, True, True, True
    blocked[20:40, 30:33] = True  # a shelf
    return Grid(blocked, 0.05)


@pytest.mark.parametrize("pose", [Pose2D(1.0, 1.0, 0.3), Pose2D(3.2, 2.1, -2.0)])
def test_the_map_seen_through_the_simulated_scan_adds_nothing(pose: Pose2D) -> None:
    grid = walled_grid()
    lidar = Lidar(beams=360, range_max=12.0)
    scan = LaserScan(lidar.angle_min, lidar.angle_increment, 0.0, lidar.range_min,
                     lidar.range_max, lidar.scan(pose, np.zeros((0, 3)), grid), 0)
    points = scan_points(scan, STILL, np.array([pose, pose]), Mounting.of(Pose2D(0, 0, 0)))
    layer = ObstacleLayer(grid.blocked.shape, 0.05, known=grid.blocked, known_margin=0)
    assert layer.update(points).added.size == 0  # every return marks a wall's own cell
    assert layer.marked[grid.blocked].sum() > 100


def test_known_margin_leaves_out_returns_next_to_the_map() -> None:
    known = np.zeros((20, 20), dtype=bool)
    known[10, 15] = True  # a wall cell just beyond the return at x = 2.2 (column 14)
    scan = merged(beams([2.2, 3.2], [0.0, math.pi / 2]))
    near = ObstacleLayer((20, 20), 0.5, (-5.0, -5.0), known=known)  # default: 1 cell
    assert near.update(scan).added.tolist() == [[16, 10]]
    exact = ObstacleLayer((20, 20), 0.5, (-5.0, -5.0), known=known, known_margin=0)
    assert exact.update(scan).added.tolist() == [[10, 14], [16, 10]]


@settings(max_examples=60, deadline=None)
@given(st.tuples(*[st.floats(-1.0, 11.0)] * 4))
@example((1.0, 0.5, -4.304791418546802e-22, 2.0))  # ends on a grid corner, to rounding
def test_clearing_walks_exactly_the_cells_the_segment_crosses(seg: tuple) -> None:
    from lbcs_ros.perception.obstacle_layer import _trace
    u0, v0, u1, v1 = seg
    cells = np.ones((10, 10), dtype=np.bool_)
    changed = np.empty(100, dtype=np.int64)
    n = _trace(cells, u0, v0, u1, v1, False, False, changed, 0)
    assert n == int((~cells).sum())
    end = (math.floor(u1), math.floor(v1))
    # every cell a dense sampling of the segment meets is cleared, but the end's (samples
    # on a cell's edge, to rounding, belong to either side: left out)
    t = np.linspace(0.0, 1.0, 20_001)
    u, v = u0 + t * (u1 - u0), v0 + t * (v1 - v0)

    def off_edges(w: np.ndarray) -> np.ndarray:
        return np.abs(w - np.round(w)) > 1e-9

    inside = (u >= 0) & (u < 10) & (v >= 0) & (v < 10) & off_edges(u) & off_edges(v)
    met = {(int(a), int(b)) for a, b in zip(np.floor(u[inside]), np.floor(v[inside]),
                                            strict=True)} - {end}
    cleared = {(int(i), int(j)) for j, i in np.argwhere(~cells)}
    assert met <= cleared and end not in cleared
    # and every cleared cell is one the segment touches (to rounding)
    for i, j in cleared - met:
        du, dv = u1 - u0, v1 - v0
        closest = min(np.hypot(np.clip(u, i, i + 1) - u, np.clip(v, j, j + 1) - v))
        assert closest < 1e-3 + math.hypot(du, dv) / 20_000
