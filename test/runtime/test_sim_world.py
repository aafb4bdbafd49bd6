# SPDX-License-Identifier: Apache-2.0
"""The simulator's world: map -> odom and the true pose, the laser swept over the plant's
motion (stamps, beam times, seeded noise), collisions with unknown obstacles and at the
true pose."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from lbcs_ros.core.integration import plant_step
from lbcs_ros.perception.lidar import Lidar
from lbcs_ros.perception.transforms import Pose2D
from lbcs_ros.runtime.plant import Plant
from lbcs_ros.runtime.sim_world import (
    MapOdom,
    SimulatedLaser,
    SimWorld,
    hidden_field,
    time_increment,
)
from lbcs_ros.scenario import Scenario, load_scenario
from lbcs_ros.scenario.lidar import LidarSettings

pytestmark = pytest.mark.ros_free

EXAMPLE = Path(__file__).resolve().parents[2] / "config" / "scenarios" / "example_8_2.yaml"
WALL = np.array([[3.0, 0.0, 1.0], [-2.0, 1.0, 0.5]])


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    return load_scenario(EXAMPLE)


def test_map_odom_moves_with_its_drift_and_places_the_robot() -> None:
    frames = MapOdom(Pose2D(1.0, 2.0, math.pi / 2), (0.1, 0.0, 0.2))
    assert frames.moving and not frames.identity and MapOdom().identity
    at = frames.at(2.0)
    assert (at.x, at.y, at.yaw) == pytest.approx((1.2, 2.0, math.pi / 2 + 0.4))
    # odom pose (1, 0, 0) seen from map at t = 0: rotated a quarter turn, then shifted
    true = frames.true_pose(0.0, (1.0, 0.0, 0.0))
    assert (true.x, true.y, true.yaw) == pytest.approx((1.0, 3.0, math.pi / 2))


def test_beam_times_of_a_full_circle_and_a_partial_one() -> None:
    full = LidarSettings(beams=360, rate=10.0)
    assert time_increment(full) == pytest.approx(0.1 / 360)
    half = LidarSettings(beams=181, field_of_view=math.pi, rate=5.0)
    # the laser turns 2 pi per scan: a half circle of beams takes half the scan time
    assert time_increment(half) * 180 == pytest.approx(0.1)


def test_a_still_robot_scans_what_the_lidar_sees_from_its_pose(scenario: Scenario) -> None:
    system = scenario.build_system()
    lidar = Lidar(beams=90, range_max=8.0)
    laser = SimulatedLaser(LidarSettings(beams=90, range_max=8.0, rate=10.0), WALL)
    scans = []
    for k in range(5):  # dt 0.05: a scan every 2 steps, stamped at its first beam
        scans += laser.advance(system, k * 0.05, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.05)
    assert [s.stamp for s in scans] == pytest.approx([0.0, 0.1])
    want = lidar.scan(Pose2D(0.0, 0.0, 0.0), WALL)
    for s in scans:
        np.testing.assert_array_equal(s.ranges, want)
    assert np.isclose(want, 2.0).any()  # the wall's near side, 2 m ahead


def test_each_beam_is_taken_from_the_pose_at_its_time(scenario: Scenario) -> None:
    """A robot driving at 1 m/s: beam i from the plant's pose at t_i = i * time_increment
    (the held command integrated for t_i), not from the pose at the stamp."""
    system = scenario.build_system()
    lidar = Lidar(beams=8, range_max=20.0)
    settings = LidarSettings(beams=8, range_max=20.0, rate=2.0)  # 0.5 s: the robot moves 0.5 m
    laser = SimulatedLaser(settings, WALL)
    twist = (1.0, 0.0, 0.0)
    state, scans = (0.0, 0.0, 0.0), []
    for k in range(10):
        scans += laser.advance(system, k * 0.1, state, twist, 0.1)
        state = plant_step(system, state, twist, 0.1)
    first = scans[0]
    assert first.stamp == 0.0
    for i in range(8):
        t = i * time_increment(settings)
        k = math.floor(t / 0.1 + 1e-12)
        at = (0.0, 0.0, 0.0)
        for _ in range(k):
            at = plant_step(system, at, twist, 0.1)
        if t - k * 0.1 > 0.0:
            at = plant_step(system, at, twist, t - k * 0.1)
        assert first.ranges[i] == lidar.scan(Pose2D(*at), WALL)[i]
    ahead = 4  # beam 4 looks along x at the wall: from x = 0.25 at its time, not from 0
    assert first.ranges[ahead] == pytest.approx(2.0 - 4 * time_increment(settings))


def test_the_noise_is_seeded_and_a_lockstep_scan_repeats(scenario: Scenario) -> None:
    system = scenario.build_system()

    def run(seed: int) -> list[np.ndarray]:
        laser = SimulatedLaser(LidarSettings(beams=60, noise_std=0.05, seed=seed), WALL)
        out = []
        for k in range(8):
            out += [s.ranges for s in laser.advance(system, k * 0.05, (0.0, 0.0, 0.1),
                                                    (0.3, 0.0, 0.2), 0.05)]
        return out

    a, b, c = run(1), run(1), run(2)
    assert len(a) == 4
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[0], c[0])
    assert not np.array_equal(a[0], a[1])  # scan by scan, not one draw repeated


def test_a_new_rate_starts_on_its_own_grid_of_times(scenario: Scenario) -> None:
    system = scenario.build_system()
    laser = SimulatedLaser(LidarSettings(beams=10, rate=10.0), WALL)
    laser.advance(system, 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.05)
    laser.configure(LidarSettings(beams=10, rate=4.0), 0.05)
    scans = []
    for k in range(1, 16):  # to 0.8 s: the scan of 0.5 s ends at 0.725 s
        scans += laser.advance(system, k * 0.05, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.05)
    assert [s.stamp for s in scans] == pytest.approx([0.25, 0.5])


def test_a_step_into_an_unknown_obstacle_is_a_collision_naming_it(scenario: Scenario
                                                                  ) -> None:
    ox, oy, r = scenario.obstacles[0]
    gap = r + scenario.robot_radius + 0.05
    start = (ox - gap, oy + 5.0, 0.0)
    unknown = np.array([[ox, oy + 5.0, r]])
    world = SimWorld(MapOdom(), hidden_field(unknown, scenario.robot_radius))
    plant = Plant(scenario.build_system(), start, 0.1, 10.0, True, world)
    plant.step((2.0, 0.0, 0.0))
    assert plant.status() == "collision"
    assert plant.collision() == "t = 0.1 s: the step entered unknown_obstacles[0]"
    blind = Plant(scenario.build_system(), start, 0.1, 10.0, True)
    blind.step((2.0, 0.0, 0.0))
    assert blind.status() is None  # the planner's world has no such obstacle


def test_a_collision_is_judged_at_the_true_pose(scenario: Scenario) -> None:
    """With map -> odom shifted by the obstacle's offset, the same odom motion that misses
    obstacles[0] in odom enters it in map."""
    ox, oy, r = scenario.obstacles[0]
    gap = r + scenario.robot_radius + 0.05
    start = (ox - gap, oy + 5.0, 0.0)
    shifted = SimWorld(MapOdom(Pose2D(0.0, -5.0, 0.0)))
    plant = Plant(scenario.build_system(), start, 0.1, 10.0, True, shifted)
    plant.step((2.0, 0.0, 0.0))
    assert plant.status() == "collision" and plant.hit_name == "obstacles[0]"
    trivial = Plant(scenario.build_system(), start, 0.1, 10.0, True, SimWorld(MapOdom()))
    assert trivial.world is None  # the identity and no unknown obstacles: the plain check
