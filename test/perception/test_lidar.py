# SPDX-License-Identifier: Apache-2.0
"""The simulated lidar: ranges against disks and grid cells, REP 117 readings, noise."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.perception.lidar import Grid, Lidar, rep117
from lbcs_ros.perception.transforms import Pose2D

pytestmark = pytest.mark.ros_free


def marched(origin: np.ndarray, angle: float, inside, limit: float, step: float) -> float:
    """Independent check: the first of many small steps along the beam that is inside."""
    t = np.arange(0.0, limit, step)
    pts = origin + t[:, None] * np.array([math.cos(angle), math.sin(angle)])
    hit = np.flatnonzero(inside(pts))
    return float(t[hit[0]]) if hit.size else math.inf


def test_one_disk_ahead_and_the_beam_layout() -> None:
    lidar = Lidar(beams=4, range_max=10.0)  # full circle: -pi, -pi/2, 0, pi/2
    assert lidar.angle_increment == math.pi / 2 and lidar.angle_min == -math.pi
    ranges = lidar.scan(Pose2D(0.0, 0.0, 0.0), np.array([[5.0, 0.0, 1.0]]))
    assert ranges[2] == pytest.approx(4.0) and np.isposinf(ranges[[0, 1, 3]]).all()


def test_partial_field_of_view_has_both_ends() -> None:
    lidar = Lidar(beams=3, field_of_view=math.pi)
    assert (lidar.angle_min, lidar.angle_max) == (-math.pi / 2, math.pi / 2)


def test_pose_and_mounting_place_the_laser() -> None:
    # robot at (1, 1) facing +y; laser 0.5 m ahead, turned to look back (-y in the world)
    lidar = Lidar(beams=1, field_of_view=0.1, mounting=Pose2D(0.5, 0.0, math.pi))
    ranges = lidar.scan(Pose2D(1.0, 1.0, math.pi / 2), np.array([[1.0, -3.0, 0.5]]))
    assert ranges[0] == pytest.approx(1.5 + 3.0 - 0.5)


def test_rep117_readings() -> None:
    r = rep117(np.array([0.05, 0.5, 11.9, 12.5, math.inf]), 0.12, 12.0)
    assert np.isneginf(r[0]) and r[1] == 0.5 and r[2] == 11.9
    assert np.isposinf(r[3]) and np.isposinf(r[4])
    # inside a disk: range 0, below range_min
    inside = Lidar(beams=8).scan(Pose2D(0.0, 0.0, 0.0), np.array([[0.1, 0.0, 1.0]]))
    assert np.isneginf(inside).all()


def test_noise_is_seeded_and_only_on_returns() -> None:
    lidar = Lidar(beams=90, noise_std=0.01)
    disks = np.array([[3.0, 0.0, 1.0]])
    a = lidar.scan(Pose2D(0, 0, 0), disks, rng=np.random.default_rng(7))
    b = lidar.scan(Pose2D(0, 0, 0), disks, rng=np.random.default_rng(7))
    clean = lidar.scan(Pose2D(0, 0, 0), disks)
    np.testing.assert_array_equal(a, b)
    hit = np.isfinite(clean)
    assert hit.sum() > 3 and (a[hit] != clean[hit]).all() and np.isposinf(a[~hit]).all()
    assert np.abs(a[hit] - clean[hit]).max() < 0.06


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000))
def test_disks_against_marching(seed: int) -> None:
    rng = np.random.default_rng(seed)
    disks = np.column_stack((rng.uniform(-8, 8, (6, 2)), rng.uniform(0.3, 1.5, 6)))
    origin = rng.uniform(-2, 2, 2)
    lidar = Lidar(beams=24, range_max=20.0)
    pose = Pose2D(float(origin[0]), float(origin[1]), float(rng.uniform(-3, 3)))
    got = lidar.true_ranges(pose, disks)
    angles = pose.yaw + lidar.angle_min + lidar.angle_increment * np.arange(24)

    def inside(p: np.ndarray) -> np.ndarray:
        return (np.hypot(p[:, None, 0] - disks[:, 0], p[:, None, 1] - disks[:, 1])
                <= disks[:, 2]).any(axis=1)

    for a, r in zip(angles, got, strict=True):
        want = marched(origin, a, inside, 30.0, 1e-3)
        assert (math.isinf(r) and math.isinf(want)) or abs(r - want) <= 2e-3


def box_grid() -> Grid:
    blocked = np.zeros((20, 30), dtype=bool)  # 0.1 m cells: 3 x 2 m, from (-1, -1)
    blocked[15, 5:25] = True  # a wall at y in [0.5, 0.6)
    blocked[0:20, 27] = True  # a wall at x in [1.7, 1.8)
    return Grid(blocked, 0.1, (-1.0, -1.0, 0.0))


def test_grid_walls_and_beyond_the_grid() -> None:
    lidar = Lidar(beams=4, range_max=10.0)  # -pi, -pi/2, 0, pi/2
    r = lidar.scan(Pose2D(0.0, 0.0, 0.0), np.zeros((0, 3)), box_grid())
    assert r[3] == pytest.approx(0.5) and r[2] == pytest.approx(1.7)
    assert np.isposinf(r[0]) and np.isposinf(r[1])  # leaves the grid: nothing stops it
    outside = lidar.scan(Pose2D(-3.0, 0.0, 0.0), np.zeros((0, 3)), box_grid())
    assert outside[2] == pytest.approx(4.7)  # enters the grid from outside


def test_grid_range_max_and_the_nearer_of_disks_and_cells() -> None:
    lidar = Lidar(beams=4, range_max=1.0)
    r = lidar.true_ranges(Pose2D(0.0, 0.0, 0.0), np.array([[1.2, 0.0, 0.2]]), box_grid())
    assert r[2] == pytest.approx(1.0)  # the disk at 1.0 before the wall at 1.7
    assert r[3] == pytest.approx(0.5)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000))
@example(2121)  # a ray that clips a cell's corner for less than a marching step
@example(2272)
def test_grid_against_marching(seed: int) -> None:
    rng = np.random.default_rng(seed)
    res = 0.25
    blocked = rng.random((16, 24)) < 0.08
    origin = (float(rng.uniform(-3, 0)), float(rng.uniform(-3, 0)), float(rng.uniform(-1, 1)))
    grid = Grid(blocked, res, origin)
    pose = Pose2D(float(rng.uniform(-4, 4)), float(rng.uniform(-4, 4)), 0.0)
    lidar = Lidar(beams=36, range_max=9.0)
    got = lidar.true_ranges(pose, np.zeros((0, 3)), grid)
    c, s = math.cos(origin[2]), math.sin(origin[2])

    def cells(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return ((c * (p[:, 0] - origin[0]) + s * (p[:, 1] - origin[1])) / res,
                (-s * (p[:, 0] - origin[0]) + c * (p[:, 1] - origin[1])) / res)

    def inside(p: np.ndarray) -> np.ndarray:
        u, v = cells(p)
        i, j = np.floor(u).astype(int), np.floor(v).astype(int)
        ok = (i >= 0) & (i < 24) & (j >= 0) & (j < 16)
        out = np.zeros(len(p), dtype=bool)
        out[ok] = blocked[j[ok], i[ok]]
        return out

    def on_a_blocked_cell(p: np.ndarray) -> bool:
        (u,), (v,) = cells(p[None, :])
        return any(blocked[j, i] and math.hypot(u - min(max(u, i), i + 1),
                                                v - min(max(v, j), j + 1)) < 1e-6
                   for i in range(int(u) - 2, int(u) + 2) for j in range(int(v) - 2, int(v) + 2)
                   if 0 <= i < 24 and 0 <= j < 16)

    # Marching steps of 1 mm can pass a cell's corner that the ray clips for less than a
    # step (seed 2121: 0.25 mm), so the check is one-sided: nothing blocked before the
    # range (marching), and the return lies on a blocked cell (exact).
    start = np.array([pose.x, pose.y])
    angles = lidar.angle_min + lidar.angle_increment * np.arange(36)
    for a, r in zip(angles, got, strict=True):
        want = marched(start, a, inside, 9.0, 1e-3)
        if math.isinf(r):
            assert math.isinf(want)
            continue
        assert want >= r - 2e-3
        assert on_a_blocked_cell(start + r * np.array([math.cos(a), math.sin(a)]))


def test_occupancy_values_to_blocked_cells() -> None:
    data = np.array([[-1, 0, 64, 65, 100]], dtype=np.int8)
    assert Grid.from_occupancy(data, 0.05, (0, 0, 0)).blocked.tolist() == [
        [False, False, False, True, True]]
    assert Grid.from_occupancy(data, 0.05, (0, 0, 0), unknown_blocks=True).blocked[0, 0]


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"beams": 0}, "lidar.beams"), ({"field_of_view": 7.0}, "lidar.field_of_view"),
    ({"range_max": 0.1}, "lidar.range_max"), ({"noise_std": -1.0}, "lidar.noise_std")])
def test_bad_lidar_settings_name_the_field(kwargs: dict, field: str) -> None:
    with pytest.raises(ScenarioError, match=rf"^{field}: "):
        Lidar(**kwargs)


def test_the_folders_cached_kernels_follow_all_its_sources() -> None:
    import os
    from pathlib import Path

    import lbcs_ros.perception as perception
    from lbcs_ros.core import jit
    from lbcs_ros.core.kernel_cache import STAMP, sources_digest
    folder = Path(perception.__file__).resolve().parent
    if not jit.ENABLED or os.environ.get("NUMBA_CACHE_DIR") or not os.access(folder, os.W_OK):
        pytest.skip("numba does not cache beside the sources here")
    # the kernels inline raster's functions: an edit there must discard them
    assert (folder / "__pycache__" / STAMP).read_text(encoding="ascii") == sources_digest(folder)


@pytest.mark.parametrize(("disks", "field"), [
    (np.array([[1.0, 2.0, 0.0]]), r"obstacles\[0\]"),
    (np.array([[0.0, 5.0, 1.0], [1.0, np.inf, 1.0]]), r"obstacles\[1\]"),
    (np.ones((2, 2)), "obstacles")])
def test_bad_disks_name_the_row(disks: np.ndarray, field: str) -> None:
    with pytest.raises(ScenarioError, match=rf"^{field}: "):
        Lidar().scan(Pose2D(0.0, 0.0, 0.0), disks)
