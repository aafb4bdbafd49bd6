# SPDX-License-Identifier: Apache-2.0
"""The controller's command path without DDS: law, limits, guard, target, plans, landmark age."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

from lbcs_ros.core.controllers import AccelerationLimits
from lbcs_ros.runtime.control import ControlPath, LatestLandmark, Note
from lbcs_ros.runtime.safety import ZERO_TWIST, CommandGuard, CommandLaw, CommandRamp, Watchdog
from lbcs_ros.scenario import Scenario, load_scenario

pytestmark = pytest.mark.ros_free

SCENARIOS = Path(__file__).resolve().parents[2] / "config" / "scenarios"


@pytest.fixture(scope="module", params=["example_8_2", "example_9_4"])
def scenario(request: pytest.FixtureRequest) -> Scenario:
    return load_scenario(SCENARIOS / f"{request.param}.yaml")


def limit_of(scenario: Scenario) -> float:
    return scenario.car.v_max if scenario.car is not None else 3.0


def test_commands_are_the_law_limited_then_guarded(scenario: Scenario) -> None:
    """Bit for bit what the node composed before: CommandLaw, CommandRamp, CommandGuard."""
    limited = dataclasses.replace(scenario, limits=AccelerationLimits(0.5, 1.0))
    path = ControlPath(limited, limit_of(scenario))
    law, ramp = CommandLaw(path.system), CommandRamp()
    guard = CommandGuard(path.scenario.guard, path.scenario.integration.dt)
    dt = scenario.integration.dt
    pose = scenario.start
    for k in range(20):
        sub = path.system.rule.select(pose[0], pose[1])
        out = path.command(pose, sub, k * dt, k * dt)
        control, lyapunov = law.command(pose, sub)
        expected = ramp.limited(control, k * dt, path.scenario.limits, path.system.model, dt,
                                lambda c, p=pose: guard.scaled(path.system, p, c))
        assert out.twist == law.body_twist(expected, pose[2])
        assert out.lyapunov == lyapunov and out.guard_scale == guard.scale
        assert out.notes == [] and out.stalled is None
        pose = (pose[0] + 0.01, pose[1], pose[2])


def test_the_first_command_is_limited_from_rest(scenario: Scenario) -> None:
    accel = 0.1
    path = ControlPath(dataclasses.replace(scenario, limits=AccelerationLimits(accel, 0.0)),
                       limit_of(scenario))
    pose = scenario.start
    out = path.command(pose, path.system.rule.select(pose[0], pose[1]), 0.0, 0.0)
    assert math.hypot(out.twist[0], out.twist[1]) <= accel * scenario.integration.dt + 1e-12


def test_zero_is_unlimited_and_unguarded(scenario: Scenario) -> None:
    path = ControlPath(scenario, limit_of(scenario))
    path.guard.scale = 0.5
    out = path.zero()
    assert out.twist == ZERO_TWIST and out.lyapunov is None and out.guard_scale == 1.0
    assert path.ramp.time is None


def test_no_finite_command_is_zero_said_throttled(scenario: Scenario) -> None:
    path = ControlPath(scenario, limit_of(scenario))
    pose = (1e200, 1e200, 0.0)
    out = path.command(pose, path.system.rule.select(0.0, 0.0), 0.0, 0.0)
    assert out.twist == ZERO_TWIST and out.lyapunov is None
    assert len(out.notes) == 1 and out.notes[0].level == "warning" and out.notes[0].throttled
    assert "no finite command" in out.notes[0].text


def test_the_target_is_said_once_and_its_command_is_not_limited(scenario: Scenario) -> None:
    path = ControlPath(dataclasses.replace(scenario, limits=AccelerationLimits(1e-3, 1e-3)),
                       limit_of(scenario))
    pose = (*scenario.target, 0.0)
    sub = path.system.rule.select(pose[0], pose[1])
    first = path.command(pose, sub, 0.0, 0.0)
    again = path.command(pose, sub, 0.1, 0.1)
    assert [n.text.split(" at ")[0] for n in first.notes] == ["target reached"]
    assert again.notes == [] and path.arrived
    control, _ = CommandLaw(path.system).command(pose, sub)
    assert first.twist == CommandLaw(path.system).body_twist(control, pose[2])
    assert first.guard_scale == 1.0 and path.ramp.time is None
    path.restart()
    assert not path.arrived


def test_a_new_plan_is_said_and_restarts_the_watch(scenario: Scenario) -> None:
    path = ControlPath(scenario, limit_of(scenario))
    assert path.follow(0, path.system) is None
    path.arrived = True
    system = path.plan_system(None)
    note = path.follow(5_000_000_000, system)
    assert note is not None and note.text.startswith("following the plan of t = 5.000 s")
    assert not path.arrived and path.system is system and path.plan_ident == 5_000_000_000


def test_the_speed_limit_reaches_the_car_and_every_plan(scenario: Scenario) -> None:
    path = ControlPath(scenario, 0.25)
    assert path.system.v_max == 0.25
    path.rebuild(scenario, 0.5)
    assert path.system.v_max == 0.5 and path.plans.systems[0].v_max == 0.5
    if scenario.car is not None:
        assert path.scenario.car is not None and path.scenario.car.v_max == 0.5


def test_latest_landmark_waits_then_ages(scenario: Scenario) -> None:
    clock = [0.0, 0.0]
    latest = LatestLandmark(Watchdog(0.5), lambda: (clock[0], clock[1]))
    assert latest.usable() == (None, [Note("info",
                                           "waiting for action_landmark; commanding zero")])
    assert latest.usable() == (None, [])  # said once
    sub = ControlPath(scenario, limit_of(scenario)).system.rule.select(0.0, 0.0)
    assert latest.heard(sub) is None
    assert latest.usable() == (sub, [])
    clock[:] = [1.0, 1.0]
    stale, notes = latest.usable()
    assert stale is None and len(notes) == 1 and "none for 1.00 s" in notes[0].text
    assert latest.usable() == (None, [])  # stale, said once
    assert latest.heard(sub) == Note("info", "action_landmark: receiving again")
    assert latest.usable() == (sub, [])
