# SPDX-License-Identifier: Apache-2.0
"""Planned landmarks: the path rule, the planning section, replans, `lbcs simulate --plan`."""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from lbcs_ros.cli.main import main
from lbcs_ros.core import ScenarioError, UnreachableError
from lbcs_ros.core.potentials import LyapunovField, Subsystem
from lbcs_ros.planning.landmarks import (
    PathRule,
    locate_minimiser,
    minimiser_offset_estimate,
    place_landmarks,
    plan_scenario,
    turning_radii,
)
from lbcs_ros.planning.paths import PlannedPath, plan_path
from lbcs_ros.scenario import load_scenario, parse_scenario
from lbcs_ros.sweep import load_spec
from lbcs_ros.viz.loading import read_csv

SCENARIOS = Path(__file__).resolve().parents[2] / "config" / "scenarios"
SWEEPS = SCENARIOS.parent / "sweeps"
EXAMPLES = ("example_6_1", "example_7_2", "example_8_2", "example_9_2", "example_9_3",
            "example_9_4")


def lp_rises(run, rel: float = 1e-12) -> list[tuple[float, int, float]]:
    """(t, p, rise) wherever L_p rose within an active interval of subsystem p."""
    p = run["subsystem"]
    lyap = run["lyapunov"]
    same = p[1:] == p[:-1]
    rise = np.diff(lyap)
    bad = np.flatnonzero(same & (rise > rel * np.abs(lyap[:-1])))
    return [(float(run["t"][i + 1]), int(p[i]), float(rise[i])) for i in bad]


def point_mass_world(**extra):
    data = {
        "model": "point_mass", "rule": "hierarchical", "start": [0.0, 0.0, 0.0],
        "target": {"position": [20.0, 0.0], "radius": 0.5}, "robot_radius": 0.5,
        "landmarks": [], "obstacles": [[10.0, -3.0, 1.8], [10.0, 0.0, 1.8], [10.0, 3.0, 1.8]],
        "gains": {"alpha": 0.05, "gamma": 0.05, "beta": 0.005, "epsilon": 0.1},
        "integration": {"mode": "safe", "dt": 0.05, "t_final": 200.0},
    }
    data.update(extra)
    return data


def test_path_rule_advances_within_capture_only_and_never_back():
    rule = PathRule((0.0, 0.0), np.array([[2.0, 0.0], [2.0, 2.0]]), (0.0, 2.0),
                    [0.1, 0.2, 0.3], capture=0.5)
    assert rule.select(0.0, 0.0).landmark == 0
    assert rule.select(1.6, 0.0).landmark == 1  # within 0.5 of landmark 0
    assert rule.select(1.6, 0.0).landmark == 1  # idempotent
    assert rule.select(0.0, 0.0).landmark == 1  # never back
    sub = rule.select(2.0, 1.9)
    assert (sub.landmark, sub.p, sub.alpha, sub.xl, sub.yl) == (2, 3, 0.3, 0.0, 2.0)
    assert rule.subsystem_of(1).alpha == 0.2
    rule.reset()
    assert rule.index == 0


def test_path_rule_order_is_the_path_not_the_distance_from_the_start():
    # The path turns back: landmark 1 is nearer the start than landmark 0 (rule (12) would
    # take it first).
    rule = PathRule((0.0, 0.0), np.array([[4.0, 0.0], [1.0, 3.0]]), (0.0, 6.0),
                    [0.1, 0.1, 0.1], capture=0.5)
    assert rule.select(0.5, 0.5).landmark == 0


def test_path_rule_resumes_from_the_position_or_the_index():
    landmarks = np.array([[2.0, 0.0], [4.0, 0.0], [6.0, 0.0]])
    rule = PathRule((0.0, 0.0), landmarks, (8.0, 0.0), [0.1] * 4, capture=0.5)
    assert rule.resume(3.0, 0.3) == 1  # driving from landmark 0 to 1
    assert rule.resume(5.8, 0.0) == 3  # within capture of landmark 2: the target
    assert rule.resume(index=2) == 2
    with pytest.raises(ValueError, match="index"):
        rule.resume(index=9)


def test_plan_scenario_keeps_the_world_and_replaces_landmarks_and_rule():
    base = load_scenario(SCENARIOS / "example_9_4.yaml")
    planned = plan_scenario(base)
    assert planned.rule == "planned" and base.rule == "detection"
    assert planned.plan is not None and base.plan is None
    np.testing.assert_array_equal(planned.obstacles, base.obstacles)
    assert planned.start == base.start and planned.target == base.target
    n = len(planned.landmarks)
    assert n > 5 and len(planned.gains.alpha) == n + 1
    assert min(planned.gains.alpha) >= base.gains.lam
    # Landmarks in path order, `spacing` apart along the path.
    gaps = np.hypot(*np.diff(planned.landmarks[:, :2], axis=0).T)
    assert np.all(gaps <= planned.planning.spacing + 1e-9)
    assert planned.landmark_plan.violations == ()
    # Another start and target (a goal at run time).
    moved = plan_scenario(planned, start=(25.0, 25.0, 1.0), target=(3.0, 2.0))
    assert moved.start == (25.0, 25.0, 1.0) and moved.target == (3.0, 2.0)
    assert np.allclose(moved.plan.vertices[0], [25.0, 25.0])
    system = moved.build_system()
    assert isinstance(system.rule, PathRule) and system.rule.capture == 0.5
    assert tuple(system.rule.positions[-1]) == (3.0, 2.0)


def test_a_goal_inside_an_obstacle_or_enclosed_is_refused_with_the_field():
    planned = load_scenario(SCENARIOS / "example_8_2.yaml", {"planning.enabled": True})
    ox, oy, _ = planned.obstacles[0]
    with pytest.raises(ScenarioError, match=r"^target: inside obstacles\[0\]"):
        plan_scenario(planned, target=(ox, oy))
    t0 = time.perf_counter()
    with pytest.raises(UnreachableError) as err:
        load_scenario(SCENARIOS / "enclosed_target.yaml")
    assert time.perf_counter() - t0 < 1.0  # generous: the planner's own bench measures it
    assert err.value.field == "target"
    assert str(err.value).startswith("target: unreachable: the target is enclosed")
    assert "\n" not in str(err.value)
    # A robot inside the ring: the start is named.
    with pytest.raises(UnreachableError, match=r"^start: unreachable: the start is enclosed"):
        load_scenario(SCENARIOS / "enclosed_target.yaml",
                      {"start": [20.0, 0.0, 0.0], "target.position": [0.0, 0.0]})


@pytest.mark.parametrize(("key", "value", "message"), [
    ("planning.capture", 0.0, "planning.capture: must be > 0"),
    ("planning.spacing", -1.0, "planning.spacing: must be > 0"),
    ("planning.margin", "wide", "planning.margin: must be a number"),
    ("planning.replan", 1.5, "planning.replan: must be a whole number >= 0"),
    ("planning.enabled", "yes", "planning.enabled: must be true or false"),
    ("planning.capure", 1.0, "planning.capure: unknown key (did you mean 'capture'?)"),
])
def test_planning_section_errors_name_the_field(key, value, message):
    with pytest.raises(ScenarioError) as err:
        parse_scenario(point_mass_world(), {key: value})
    assert str(err.value).startswith(message)


def test_planning_and_escape_exclude_each_other():
    with pytest.raises(ScenarioError, match=r"^escape\.enabled: not with planning\.enabled"):
        parse_scenario(point_mass_world(), {"planning.enabled": True, "escape.enabled": True})


def test_a_planned_scenario_round_trips_through_its_mapping():
    planned = parse_scenario(point_mass_world(), {"planning.enabled": True})
    again = parse_scenario(planned.to_mapping())
    np.testing.assert_array_equal(again.landmarks, planned.landmarks)
    assert again.gains.alpha == planned.gains.alpha and again.rule == "planned"


def test_the_minimiser_offset_estimate_matches_the_located_minimiser():
    # Without obstacles: delta = gamma D / (alpha (D^2/2 + eps^2) + gamma), first order.
    field = LyapunovField((10.0, 0.0), 0.05, 0.1, np.zeros((0, 2)), np.zeros(0), np.zeros(0),
                          0.5)
    for d, alpha in ((8.0, 0.05), (3.0, 0.5), (5.0, 0.2)):
        xl = 10.0 - d
        est = minimiser_offset_estimate(field, xl, 0.0, alpha)
        assert est == pytest.approx(0.05 * d / (alpha * (d * d / 2 + 0.01) + 0.05))
        mx, my = locate_minimiser(field, Subsystem(1, 0, alpha, xl, 0.0), 0.1, 1e-9)
        assert my == pytest.approx(0.0, abs=1e-9) and xl < mx < 10.0  # towards the target
        assert mx - xl == pytest.approx(est, rel=0.15)
    # With alpha D^2 / 2 not large against gamma there is no minimum near the landmark: the
    # cubic of the module doc has one root, next to the target, and the descent goes there.
    mx, my = locate_minimiser(field, Subsystem(1, 0, 0.05, 7.0, 0.0), 0.1, 1e-9)
    assert math.hypot(mx - 10.0, my) < 0.1


def test_a_stall_replans_from_where_the_robot_stands(tmp_path):
    # One hand-placed landmark straight behind the wall (rule planned): the robot stalls in
    # front of the wall, replans round it and arrives.
    world = point_mass_world(rule="planned", landmarks=[[14.0, 0.0, 0.5]],
                             gains={"alpha": [0.05, 0.05], "gamma": 0.05, "beta": 0.005,
                                    "epsilon": 0.1},
                             planning={"replan": 2})
    scenario = parse_scenario(world)
    run = scenario.run()
    assert run.status == "reached"
    replans = run.notes["replans"]
    assert len(replans) == 1 and replans[0]["at"][0] < 10.0
    assert run.summary()["replans"] == 1
    assert run.world["replans"][0]["first_p"] == 3  # the first plan was p = 1, 2
    assert np.all(np.diff(run["subsystem"]) >= 0)
    out = tmp_path / "run.csv"
    out.write_text(run.csv_text())
    assert read_csv(out).world["replans"][0]["length"] > 0
    # Without replans the stall stands.
    stalled = parse_scenario(world, {"planning.replan": 0}).run()
    assert stalled.status == "stalled" and "replans" in stalled.notes


@pytest.mark.parametrize("name", EXAMPLES)
def test_under_the_path_rule_lp_never_rises_in_paper_mode(name):
    scenario = load_scenario(SCENARIOS / f"{name}.yaml", {"planning.enabled": True})
    run = scenario.run(mode="paper")
    assert run.status == "reached"
    assert lp_rises(run) == []


@pytest.mark.parametrize("steering", ["paper", "feasible"])
def test_the_car_follows_planned_landmarks_with_both_steering_laws(steering):
    scenario = load_scenario(SCENARIOS / "example_9_3.yaml",
                             {"planning.enabled": True, "car.steering": steering})
    run = scenario.run()
    assert run.status == "reached"
    if steering == "feasible":
        v, w = run["v"], run["w"]
        assert np.all(np.abs(w) * scenario.car.rho <= np.abs(v) * (1 + 1e-12))
        assert np.nanmax(np.abs(run["steering_angle"])) <= scenario.car.phi_max + 1e-12


def test_cli_plan_flag_plans_any_scenario_and_the_csv_carries_the_plan(tmp_path, capsys):
    out = tmp_path / "run.csv"
    code = main(["simulate", str(SCENARIOS / "example_9_2.yaml"), "--plan", "--quiet",
                 "--out", str(out)])
    text = capsys.readouterr().out
    assert code == 0
    assert "planned rule" in text and "landmarks along a" in text
    assert "\nreplans          0\n" in text
    world = json.loads(out.read_text().splitlines()[0].split(": ", 1)[1])
    assert world["rule"] == "planned"
    assert world["plan"]["length"] > 0 and len(world["plan"]["path"]) >= 2
    assert len(world["plan"]["landmarks"]) == len(world["landmarks"])


def test_cli_enclosed_target_exits_1_unreachable_before_any_motion(tmp_path, capsys):
    out = tmp_path / "run.csv"
    code = main(["simulate", str(SCENARIOS / "enclosed_target.yaml"), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 1
    assert err.count("\n") == 1 and "unreachable" in err and "enclosed" in err
    assert not out.exists()  # nothing ran


def test_cli_bad_planning_value_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    text = (SCENARIOS / "local_minimum.yaml").read_text()
    bad.write_text(text + "planning: {capture: -1}\n")
    assert main(["simulate", str(bad), "--plan"]) == 2
    assert "planning.capture: must be > 0" in capsys.readouterr().err


def test_lp_rises_finds_a_rise():
    class FakeRun(dict):
        pass

    run = FakeRun(subsystem=np.array([1, 1, 1, 2]), lyapunov=np.array([3.0, 2.0, 2.5, 9.0]),
                  t=np.array([0.0, 0.1, 0.2, 0.3]))
    assert lp_rises(run) == [(0.2, 1, 0.5)]
    assert math.isfinite(run["lyapunov"][0])


@pytest.mark.parametrize("name", ["planned_9_4", "planned_8_2"])
def test_lp_never_rises_on_sweep_worlds_in_paper_mode(name):
    # Three worlds here; bench/bench_planned.py checks the first 100 of each (results in
    # bench/results/planned.json).
    spec = load_spec(SWEEPS / f"{name}.yaml")
    for i in range(3):
        scenario = parse_scenario(spec.task(i, 0).scenario)
        assert scenario.rule == "planned"
        run = scenario.run(mode="paper")
        assert run.status == "reached"
        assert lp_rises(run) == []
        if scenario.car is not None:
            assert np.nanmax(np.abs(run["steering_angle"])) <= scenario.car.phi_max + 1e-12


def test_failed_plan_checks_are_reported_not_accepted():
    straight = PlannedPath(np.array([[0.0, 0.0], [10.0, 0.0]]), (), 10.0)
    # An obstacle beside the landmark at (5, 0) with a strong barrier, alpha too weak to
    # hold the minimiser within a tiny capture distance even at its cap.
    field = LyapunovField((10.0, 0.0), 0.05, 0.1, np.array([[5.0, 1.2]]), np.array([0.5]),
                          np.array([1.0]), 0.5)
    plan = place_landmarks(straight, field, spacing=5.0, capture=0.05, alpha=1e-6, margin=0.0,
                           target_radius=0.5)
    assert plan.landmarks.tolist() == [[5.0, 0.0]]
    (problem,) = plan.violations
    assert problem.startswith("landmarks[0]: the minimiser of L2p lies ")
    assert "outside the capture distance 0.05" in problem
    # With a usable alpha the same landmark passes, and alpha_p is raised only as needed.
    plan = place_landmarks(straight, field, spacing=5.0, capture=0.5, alpha=0.05, margin=0.0,
                           target_radius=0.5)
    assert plan.violations == () and plan.offsets[0] < 0.5 and plan.alpha[-1] == 0.05
    # A corner tighter than the car's turning radius rho.
    corner = PlannedPath(np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0]]), (), 8.0)
    free = LyapunovField((4.0, 4.0), 0.05, 0.1, np.zeros((0, 2)), np.zeros(0), np.zeros(0),
                         0.5)
    plan = place_landmarks(corner, free, spacing=1.0, capture=0.5, alpha=0.05, margin=0.0,
                           target_radius=0.5, rho=2.0)
    turns = [v for v in plan.violations if "tighter than the car can steer (47)" in v]
    assert turns and turns[0].startswith("landmarks[3]: the landmarks turn with radius 0.707")
    assert turning_radii(np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])).tolist() == [math.inf]


def test_no_progress_away_from_a_minimum_is_a_stall_that_replans():
    # World 56 of planned_9_4 with no margin and spacing 4 (found in a sweep of 200 such
    # worlds): the feasible law chatters on its gear change against an obstacle and the
    # car stands still, with a large gradient of L. Under the path rule that is a stall,
    # and one replan from there reaches the target; without replans the run ends stalled.
    # (A short dwell: the chattering costs the safe integrator many halvings per step.)
    # The planner keeps at least v_max dt now (and the widest margin a path has), so the
    # margin-0 plan, whose landmarks lie on W_k = 0, is placed here by hand; replans plan
    # as the planner does.
    spec = load_spec(SWEEPS / "planned_9_4.yaml")
    planned = parse_scenario(spec.task(56, 0).scenario, {
        "planning.spacing": 4.0, "stall.dwell": 1.0})
    path = plan_path(planned.start[:2], planned.target, planned.obstacles,
                     planned.robot_radius, 0.0)
    assert isinstance(path, PlannedPath)
    assert planned.planning.alpha is not None and planned.car is not None
    plan = place_landmarks(path, planned.field(), 4.0, planned.planning.capture,
                           planned.planning.alpha, 0.0, planned.target_radius,
                           planned.car.rho)
    tight = dataclasses.replace(
        planned, landmark_plan=plan, gains=dataclasses.replace(planned.gains, alpha=plan.alpha),
        landmarks=np.column_stack([plan.landmarks, np.full(len(plan.landmarks),
                                                           plan.capture)]))
    run = tight.run()
    assert run.status == "reached" and run.summary()["replans"] == 1
    held = dataclasses.replace(tight, planning=dataclasses.replace(tight.planning, replan=0))
    run = held.run()
    assert run.status == "stalled" and "replans" in run.notes
    st = run.stall
    f, g = held.field().gradient(st.x, st.y, held.build_system().rule.subsystem_of(st.landmark))
    assert math.hypot(f, g) > 1e-3  # not a local minimum: the paper's test would not fire


def test_a_plan_of_too_many_landmarks_is_refused_up_front() -> None:
    """Found by the sweep fuzz: a target 475 km away at spacing 2 m placed 237,844
    landmarks, seconds of work, before the spec was even checked."""
    from lbcs_ros.io.limits import MAX_PLANNED_LANDMARKS

    data = yaml.safe_load((SCENARIOS / "example_9_4.yaml").read_text(encoding="utf-8"))
    data["target"]["position"] = [25.0, -475685.0]
    data["planning"] = {"enabled": True, "spacing": 2.0}
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data)
    assert info.value.field == "planning.spacing"
    assert f"landmarks, more than the limit of {MAX_PLANNED_LANDMARKS}" in str(info.value)
