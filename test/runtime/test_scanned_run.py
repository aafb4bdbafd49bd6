# SPDX-License-Identifier: Apache-2.0
"""The closed loop with the simulated scan (`runtime.scanned_run`): unknown obstacles found,
the plan replanned around them, collisions judged on the true world."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import SCENARIOS
from map_worlds import ROOM_SCENARIO, ROOT

from lbcs_ros.runtime.scanned_run import run_scanned
from lbcs_ros.scenario import load_scenario, parse_scenario
from lbcs_ros.scenario.unknown import with_unknown_obstacles
from lbcs_ros.sweep import load_spec

pytestmark = pytest.mark.ros_free

EXAMPLE = SCENARIOS / "example_9_4.yaml"
PLANNED = {"planning.enabled": True, "car.steering": "feasible", "lidar": {}}
ACROSS = [[9.0, 2.2, 1.0]]  # across the first leg of the planned path, (3, 2) -> (15.3, 2.4)


def gaps(run: object, disks: np.ndarray, radius: float) -> float:
    """The least gap between the robot's disk and `disks` over the recorded states."""
    x, y = run["x"], run["y"]  # type: ignore[index]
    return float((np.hypot(x[:, None] - disks[None, :, 0], y[:, None] - disks[None, :, 1])
                  - disks[None, :, 2] - radius).min())


def test_an_unknown_disk_across_the_path_is_found_and_driven_around() -> None:
    scenario = load_scenario(EXAMPLE, {**PLANNED, "unknown_obstacles": ACROSS})
    run = run_scanned(scenario)
    assert run.status == "reached", run.status
    scan = run.world["scan"]
    assert scan["replans"] >= 1 and scan["found"] > 0 and scan["scans"] == len(run["t"])
    assert any(r.get("cause") == "scan" for r in run.world["replans"])
    assert gaps(run, np.array(ACROSS), scenario.robot_radius) > 0.0
    assert len(scan["last_scan"]) > 0


def test_a_lidar_that_sees_less_than_the_robot_s_radius_holds_the_robot() -> None:
    """A lidar that sees no farther than 0.13 m shows no free space beyond the robot's own
    disk: the robot does not outrun its scan, so it does not move (docs/theory.md)."""
    scenario = load_scenario(EXAMPLE, {**PLANNED, "unknown_obstacles": ACROSS,
                                       "lidar": {"range_max": 0.13}})
    run = run_scanned(scenario)
    assert run.collision is None and run.status != "reached"
    assert run.world["scan"]["least_sight_speed"] == 0.0
    assert np.hypot(run["x"][-1] - run["x"][0], run["y"][-1] - run["y"][0]) < 1e-9


def test_unseen_it_is_a_collision_with_the_true_world() -> None:
    """A lidar looking back over a half circle: the plan never learns of the disk ahead
    (and the speed rule is off, the scan being short of the full circle), and the
    true-world check ends the run where the robot's disk enters it."""
    scenario = load_scenario(EXAMPLE, {**PLANNED, "unknown_obstacles": ACROSS, "lidar": {
        "field_of_view": 3.0, "mounting": [0.0, 0.0, 3.141592653589793]}})
    run = run_scanned(scenario)
    assert run.status == "collision"
    assert run.notes["unknown_obstacle"] == 0
    x, y = run["x"][-1], run["y"][-1]
    assert np.hypot(x - 9.0, y - 2.2) - 1.0 - scenario.robot_radius > 0.0  # the last state
    assert run.collision is not None and run.collision.obstacle == len(scenario.obstacles)


def test_a_target_beside_an_unknown_obstacle_is_reached() -> None:
    beside = [[25.0, 28.6, 1.0]]  # 0.09 m beyond the reach of the car's disk at the target
    scenario = load_scenario(EXAMPLE, {**PLANNED, "unknown_obstacles": beside})
    run = run_scanned(scenario)
    assert run.status == "reached", run.status
    assert gaps(run, np.array(beside), scenario.robot_radius) > 0.0


def test_without_a_lidar_it_is_the_plain_run() -> None:
    scenario = load_scenario(EXAMPLE, {"planning.enabled": True})
    assert run_scanned(scenario).csv_text() == scenario.run().csv_text()


@pytest.mark.parametrize("world", [0, 1, 2, 3, 15])
def test_paper_9_4_worlds_with_half_the_disks_unknown(world: int) -> None:
    """bench/unknown_obstacles.py's worlds 0-3 and 15 (1-2.5 s of CPU each): reached, and no
    state of the run within the reach of any true disk. World 15 timed out when the cells
    the layer cleared (beams grazing an obstacle's edge) were forgotten: its plan flipped at
    each scan that found them again (`Sensing(remember=True)`)."""
    spec = load_spec(SCENARIOS.parent / "sweeps" / "planned_9_4.yaml")
    mapping = with_unknown_obstacles(dict(spec.task(world, 0).scenario), 0.5, world)
    scenario = parse_scenario(mapping)
    assert (len(scenario.obstacles), len(scenario.unknown_obstacles)) == (8, 7)
    run = run_scanned(scenario)
    assert run.status == "reached", run.status
    true = np.vstack((scenario.obstacles, scenario.unknown_obstacles))
    assert gaps(run, true, scenario.robot_radius) > 0.0


def test_on_a_map_the_walls_are_not_found_again() -> None:
    """The test room's map with a lidar: the layer is aligned with the map, its walls known,
    so what the scan finds is the unknown disk only."""
    mapping = {**ROOM_SCENARIO, "obstacles": [], "lidar": {},
               "unknown_obstacles": [[1.6, 0.1, 0.15]]}
    scenario = parse_scenario(mapping, source=str(ROOT / "test" / "data" / "room.yaml"))
    run = run_scanned(scenario)
    assert run.status == "reached", run.status
    found = np.asarray(run.world["scan"]["found_disks"])
    assert len(found) > 0
    assert (np.hypot(found[:, 0] - 1.6, found[:, 1] - 0.1) < 0.15 + found[:, 2] + 0.05).all()
