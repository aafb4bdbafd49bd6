# SPDX-License-Identifier: Apache-2.0
"""The scanned loop against moving disks seen only through the scan (issue 20, acceptance
2): the robot does not outrun its scan, a partial view's radius is no velocity, and a run
stopped at a track's predicted disk is "blocked", not a collision. Worlds of the
acceptance sweep (bench/moving_obstacles.py's spec) that failed before each fix."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from lbcs_ros.runtime.scanned_run import run_scanned
from lbcs_ros.scenario import parse_scenario

pytestmark = pytest.mark.ros_free

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "bench"))
from moving_obstacles import spec_of  # noqa: E402


def world(index: int, v_max: float = 0.0) -> Any:
    spec = spec_of("escape_8_2", True, 1000, sensed=True, v_max=v_max)
    task = spec.task(index, 0)
    return parse_scenario(task.scenario, source=task.source)


@pytest.mark.parametrize("index", [195, 202])
def test_the_paper_s_point_mass_does_not_outrun_its_scan(index: int) -> None:
    # without the bound it covered 5-11 m in one 0.1 s scan period, round a still disk
    # into space the last scan had not shown, and hit a moving disk there
    scenario = world(index)
    run = run_scanned(scenario)
    assert run.collision is None and run.status == "reached", (run.status, run.collision)
    scan = run.world["scan"]
    assert scan["least_sight_speed"] is not None
    steps = round(scenario.lidar.period / scenario.integration.dt)
    step = np.hypot(np.diff(run["x"]), np.diff(run["y"]))
    per_period = np.convolve(step, np.ones(steps), mode="valid")
    # a scan shows at most range_max free: the robot's travel in one period stays inside
    assert 0.0 < per_period.max() <= scenario.lidar.range_max - scenario.robot_radius


def test_a_disk_seen_small_then_whole_is_no_velocity_away_from_the_robot() -> None:
    # v_max 10: the fit grew as the disk came into view, the centre ran away from the
    # laser, the track read 3 m/s away and its predicted disk left the robot to the true one
    run = run_scanned(world(912, 10.0))
    assert run.collision is None and run.status == "reached", (run.status, run.collision)


def test_a_track_s_predicted_disk_that_reaches_the_robot_is_blocked_not_a_collision() -> None:
    run = run_scanned(world(30, 10.0))
    assert run.status == "blocked" and run.collision is not None
    assert run.collision.kind == "blocked" and "track" in run.notes
    s = run.summary()
    assert (s["collisions_robot"], s["collisions_struck"], s["blocked"]) == (0, 0, 1)
