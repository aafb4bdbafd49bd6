# SPDX-License-Identifier: Apache-2.0
"""The paper's six examples, as shipped in config/scenarios/, in safe mode."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lbcs_ros.core import Run
from lbcs_ros.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "config" / "scenarios"
EXAMPLES = ["example_6_1", "example_7_2", "example_8_2", "example_9_2", "example_9_3",
            "example_9_4"]


@pytest.fixture(scope="module", params=EXAMPLES)
def safe_run(request: pytest.FixtureRequest) -> tuple[str, Run]:
    scenario = load_scenario(SCENARIOS / f"{request.param}.yaml")
    return request.param, scenario.run(mode="safe")


def test_every_example_has_a_scenario_file() -> None:
    assert sorted(p.stem for p in SCENARIOS.glob("example_*.yaml")) == EXAMPLES


def test_reaches_the_target(safe_run: tuple[str, Run]) -> None:
    name, run = safe_run
    assert run.status == "reached", f"{name}: {run.summary()}"


def test_lyapunov_never_increases_while_one_subsystem_is_active(safe_run: tuple[str, Run]) -> None:
    _, run = safe_run
    lyap, sub = run["lyapunov"], run["subsystem"]
    same = sub[1:] == sub[:-1]
    rise = np.diff(lyap)[same]
    tolerance = 1e-9 * np.abs(lyap[:-1][same]) + 1e-15
    assert np.all(rise <= tolerance), f"largest rise {np.max(rise - tolerance):.3g}"
    assert same.sum() > 0.9 * len(same)


def test_clearance_stays_positive(safe_run: tuple[str, Run]) -> None:
    _, run = safe_run
    assert np.all(run["clearance"] > 0.0)


@pytest.mark.parametrize("name", [e for e in EXAMPLES if e.startswith("example_9")])
def test_car_speed_within_v_max(name: str) -> None:
    scenario = load_scenario(SCENARIOS / f"{name}.yaml")
    assert scenario.car is not None
    run = scenario.run(mode="safe")
    assert np.all(np.abs(run["v"]) <= scenario.car.v_max * (1 + 1e-12))
    assert np.all(np.isfinite(run["steering_angle"]))


def test_example_6_1_switches_through_every_landmark_in_order() -> None:
    run = load_scenario(SCENARIOS / "example_6_1.yaml").run()
    record = run.switching_record()
    assert list(record) == [1, 2, 3, 4]
    assert all(len(spans) == 1 for spans in record.values())
    assert record[1][0][0] == 0.0 and record[4][0][1] == pytest.approx(5000.0)
