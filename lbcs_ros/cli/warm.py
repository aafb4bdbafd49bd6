# SPDX-License-Identifier: Apache-2.0
"""`lbcs warm`: compile the core's kernels into numba's cache, once per install.

numba caches each kernel in ``__pycache__`` beside the core's sources (where that is not
writable, in its per-user cache; NUMBA_CACHE_DIR names another place); later processes,
the nodes among them, load it instead of compiling. With LBCS_JIT=0 the kernels run
interpreted: nothing to compile.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from lbcs_ros.core import jit
from lbcs_ros.core.frames import quaternion_to_yaw, yaw_to_quaternion
from lbcs_ros.core.guard import motion_clearance
from lbcs_ros.core.integration import (
    MODES,
    plant_step,
    segment_hits_obstacle,
    step_closed_loop,
)
from lbcs_ros.maps import OccupancyMap, cell_clearance, cover_disks
from lbcs_ros.perception.lidar import Grid, Lidar
from lbcs_ros.perception.obstacle_layer import ObstacleLayer
from lbcs_ros.perception.scan import LaserScan, Mounting, scan_points
from lbcs_ros.perception.tracker import Tracker
from lbcs_ros.perception.transforms import Pose2D
from lbcs_ros.planning.paths import plan_path
from lbcs_ros.runtime.safety import CommandGuard
from lbcs_ros.runtime.sim_world import MapOdom, SimulatedLaser, SimWorld
from lbcs_ros.scenario import parse_scenario
from lbcs_ros.scenario.lidar import LidarSettings


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "warm", help="compile the core's kernels once (after installing)",
        description="Compile every numba kernel of the core and the nodes into numba's cache "
        "(__pycache__ beside the sources, or NUMBA_CACHE_DIR), so that later processes, the "
        "nodes among them, start without compiling. With LBCS_JIT=0 there is nothing to do.")
    p.add_argument("--jobs", type=_jobs, default=None, metavar="N",
                   help="processes that compile side by side (default: one per core, at most "
                   "one per group of kernels)")
    p.set_defaults(func=lambda args: main(args.jobs))


def _jobs(text: str) -> int:
    try:
        jobs = int(text)
    except ValueError:
        jobs = 0
    if jobs < 1:
        raise argparse.ArgumentTypeError(f"must be a whole number of at least 1, got {text!r}")
    return jobs


def main(jobs: int | None = None) -> int:
    start = time.perf_counter()
    jobs = min(jobs or os.cpu_count() or 1, len(WARM_GROUPS))
    if jobs == 1 or not jit.ENABLED:
        warm_kernels()
    else:
        # numba compiles in one thread; groups in processes of their own use every core, and
        # each writes its kernels' cache files whole (numba renames them into place).
        spawn = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(jobs, mp_context=spawn) as pool:
            for _ in pool.map(warm_group, range(len(WARM_GROUPS))):
                pass
    what = "compiled or loaded" if jit.ENABLED else "interpreted (LBCS_JIT=0): nothing to compile"
    print(f"lbcs warm: kernels {what} in {time.perf_counter() - start:.1f} s")
    return 0


def warm_kernels() -> None:
    """Run every kernel once on a small world per model, so numba compiles (or loads) them.

    The nodes' entry points too (`System`, the rules, frames, `plant_step`, the lidar and
    the obstacle layer), with the argument types they are called with.
    """
    for index in range(len(WARM_GROUPS)):
        warm_group(index)


def warm_group(index: int) -> None:
    """One group of `WARM_GROUPS` (a process of `lbcs warm --jobs` runs some of them)."""
    WARM_GROUPS[index]()


_BASE: dict[str, Any] = {
    "start": [0.0, 0.0, 0.3], "target": {"position": [10.0, 10.0], "radius": 0.5},
    "robot_radius": 0.5, "obstacles": [[5.0, 4.0, 1.0]],
    "gains": {"gamma": 0.05, "beta": 0.001, "epsilon": 0.1},
    "integration": {"dt": 0.1, "t_final": 1.0}}
_CAR = {"eta": 4.0, "l": 2.0, "v_max": 1.0, "chi": 1.0}
_WORLDS: list[dict[str, Any]] = [
    {"model": "point_mass", "rule": "hierarchical", "landmarks": [[3.0, 3.0, 0.5]],
     "gains": {**_BASE["gains"], "alpha": 0.1}},
    {"model": "car", "car": _CAR, "rule": "detection", "landmarks": [[3.0, 3.0, 0.5]],
     "detection": {"range": 5.0, "half_angle": 0.8}, "gains": {**_BASE["gains"], "lambda": 0.1}},
    {"model": "car", "car": {**_CAR, "steering": "feasible"}, "rule": "hierarchical",
     "landmarks": [], "gains": {**_BASE["gains"], "alpha": 0.1},
     "escape": {"enabled": True}, "limits": {"max_accel": 1.0}},
]


def warm_world(world: dict[str, Any]) -> None:
    """A model's kernels: every integration mode, and the entry points the nodes call."""
    scenario = parse_scenario({**_BASE, "name": "warm", **world}, source="<warm>")
    for mode in MODES:
        if mode == "sampled" or not scenario.limits.enabled:
            scenario.run(mode=mode)
    system = scenario.build_system()
    pose = scenario.start
    sub = system.select(pose)
    system.controller_output(pose, sub)
    system.steering_angle((0.5, 0.1))
    system.field.value(1.0, 1.0, sub)
    system.field.barriers(1.0, 1.0)
    system.subsystem_at_point(3.0, 3.0)
    detected = getattr(system.rule, "detected", None)
    if detected is not None:
        detected(1.0, 1.0)
    new = plant_step(system, pose, (0.5, 0.0, 0.1), 0.1)
    segment_hits_obstacle(system, pose, new)
    step_closed_loop(system.field.data, system.law, system.rule.data, *pose, 0.1)
    scenario.limits.apply((0.0, 0.0), (0.5, 0.1), 0.1, scenario.model)
    CommandGuard(scenario.guard, 0.1).scaled(system, pose, (0.5, 0.1))  # the controller
    motion_clearance(system.field.data.obstacles, system.model == "car", system.law.eta,
                     *pose, 0.5, 0.1, 0.1)  # lbcs bag export
    quaternion_to_yaw(*yaw_to_quaternion(0.5))


def warm_moving(world: dict[str, Any]) -> None:
    """The moving obstacles' entry points of the nodes: placing them (the controller, a
    bag's run), the guard among them, the simulator's collision check, laser and markers."""
    scenario = parse_scenario({**world, "moving_obstacles": [
        {"radius": 0.5, "position": [8.0, 2.0], "velocity": [0.0, 0.5]}]}, source="<warm>")
    system = scenario.build_system()
    pose = scenario.start
    system.place_moving(0.1)
    CommandGuard(scenario.guard, 0.1).scaled(system, pose, (0.5, 0.1), 0.1)
    new = plant_step(system, pose, (0.5, 0.0, 0.1), 0.1)
    SimWorld(MapOdom()).collision(system, 0.0, pose, 0.1, new)
    laser = SimulatedLaser(LidarSettings(beams=8, rate=10.0), np.zeros((0, 3)),
                           moving=scenario.moving_obstacles)
    laser.advance(system, 0.0, pose, (0.5, 0.0, 0.1), 0.1)


def warm_perception() -> None:
    """The simulated lidar (disks and a grid), the obstacle layer and the tracker, as the
    nodes call them."""
    lidar = Lidar(beams=8, range_max=5.0)
    pose = Pose2D(0.0, 0.0, 0.0)
    ranges = lidar.scan(pose, np.array([[2.0, 0.0, 0.5]]), Grid(np.zeros((4, 4), bool), 0.5))
    scan = LaserScan(lidar.angle_min, lidar.angle_increment, 0.0, lidar.range_min,
                     lidar.range_max, ranges, 0)
    points = scan_points(scan, np.array([0, 1]), np.zeros((2, 3)), Mounting.of(pose))
    ObstacleLayer((4, 4), 0.5, (-1.0, -1.0)).update(points)
    tracker = Tracker()
    tracker.scan(scan, points)
    for t in (1.0, 1.1):  # a birth, then an association and a correction
        tracker.update(t, np.array([[2.0, 0.0, 0.5]]))


def warm_maps() -> None:
    """The planner's and the maps' kernels: a detour around two overlapping disks, the cover
    and the motion check of a small grid."""
    plan_path((0.0, 0.0), (10.0, 10.0), np.array([[5.0, 4.0, 1.0], [5.5, 5.5, 1.0]]), 0.5)
    data = np.zeros((6, 8), dtype=np.int8)
    data[2:4, 3:5] = 100
    grid = OccupancyMap(data, 0.05, (0.0, 0.0, 0.0))
    cover_disks(grid)
    cell_clearance(grid, np.array([[0.01, 0.01], [0.39, 0.29]]), 0.1)


WARM_GROUPS: list[Any] = [
    *(lambda world=world: warm_world(world) for world in _WORLDS),
    lambda: warm_moving({**_BASE, "name": "warm", **_WORLDS[0]}),
    warm_perception,
    warm_maps,
]
