# SPDX-License-Identifier: Apache-2.0
"""The scenario keys of the held-command guard and of a late command."""

from __future__ import annotations

from typing import Any

import pytest
from conftest import SCENARIOS

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.core.guard import GuardSettings
from lbcs_ros.scenario import load_scenario, parse_scenario

pytestmark = pytest.mark.ros_free

EXAMPLE = SCENARIOS / "example_9_4.yaml"


@pytest.mark.parametrize(("overrides", "key", "reason"), [
    ({"guard.margin": 0.0}, "guard.margin", "must be > 0"),
    ({"guard.latency_steps": -1.0}, "guard.latency_steps", "must be >= 0"),
    ({"guard.enabled": "yes"}, "guard.enabled", "must be true or false"),
    ({"guard.hold": 0.2}, "guard", "hold"),
    ({"integration.delay_steps": -1}, "integration.delay_steps", ">= 0"),
    ({"integration.delay_steps": 1.5}, "integration.delay_steps", ""),
])
def test_bad_values_name_the_key(overrides: dict[str, Any], key: str, reason: str) -> None:
    with pytest.raises(ScenarioError) as err:
        load_scenario(EXAMPLE, overrides)
    assert key in str(err.value) and reason in str(err.value)


def test_a_delay_outside_sampled_mode_is_refused_when_the_run_starts() -> None:
    scenario = load_scenario(EXAMPLE, {"integration.delay_steps": 1})  # --mode may follow
    with pytest.raises(ScenarioError) as err:
        scenario.run(mode="safe")
    assert str(err.value).startswith("integration.delay_steps: only with integration.mode: "
                                     "sampled")


def test_defaults_hold_two_steps_and_round_trip() -> None:
    scenario = load_scenario(EXAMPLE)
    assert scenario.guard == GuardSettings() and scenario.guard.hold(0.1) == pytest.approx(0.2)
    assert "guard" not in scenario.to_mapping()  # recordings stay as they were
    changed = load_scenario(EXAMPLE, {"guard.margin": 0.01, "guard.latency_steps": 2.0,
                                      "integration.delay_steps": 1})
    again = parse_scenario(changed.to_mapping())
    assert again.guard == GuardSettings(True, 2.0, 0.01)
    assert again.integration.delay_steps == 1


def test_one_step_late_the_robot_first_stands_then_follows_its_commands() -> None:
    on_time = load_scenario(EXAMPLE).run(mode="sampled", t_final=5.0)
    late = load_scenario(EXAMPLE, {"integration.delay_steps": 1}).run(mode="sampled",
                                                                      t_final=5.0)
    assert (late["x"][1], late["y"][1]) == (on_time["x"][0], on_time["y"][0])  # stood
    assert (late["x"][2], late["y"][2]) != (on_time["x"][0], on_time["y"][0])
