# SPDX-License-Identifier: Apache-2.0
"""The scenario keys of the simulated scan: `lidar` and `unknown_obstacles`."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from conftest import SCENARIOS

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.scenario import load_scenario, parse_scenario
from lbcs_ros.scenario.lidar import LidarSettings

pytestmark = pytest.mark.ros_free

EXAMPLE = SCENARIOS / "example_9_4.yaml"
LIDAR = {"beams": 180, "field_of_view": math.pi, "range_min": 0.2, "range_max": 8.0,
         "rate": 5.0, "noise_std": 0.01, "mounting": [0.1, 0.0, 0.0], "seed": 3}


def test_without_lidar_nothing_changes() -> None:
    scenario = load_scenario(EXAMPLE)
    assert scenario.lidar is None and scenario.unknown_obstacles.shape == (0, 3)
    mapping = scenario.to_mapping()
    assert "lidar" not in mapping and "unknown_obstacles" not in mapping
    assert "lidar" not in scenario.world() and "unknown_obstacles" not in scenario.world()


def test_the_keys_are_read_and_round_trip() -> None:
    scenario = load_scenario(EXAMPLE, {"lidar": LIDAR, "unknown_obstacles": [[10.0, 20.0, 1.0]]})
    assert scenario.lidar == LidarSettings(180, math.pi, 0.2, 8.0, 5.0, 0.01, (0.1, 0.0, 0.0), 3)
    assert scenario.lidar.period == 0.2
    sensor = scenario.lidar.sensor()
    assert (sensor.beams, sensor.range_max, sensor.mounting.x) == (180, 8.0, 0.1)
    np.testing.assert_array_equal(scenario.unknown_obstacles, [[10.0, 20.0, 1.0]])
    assert len(scenario.obstacles) == 15  # the unknown disk is not among the known ones
    again = parse_scenario(scenario.to_mapping())
    assert again.lidar == scenario.lidar
    np.testing.assert_array_equal(again.unknown_obstacles, scenario.unknown_obstacles)
    assert scenario.world()["unknown_obstacles"] == [[10.0, 20.0, 1.0]]


def test_defaults_are_the_agreed_ones() -> None:
    scenario = load_scenario(EXAMPLE, {"lidar": {}})
    assert scenario.lidar == LidarSettings()
    assert (LidarSettings().beams, LidarSettings().range_max, LidarSettings().rate) == \
        (360, 12.0, 10.0)


def test_a_found_obstacle_takes_beta() -> None:
    scenario = load_scenario(EXAMPLE, {"lidar": {}})
    assert scenario.gains.beta_found == 0.001
    listed = load_scenario(EXAMPLE, {"lidar": {}, "gains.beta": [0.001] * 14 + [0.003]})
    assert listed.gains.beta_found == 0.003  # the largest listed


@pytest.mark.parametrize(("overrides", "key", "reason"), [
    ({"unknown_obstacles": [[10.0, 20.0, 1.0]]}, "unknown_obstacles", "need a lidar"),
    ({"lidar": {}, "unknown_obstacles": [[10.0, 20.0, 0.0]]}, "unknown_obstacles[0]",
     "radius must be > 0"),
    ({"lidar": {}, "unknown_obstacles": [[3.0, 2.0, 1.0]]}, "start",
     "inside unknown_obstacles[0]"),
    ({"lidar": {}, "unknown_obstacles": [[25.0, 25.0, 1.0]]}, "target.position",
     "inside unknown_obstacles[0]"),
    ({"lidar": {"beams": 0}}, "lidar.beams", ">= 1"),
    ({"lidar": {"beams": 1.5}}, "lidar.beams", "whole number"),
    ({"lidar": {"rate": 0.0}}, "lidar.rate", "must be > 0"),
    ({"lidar": {"range_max": 0.1}}, "lidar.range_max", "> range_min"),
    ({"lidar": {"field_of_view": 7.0}}, "lidar.field_of_view", "<="),
    ({"lidar": {"noise_std": -1.0}}, "lidar.noise_std", ">= 0"),
    ({"lidar": {"mounting": [0.0, 0.0]}}, "lidar.mounting", "3 numbers"),
    ({"lidar": {"seed": -1}}, "lidar.seed", ">= 0"),
    ({"lidar": {"bems": 3}}, "lidar.bems", "did you mean 'beams'"),
    ({"lidar": 3}, "lidar", "mapping"),
])
def test_bad_values_name_the_key(overrides: dict[str, Any], key: str, reason: str) -> None:
    with pytest.raises(ScenarioError) as err:
        load_scenario(EXAMPLE, overrides)
    assert str(err.value).startswith(key + ":") and reason in str(err.value)


def test_a_lidar_without_obstacles_needs_beta() -> None:
    base = SCENARIOS / "example_6_1.yaml"
    with pytest.raises(ScenarioError) as err:
        load_scenario(base, {"lidar": {}})
    assert str(err.value).startswith("gains.beta: needed with a lidar")
    scenario = load_scenario(base, {"lidar": {}, "gains.beta": 1e-3, "gains.epsilon": 0.1})
    assert scenario.gains.beta_found == 1e-3
    assert parse_scenario(scenario.to_mapping()).gains.beta_found == 1e-3


def test_moving_obstacles_with_a_lidar_are_a_world() -> None:
    """The scanned loop tracks moving disks (issue 20): a lidar with moving obstacles is
    valid input, and both survive the round trip."""
    moving = [{"radius": 0.4, "position": [20.0, 5.0], "velocity": [0.0, 0.1]}]
    scenario = load_scenario(EXAMPLE, {"lidar": LIDAR, "moving_obstacles": moving})
    assert scenario.lidar is not None and len(scenario.moving_obstacles) == 1
    again = parse_scenario(scenario.to_mapping())
    assert again.moving_obstacles == scenario.moving_obstacles and again.lidar is not None
