# SPDX-License-Identifier: Apache-2.0
"""The simulator's plant: its run ends with the core's statuses, told in the core's words."""

from __future__ import annotations

from pathlib import Path

import pytest

from lbcs_ros.core.record import STATUSES, VERDICTS
from lbcs_ros.runtime.plant import Plant
from lbcs_ros.scenario import Scenario, load_scenario

pytestmark = pytest.mark.ros_free

EXAMPLE = Path(__file__).resolve().parents[2] / "config" / "scenarios" / "example_8_2.yaml"


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    return load_scenario(EXAMPLE)


def test_every_status_has_one_verdict() -> None:
    assert set(VERDICTS) == set(STATUSES)


def test_timeout_then_reached(scenario: Scenario) -> None:
    system = scenario.build_system()
    plant = Plant(system, scenario.start, 0.1, 0.2, stop_at_target=True)
    plant.step((0.0, 0.0, 0.0))
    assert plant.status() is None and plant.t == pytest.approx(0.1)
    plant.step((0.0, 0.0, 0.0))
    assert plant.status() == "timeout"
    assert plant.verdict("timeout") == VERDICTS["timeout"]
    at_target = (*scenario.target, 0.0)
    plant = Plant(system, at_target, 0.1, 10.0, stop_at_target=True)
    plant.step((0.0, 0.0, 0.0))
    assert plant.status() == "reached"
    plant = Plant(system, at_target, 0.1, 0.1, stop_at_target=False)
    plant.step((0.0, 0.0, 0.0))
    assert plant.status() == "reached"  # at t_final, in the target


def test_a_step_into_an_obstacle_is_a_collision_naming_it(scenario: Scenario) -> None:
    ox, oy, r = scenario.obstacles[0]
    gap = r + scenario.robot_radius + 0.05
    plant = Plant(scenario.build_system(), (ox - gap, oy, 0.0), 0.1, 10.0, True)
    plant.step((2.0, 0.0, 0.0))  # 0.2 m towards its centre: inside the robot's reach
    assert plant.status() == "collision"
    assert plant.verdict("collision") == f"{VERDICTS['collision']} with obstacles[0]"


def test_the_finish_is_told_in_one_line(scenario: Scenario) -> None:
    plant = Plant(scenario.build_system(), (*scenario.target, 0.0), 0.1, 10.0,
                  stop_at_target=True)
    plant.step((0.0, 0.0, 0.0))
    x, y = scenario.target
    assert plant.summary("reached") == (
        f"finished at t = 0.1 s: {VERDICTS['reached']}; pose ({x:.4f}, {y:.4f}, 0.0000), "
        f"distance {plant.system.distance_to_target(plant.state):.4f}")
    plant.hit = 3
    assert plant.collision() == "t = 0.1 s: the step entered obstacles[3]"
