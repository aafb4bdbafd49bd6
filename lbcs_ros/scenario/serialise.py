# SPDX-License-Identifier: Apache-2.0
"""The one serialisation of a scenario: `to_mapping`, and `world`, the part of it runs carry."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

from lbcs_ros.core.guard import GuardSettings
from lbcs_ros.io.limits import MAX_STEPS_PER_RUN
from lbcs_ros.planning.landmarks import plan_record
from lbcs_ros.scenario.moving import moving_mapping

if TYPE_CHECKING:  # the scenario's methods call these; typing only, no import cycle
    from lbcs_ros.scenario.model import Scenario

_WORLD_CAR = ("eta", "l", "phi_max", "v_max", "steering")


def to_mapping(scenario: Scenario, map_by_file: bool = False) -> dict[str, Any]:
    """This scenario as a mapping `parse_scenario` accepts, random worlds resolved.

    Recordings carry it (topic lbcs/scenario), so a bag can be replayed through the
    same closed loop it was made with. A map's covering disks are listed among the
    obstacles; with `map_by_file`, its `map:` section (the file's absolute path) is kept
    instead, so the parsed scenario tells its listed obstacles from the map's as the nodes
    do (a plan's own map disks replace the scenario's: `runtime.goals.with_obstacles`).
    """
    g = scenario.gains
    gains: dict[str, Any] = {"mu": g.mu, "varphi": g.varphi, "gamma": g.gamma,
                             "epsilon": g.epsilon}
    if scenario.rule in ("hierarchical", "planned"):
        gains["alpha"] = list(g.alpha)
    else:
        gains["lambda"] = g.lam
    if map_by_file and scenario.world_map is not None:
        gains["beta"] = g.beta[0]  # one beta with a map (`parse`), the map's disks' too
    elif len(scenario.obstacles) or scenario.moving_obstacles:
        gains["beta"] = list(g.beta)
    elif scenario.lidar is not None:
        gains["beta"] = g.beta_found
    i = scenario.integration
    listed = scenario.listed_obstacles if map_by_file else scenario.obstacles
    out: dict[str, Any] = {
        "name": scenario.name, "description": scenario.description, "model": scenario.model,
        "rule": scenario.rule, "start": list(scenario.start),
        "target": {"position": list(scenario.target), "radius": scenario.target_radius},
        "robot_radius": scenario.robot_radius,
        "landmarks": scenario.landmarks.tolist(), "obstacles": listed.tolist(),
        "gains": gains,
        "integration": {"mode": i.mode, "dt": i.dt, "t_final": i.t_final,
                        "safe_fraction": i.safe_fraction, "stop_at_target": i.stop_at_target},
    }
    if i.max_steps != MAX_STEPS_PER_RUN:  # only then: recordings stay as they were
        out["integration"]["max_steps"] = i.max_steps
    if i.delay_steps:
        out["integration"]["delay_steps"] = i.delay_steps
    out["stall"] = dataclasses.asdict(scenario.stall)
    out["escape"] = dataclasses.asdict(scenario.escape)
    out["planning"] = dataclasses.asdict(scenario.planning)
    if scenario.limits.enabled:  # only then: recordings of runs without them stay as they were
        out["limits"] = dataclasses.asdict(scenario.limits)
    if scenario.v_max > 0.0:  # only then: recordings of runs without it stay as they were
        out["v_max"] = scenario.v_max
    if scenario.guard != GuardSettings():  # likewise
        out["guard"] = dataclasses.asdict(scenario.guard)
    if scenario.moving_obstacles:  # only then: recordings without them stay as they were
        out["moving_obstacles"] = moving_mapping(scenario.moving_obstacles)
    if scenario.car is not None:
        c = scenario.car
        out["car"] = {"eta": c.eta, "l": c.l, "clearance": list(c.clearance),
                      "v_max": c.v_max, "chi": c.chi, "phi_max": c.phi_max,
                      "steering": c.steering}
    if scenario.detection is not None:
        out["detection"] = {"range": scenario.detection.range_,
                            "half_angle": scenario.detection.half_angle}
    if map_by_file and scenario.world_map is not None:
        out["map"] = scenario.world_map.to_mapping()
    if scenario.lidar is not None:  # only then: recordings of runs without it stay as they were
        out["lidar"] = scenario.lidar.to_mapping()
        if len(scenario.unknown_obstacles):
            out["unknown_obstacles"] = scenario.unknown_obstacles.tolist()
    return out


def world(scenario: Scenario) -> dict[str, Any]:
    """The resolved world as plain data (JSON), for CSV headers, bags and plots: the
    mapping's world keys, the target as [x, y, r], the car's shape and limits, the plan."""
    m = to_mapping(scenario)
    out: dict[str, Any] = {key: m[key] for key in ("name", "model", "rule", "start")}
    out["target"] = [*m["target"]["position"], m["target"]["radius"]]
    out.update((key, m[key]) for key in ("robot_radius", "landmarks", "obstacles"))
    if "v_max" in m:
        out["v_max"] = m["v_max"]
    if "moving_obstacles" in m:
        out["moving_obstacles"] = m["moving_obstacles"]
    if "detection" in m:
        out["detection"] = m["detection"]
    if "car" in m:
        out["car"] = {key: m["car"][key] for key in _WORLD_CAR}
    if scenario.landmark_plan is not None:
        out["plan"] = plan_record(scenario.landmark_plan)
    for key in ("lidar", "unknown_obstacles"):  # for plots: what the scan could find
        if key in m:
            out[key] = m[key]
    if scenario.world_map is not None:  # for plots; to_mapping lists the map's disks instead
        out["map"] = scenario.world_map.to_mapping()
    return out
