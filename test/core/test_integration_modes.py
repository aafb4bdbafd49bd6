# SPDX-License-Identifier: Apache-2.0
"""Integration modes: collisions in paper mode, none in safe mode, the car's re-timed path."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from lbcs_ros.core import simulate
from lbcs_ros.core.controllers import kappa
from lbcs_ros.core.integration import plant_step, segment_hits_obstacle, system_step
from lbcs_ros.scenario import load_scenario, parse_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "config" / "scenarios"


def world_8_2(seed: int) -> dict:
    return {
        "model": "point_mass", "rule": "detection", "start": [3.0, 2.0, 0.0],
        "target": {"position": [25.0, 25.0], "radius": 0.5}, "robot_radius": 0.5,
        "landmarks": {"random": {"count": 40, "seed": seed, "area": [0, 30, 0, 30],
                                 "radius": 0.3}},
        "obstacles": {"random": {"count": 15, "seed": 1000 + seed, "area": [0, 30, 0, 30],
                                 "radius": [0.5, 1.5]}},
        "detection": {"range": 5.0, "half_angle": math.pi / 4},
        "gains": {"mu": 1, "varphi": 1, "lambda": 0.1, "gamma": 0.05, "beta": 0.005,
                  "epsilon": 0.1},
        "integration": {"mode": "paper", "dt": 0.1, "t_final": 200.0},
    }


@pytest.mark.parametrize("seed", range(8))
def test_paper_mode_at_dt_0_1_reaches_or_reports_its_collision(seed: int) -> None:
    scenario = parse_scenario(world_8_2(seed))
    run = scenario.run(mode="paper")
    assert run.status in ("reached", "collision", "timeout")
    if run.status == "collision":
        c = run.collision
        assert c is not None and 0 <= c.obstacle < len(scenario.obstacles)
        o = scenario.obstacles[c.obstacle]
        assert c.t == pytest.approx(run["t"][-1] + 0.1)
        # The reported step really does enter that obstacle.
        last = (run["x"][-1], run["y"][-1], 0.0)
        assert segment_hits_obstacle(scenario.build_system(), last, (c.x, c.y, 0.0)) >= 0
        assert math.dist((c.x, c.y), o[:2]) > 0  # a position, not a placeholder
    else:
        assert np.all(run["clearance"] > 0.0)


@pytest.mark.parametrize("seed", range(8))
def test_safe_mode_at_dt_0_1_never_collides(seed: int) -> None:
    run = parse_scenario(world_8_2(seed)).run(mode="safe")
    assert run.status != "collision"
    assert np.all(run["clearance"] > 0.0)


def test_example_8_2_paper_mode_dt_0_1() -> None:
    scenario = load_scenario(SCENARIOS / "example_8_2.yaml", {"integration.dt": 0.1})
    paper, safe = scenario.run(mode="paper"), scenario.run(mode="safe")
    assert paper.status in ("reached", "collision")
    assert safe.status == "reached" and np.all(safe["clearance"] > 0)


def test_a_known_collision_is_reported_not_continued() -> None:
    """Example 7.2's thin barrier (beta = 1e-8): one paper-mode RK4 step enters an obstacle."""
    scenario = load_scenario(SCENARIOS / "example_7_2.yaml")
    run = scenario.run(mode="paper")
    assert run.status == "collision" and run.collision is not None
    assert run["t"][-1] < 350.0
    assert scenario.run(mode="safe").status == "reached"


def test_segment_through_an_obstacle_is_a_collision_even_if_both_ends_are_outside() -> None:
    scenario = parse_scenario({
        "model": "point_mass", "rule": "hierarchical", "start": [0, 0, 0],
        "target": {"position": [10, 0], "radius": 0.5}, "robot_radius": 0.1,
        "obstacles": [[5.0, 0.0, 1.0]],
        "gains": {"alpha": 1.0, "gamma": 1.0, "beta": 0.01, "epsilon": 0.1},
        "integration": {"dt": 0.1, "t_final": 1.0}})
    system = scenario.build_system()
    assert segment_hits_obstacle(system, (3.0, 0.0, 0.0), (7.0, 0.0, 0.0)) == 0
    assert segment_hits_obstacle(system, (3.0, 2.0, 0.0), (7.0, 2.0, 0.0)) == -1


def retiming_world(model: str) -> dict:
    world = {
        "model": model, "rule": "hierarchical", "start": [0.0, 0.0, 2.5],
        "target": {"position": [4.0, 3.0], "radius": 0.01},
        "obstacles": [[2.0, 1.0, 0.4]],
        "gains": {"mu": 1.0, "varphi": 1.0, "alpha": 0.1, "gamma": 0.5, "beta": 0.01,
                  "epsilon": 0.1},
        "integration": {"mode": "paper", "dt": 0.01, "t_final": 1.0},
    }
    if model == "car":
        world["car"] = {"eta": 4.0, "l": 2.0, "clearance": 0.2, "v_max": 1.0, "chi": 1.0}
        world["robot_radius"] = 0.2
    else:
        world["robot_radius"] = 0.2
    return world


def test_car_centre_path_is_the_point_mass_path_retimed_by_kappa() -> None:
    """(44): the car's centre follows the point mass's gradient flow at speed kappa.

    Integrate the car in t; integrate the point mass (mu = varphi = 1) in its own time
    tau = int kappa dt; the centre at t must be the point mass at tau(t).
    """
    car = parse_scenario(retiming_world("car")).build_system()
    pm = parse_scenario(retiming_world("point_mass")).build_system()
    sub = car.select((0.0, 0.0, 0.0))  # no landmarks: one subsystem throughout
    chi, v_max = 1.0, 1.0

    def kappa_at(s):
        return kappa(*car.field.gradient(s[0], s[1], sub), v_max, chi)

    state = pm_state = (0.0, 0.0, 2.5)
    tau, dt, worst = 0.0, 0.005, 0.0
    for _ in range(2000):
        new = system_step(car, state, sub, dt)
        # d tau = kappa dt along the car's step (Simpson's rule on the RK4 path).
        mid = system_step(car, state, sub, dt / 2)
        dtau = dt / 6 * (kappa_at(state) + 4 * kappa_at(mid) + kappa_at(new))
        pm_state = system_step(pm, pm_state, sub, dtau)
        state, tau = new, tau + dtau
        worst = max(worst, math.dist(state[:2], pm_state[:2]))
    assert tau > 2.0
    assert math.dist(state[:2], (0.0, 0.0)) > 1.0  # it went somewhere
    assert worst < 1e-6


def test_sampled_mode_holds_the_command_through_the_step() -> None:
    scenario = load_scenario(SCENARIOS / "example_9_4.yaml")
    system = scenario.build_system()
    run = scenario.run(mode="sampled", t_final=0.1)
    v, w = run["v"][0], run["w"][0]
    # With v, w held, theta advances by exactly w dt, as the simulator node's step does.
    assert run["theta"][1] == pytest.approx(scenario.start[2] + w * 0.1, abs=1e-12)
    assert plant_step(system, scenario.start, (v, 0.0, w), 0.1) == (
        run["x"][1], run["y"][1], run["theta"][1])


def test_simulate_stops_at_t_final_and_at_target() -> None:
    scenario = load_scenario(SCENARIOS / "example_9_2.yaml")
    short = scenario.run(t_final=5.0)
    assert short.status == "timeout" and len(short) == 51 and short["t"][-1] == pytest.approx(5.0)
    full = simulate(scenario.build_system(), scenario.start, 0.1, 200.0, "safe")
    assert full.status == "reached" and full["t"][-1] < 200.0
