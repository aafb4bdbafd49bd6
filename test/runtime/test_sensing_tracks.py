# SPDX-License-Identifier: Apache-2.0
"""runtime.sensing with moving obstacles (issue 20): a disk crossing the beams is tracked
and kept out of the obstacle layer, a known disk is not tracked, and the scanned loop
avoids a disk crossing its path, the true moving disks checked with their kinds."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from conftest import SCENARIOS

from lbcs_ros.core.integration import COLUMNS, X, Y
from lbcs_ros.perception.transforms import NS, Pose2D
from lbcs_ros.runtime.scanned_run import ScanLoop, run_scanned
from lbcs_ros.runtime.sensing import MAX_LAYER_SIDE, Sensing, TrueWorld, world_layer
from lbcs_ros.scenario import load_scenario, parse_scenario

pytestmark = pytest.mark.ros_free

EXAMPLE = SCENARIOS / "example_8_2.yaml"
LIDAR = {"beams": 360, "range_max": 12.0}
# Across example 8.2's path: the robot passes (16.8, 17.2) near t = 5 s without it.
CROSSING = [{"radius": 0.8, "position": [15.8, 19.45], "velocity": [0.2, -0.45]}]


def scanned(moving: list[dict[str, object]]) -> tuple[Sensing, TrueWorld]:
    scenario = load_scenario(EXAMPLE, {"lidar": LIDAR, "moving_obstacles": moving})
    return Sensing(scenario, remember=True), TrueWorld(scenario)


def feed(sensing: Sensing, world: TrueWorld, pose: Pose2D, scans: int, period: float = 0.1
         ) -> list:
    out = []
    for k in range(scans):
        stamp = round(k * period * NS)
        sensing.add_odometry(stamp, pose)
        seen = sensing.add_scan(world.scan(pose, stamp))
        assert seen is not None
        out.append(seen)
    return out


def test_a_disk_crossing_the_beams_is_tracked_and_never_a_wall() -> None:
    moving = [{"radius": 0.6, "position": [6.0, 8.0], "velocity": [0.5, 0.0]}]
    sensing, world = scanned(moving)
    seen = feed(sensing, world, Pose2D(3.0, 2.0, 0.0), 30)
    last = seen[-1]
    assert len(last.tracks) == 1 and last.tracks_time == pytest.approx(2.9)
    x, y, r, vx, vy = last.tracks[0]
    # the fit of the side seen moves as the view turns: a few cm/s of bias
    assert vx == pytest.approx(0.5, abs=0.1) and abs(vy) < 0.1
    assert x == pytest.approx(6.0 + 0.5 * 2.9, abs=0.1) and y == pytest.approx(8.0, abs=0.1)
    assert r >= 0.6
    # not one of its cells in the layer, nor remembered: the robot knows it only as a track
    assert not len(sensing.found) and not sensing.watch.remembered.any()
    assert all(not len(s.result.added_disks) for s in seen)
    (obstacle,) = sensing.moving_obstacles(0.1)
    assert obstacle.velocity == pytest.approx((vx, vy))
    assert obstacle.radius > r  # grown by the estimate's spread


def test_a_known_disk_is_not_tracked() -> None:
    sensing, world = scanned([])
    sensing = Sensing(sensing.scenario, remember=True, tracking=True)
    seen = feed(sensing, world, Pose2D(3.0, 2.0, 0.0), 10)
    assert (world.disks.shape[0] > 0 and sensing.tracker is not None
            and sensing.tracker.clusters is not None)
    assert not sensing.tracker.clusters.objects.any()  # every return is a known cell's
    assert all(len(s.tracks) == 0 for s in seen) and not len(sensing.found)


def still_and_moving(moving: dict[str, object], remember: bool) -> tuple[Sensing, list]:
    """20 scans from the start of a still unknown disk at (6, 6) and one moving disk."""
    scenario = load_scenario(EXAMPLE, {"lidar": LIDAR, "unknown_obstacles": [[6.0, 6.0, 0.6]],
                                       "moving_obstacles": [moving]})
    sensing = Sensing(scenario, remember=remember, tracking=True)
    return sensing, feed(sensing, TrueWorld(scenario), Pose2D(3.0, 2.0, 0.0), 20)


def test_a_still_unknown_disk_goes_to_the_layer_once_its_track_has_settled() -> None:
    sensing, seen = still_and_moving(
        {"radius": 0.5, "position": [20.0, 2.0], "velocity": [0.0, 0.3]}, remember=True)
    assert not len(seen[2].result.added_disks)  # confirmed, but not yet still
    assert len(sensing.found)
    gap = np.hypot(sensing.found[:, 0] - 6.0, sensing.found[:, 1] - 6.0) - 0.6
    assert (np.abs(gap) <= sensing.found[:, 2] + 1e-9).all()  # its cells, no other


def test_the_loop_avoids_a_disk_crossing_its_path() -> None:
    scenario = load_scenario(EXAMPLE, {"lidar": LIDAR, "moving_obstacles": CROSSING})
    run = run_scanned(scenario)
    assert run.status == "reached" and run.collision is None
    assert run.world["scan"]["tracked"] > 0 and run.world["scan"]["found"] == 0
    t, x, y = (np.asarray(run[k]) for k in ("t", "x", "y"))
    gap = np.hypot(x - (15.8 + 0.2 * t), y - (19.45 - 0.45 * t)) - 0.8 - scenario.robot_radius
    assert gap.min() > 0.0
    # without it the robot's path and the disk meet: the disk is in the way
    plain = run_scanned(load_scenario(EXAMPLE, {"lidar": LIDAR}))
    t, x, y = (np.asarray(plain[k]) for k in ("t", "x", "y"))
    assert (np.hypot(x - (15.8 + 0.2 * t), y - (19.45 - 0.45 * t)) - 0.8
            - scenario.robot_radius).min() < 0.0


@pytest.mark.parametrize(("robot_moves", "disk_moves", "kind"),
                         [(True, False, False), (False, True, True), (True, True, False)])
def test_a_true_moving_disk_hit_is_named_by_who_closed_in(robot_moves: bool,
                                                          disk_moves: bool,
                                                          kind: bool) -> None:
    """`ScanLoop.true_hit` on a recorded table: the robot moving into the disk is the
    robot's (also when both close in), the disk reaching a still robot is struck."""
    v = [-1.0, 0.0] if disk_moves else [0.0, 0.0]
    r_a = load_scenario(EXAMPLE).robot_radius
    scenario = load_scenario(EXAMPLE, {"lidar": LIDAR, "moving_obstacles": [
        {"radius": 0.5, "position": [3.0 + 0.5 + r_a + 0.015, 2.0], "velocity": v}]})
    loop = ScanLoop(scenario, 0.01, "safe")
    table = np.zeros((3, len(COLUMNS)))
    step = 2.0 if robot_moves else 0.0
    table[:, X] = 3.0 + step * 0.01 * np.arange(3)
    table[:, Y] = 2.0
    hit = loop.true_hit(table, 0, 2, (table[2, X], 2.0, 0.0))
    assert hit is not None and hit[1] == len(scenario.obstacles) and hit[4] is kind
    assert loop.true_hit(table[:1], 0, 0, (3.0, 2.0, 0.0)) is None


def test_without_memory_a_confirmed_moving_track_marks_nothing_and_a_still_disk_at_once() -> None:
    """The detector's layer (not remembered): a still unknown disk is marked at its first
    scan, as without the tracker; a moving disk's cells are gone once its track is
    confirmed (held out, and the cells it marked before cleared by later beams)."""
    sensing, seen = still_and_moving(
        {"radius": 0.6, "position": [6.0, 8.5], "velocity": [0.5, 0.0]}, remember=False)
    assert len(seen[0].result.added_disks)
    assert len(seen[-1].tracks) == 1
    cells = sensing.layer.disks()
    gap = np.hypot(cells[:, 0] - 6.0, cells[:, 1] - 6.0) - 0.6
    assert len(cells) and (np.abs(gap) <= cells[:, 2] + 1e-9).all()  # the still disk's only


def test_an_unknown_wall_is_not_tracked_and_goes_to_the_layer() -> None:
    """A row of touching disks 8 m long (a wall the scenario does not list) is no thing
    (covering radius above `THING_RADIUS`): its cells are found at the first scan, kept
    (remembered), and no track is made of it."""
    wall = [[x, 8.0, 0.3] for x in np.arange(2.0, 10.01, 0.5)]
    scenario = load_scenario(EXAMPLE, {"lidar": LIDAR, "unknown_obstacles": wall,
                                       "moving_obstacles": [
                                           {"radius": 0.5, "position": [20.0, 2.0],
                                            "velocity": [0.0, 0.3]}]})
    sensing = Sensing(scenario, remember=True)
    seen = feed(sensing, TrueWorld(scenario), Pose2D(3.0, 2.0, 0.0), 6)
    assert len(seen[0].result.added_disks) > 10
    assert sensing.tracker is not None and not np.isin(
        sensing.tracker.confirmed(tentative=True).disks[:, 1].round(), [8.0]).any()
    assert all(len(s.tracks) <= 1 for s in seen)  # the moving disk's, at most


def test_a_world_of_30000_km_gets_a_coarser_layer_not_one_that_outgrows_the_memory() -> None:
    """The fuzz found it: moving_scanned with its obstacles drawn over 30,000 km asked for a
    grid of 6e8 cells a side. The layer keeps at most MAX_LAYER_SIDE (+2) cells a side."""
    path = SCENARIOS / "moving_scanned.yaml"
    data = yaml.safe_load(path.read_text())
    data["obstacles"]["random"]["area"] = [0.0, 30.0, 0.0, 3.0e7]
    layer = world_layer(parse_scenario(data))
    assert max(layer.marked.shape) <= MAX_LAYER_SIDE + 2
    small = world_layer(parse_scenario(yaml.safe_load(path.read_text())))
    assert small.resolution == pytest.approx(0.05)  # a world of 30 m keeps its cells
