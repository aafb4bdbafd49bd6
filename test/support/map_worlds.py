# SPDX-License-Identifier: Apache-2.0
"""Robots on occupancy maps: the acceptance check of the maps issue, shared by
test/acceptance/test_maps_acceptance.py (a few pairs) and bench/maps_acceptance.py (200), and
the test map's scenario that the scenario and sweep tests use.

For each random (start, goal) pair in free space: the flood fill of the map's own cells
(`lbcs_ros.maps.Reach`) says whether they are connected; the scenario (map disks, planned
landmarks) is planned, and a pair the planner proves unreachable stops there (before any
motion); else it runs in each mode, and its motion between recorded states is checked
against the map's cells (`cell_clearance`) for the robot's radius.
"""

from __future__ import annotations

import copy
import math
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from lbcs_ros.core.errors import UnreachableError
from lbcs_ros.maps import Reach, cell_clearance, draw_pairs
from lbcs_ros.scenario import parse_scenario

ROOT = Path(__file__).resolve().parents[2]
# Nav2's maps beside the clone (LBCS_SHARED_MAPS names another folder).
SHARED_MAPS = Path(os.environ.get("LBCS_SHARED_MAPS", ROOT.parent / "shared" / "maps"))
ROOM = ROOT / "test" / "data" / "maps" / "room.yaml"
# A planned point mass on the test map (the file beside the scenario, in maps/).
ROOM_SCENARIO: dict[str, Any] = {
    "name": "room", "model": "point_mass", "rule": "hierarchical",
    "start": [-0.5, 0.0, 0.0], "target": {"position": [2.8, 0.2], "radius": 0.1},
    "robot_radius": 0.2, "map": {"file": "maps/room.yaml"},
    "obstacles": [[0.5, -0.2, 0.05]],
    "gains": {"alpha": 0.1, "gamma": 0.05, "beta": 1.0e-6, "epsilon": 0.1},
    "planning": {"enabled": True, "margin": 0.05, "spacing": 0.5, "capture": 0.15},
    "integration": {"mode": "safe", "dt": 0.05, "t_final": 120.0},
}

# The point mass: a 0.2 m disk. The car: a TurtleBot-sized one (eta 0.2 m between the axles,
# l 0.3 m axle, 0.05 m clearance all round: r_v = sqrt(0.3^2 + 0.4^2) / 2 = 0.25 m; rho =
# eta / tan(phi_max) = 0.1 m at the paper's phi_max = atan 2), v_max 0.3 m/s (a TurtleBot3
# Burger's 0.22, Waffle's 0.26, rounded up), chi 1, the steering-feasible laws.
POINT_MASS: dict[str, Any] = {
    "name": "map_point_mass", "model": "point_mass", "rule": "hierarchical",
    "start": [0.0, 0.0, 0.0], "target": {"position": [1.0, 1.0], "radius": 0.1},
    "robot_radius": 0.2,
    "gains": {"alpha": 0.1, "gamma": 0.05, "beta": 1.0e-6, "epsilon": 0.1},
    "planning": {"enabled": True, "margin": 0.05, "spacing": 0.5, "capture": 0.15,
                 "replan": 3},
    "integration": {"mode": "safe", "dt": 0.05, "t_final": 900.0},
}
CAR: dict[str, Any] = {
    **copy.deepcopy(POINT_MASS), "name": "map_car", "model": "car",
    "car": {"eta": 0.2, "l": 0.3, "clearance": 0.05, "v_max": 0.3, "chi": 1.0,
            "steering": "feasible"},
}
del CAR["robot_radius"]  # the protective radius r_v
MODELS = {"point_mass": POINT_MASS, "car": CAR}


def base_for(model: str, map_file: Path, excess: float | None = None) -> dict[str, Any]:
    base = copy.deepcopy(MODELS[model])
    base["map"] = {"file": str(map_file)}
    if excess is not None:
        base["map"]["excess"] = excess
    return base


def evaluate(model: str, map_file: Path, count: int, seed: int, modes: tuple[str, ...],
             excess: float | None = None) -> dict[str, Any]:
    """The acceptance figures of `count` pairs of one map and model (see the module)."""
    base = base_for(model, map_file, excess)
    probe = _probe(base, map_file)
    grid = probe.world_map.grid()
    radius = probe.robot_radius
    reach = Reach.of(grid, radius, unknown_is_occupied=probe.world_map.unknown_is_occupied)
    clearance = radius + probe.world_map.bound() + 1e-3
    starts, goals = draw_pairs(reach, count, clearance, np.random.default_rng(seed))
    rows = []
    for k, (s, g) in enumerate(zip(starts, goals, strict=True)):
        rows.append(_pair(base, map_file, grid, reach, radius, k, s, g, modes))
    return {"model": model, "map": map_file.name, "pairs": count, "seed": seed,
            "robot_radius": radius, "excess": probe.world_map.bound(),
            "disks": len(probe.obstacles), "modes": list(modes),
            "summary": summarise(rows, modes), "rows": rows}


def _probe(base: dict[str, Any], map_file: Path) -> Any:
    """The scenario without planning: the map's disks and the robot's radius."""
    mapping = copy.deepcopy(base)
    mapping["planning"]["enabled"] = False
    mapping["gains"]["alpha"] = 0.1
    far = {"start": [1e6, 1e6, 0.0], "target": {"position": [1e6 + 1, 1e6], "radius": 0.1}}
    return parse_scenario({**mapping, **far}, source=str(map_file))


def _pair(base: dict[str, Any], map_file: Path, grid: Any, reach: Reach, radius: float,
          k: int, s: np.ndarray, g: np.ndarray, modes: tuple[str, ...]) -> dict[str, Any]:
    heading = float(np.random.default_rng(k).uniform(-math.pi, math.pi))
    mapping = copy.deepcopy(base)
    mapping["start"] = [float(s[0]), float(s[1]), heading]
    mapping["target"]["position"] = [float(g[0]), float(g[1])]
    row: dict[str, Any] = {"pair": k, "start": mapping["start"], "goal": [float(g[0]),
                                                                        float(g[1])],
                           "connected": bool(reach.connected(s[None], g[None])[0])}
    t0 = time.process_time()
    try:
        scenario = parse_scenario(mapping, source=str(map_file))
    except UnreachableError as exc:
        row["planned"] = False
        row["reason"] = str(exc)
        row["plan_cpu_s"] = time.process_time() - t0
        return row
    row["planned"] = True
    row["plan_cpu_s"] = time.process_time() - t0
    for mode in modes:
        t1 = time.process_time()
        run = scenario.run(mode=mode)
        xy = np.column_stack((run["x"], run["y"]))
        clear, _ = cell_clearance(grid, xy, radius + 0.05,
                                    unknown_is_occupied=scenario.world_map.unknown_is_occupied)
        row[mode] = {"status": run.status, "reached": run.reached,
                     "cell_clearance": float(min(clear, radius + 0.05) - radius),
                     "collision": bool(clear < radius - 1e-9),
                     "time": float(run["t"][-1]), "cpu_s": time.process_time() - t1}
    return row


def summarise(rows: list[dict[str, Any]], modes: tuple[str, ...]) -> dict[str, Any]:
    connected = [r for r in rows if r["connected"]]
    separated = [r for r in rows if not r["connected"]]
    out: dict[str, Any] = {
        "connected": len(connected), "separated": len(separated),
        "separated_unreachable": sum(not r["planned"] for r in separated),
        "connected_unplanned": sum(not r["planned"] for r in connected),
        "plan_cpu_s_median": float(np.median([r["plan_cpu_s"] for r in rows])) if rows else 0.0,
    }
    for mode in modes:
        ran = [r for r in connected if r["planned"]]
        reached = sum(r[mode]["reached"] for r in ran)
        out[mode] = {
            "reached": reached,
            "reached_fraction": reached / len(connected) if connected else 1.0,
            "collisions": sum(r[mode]["collision"] for r in rows if r["planned"]),
            "least_cell_clearance": min((r[mode]["cell_clearance"] for r in rows
                                         if r["planned"]), default=math.inf),
            "not_reached": [r["pair"] for r in ran if not r[mode]["reached"]],
        }
    out["connected_unplanned_pairs"] = [r["pair"] for r in connected if not r["planned"]]
    return out
