# SPDX-License-Identifier: Apache-2.0
"""The simulator's world around its plant, without ROS: the frame map -> odom, the laser the
robot carries, the obstacles only the simulator knows (`unknown_obstacles`) and the
scenario's `moving_obstacles`, which move with the simulator's time (`core.motion`).

Which frame moves (REP 105): the plant integrates the odometry pose in `odom`; the world (the
map's cells, the scenario's obstacles, its unknown obstacles) is fixed in `map`. map -> odom
at sim time t is `MapOdom.at(t)` = (x + vx t, y + vy t, yaw + wyaw t): with a drift it is
odom that moves against the map, as a real robot's odometry drifts. The robot's true pose
in map is map->odom(t) composed with its odom pose: the laser sees the world from there, and
a collision is judged there. With the identity (the default) the two frames are one and a
run is what it was without this module.

The moving obstacles are where `moving_centre` puts them at the simulator's time t: each
beam of the swept scan sees them at its own time, the markers at the time of their publish,
and a step's collision check (`SimWorld.collision`) takes them over the step as the sampled
loop does (`held_moving_contact`), with the contact's kind (`core.motion.struck`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from lbcs_ros.core import System
from lbcs_ros.core.integration import (
    held_moving_contact,
    plant_step,
    segment_hits,
    segment_hits_disks,
    segment_hits_obstacle,
)
from lbcs_ros.core.motion import MovingObstacle, motion_data, moving_centres
from lbcs_ros.core.potentials import FieldData, FloatArray, LyapunovField
from lbcs_ros.core.switching import wrap
from lbcs_ros.core.vehicles import State
from lbcs_ros.perception.lidar import Grid, disk_array, rep117
from lbcs_ros.perception.transforms import Pose2D
from lbcs_ros.scenario import Scenario
from lbcs_ros.scenario.lidar import LidarSettings

IDENTITY = Pose2D(0.0, 0.0, 0.0)
Twist = tuple[float, float, float]


@dataclass(frozen=True)
class MapOdom:
    """map -> odom: `offset` (x, y, yaw) at t = 0, moving by `drift` (vx, vy, wyaw) per s."""

    offset: Pose2D = IDENTITY
    drift: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def moving(self) -> bool:
        return any(v != 0.0 for v in self.drift)

    @property
    def identity(self) -> bool:
        return not self.moving and tuple(self.offset) == (0.0, 0.0, 0.0)

    def at(self, t: float) -> Pose2D:
        x, y, yaw = self.offset
        vx, vy, w = self.drift
        return Pose2D(x + vx * t, y + vy * t, wrap(yaw + w * t))

    def true_pose(self, t: float, state: State) -> Pose2D:
        """The robot's pose in map: map->odom(t) * its odom pose."""
        return self.at(t).compose(Pose2D(float(state[0]), float(state[1]), float(state[2])))


def time_increment(settings: LidarSettings) -> float:
    """s between beams: the laser turns a full circle per scan, so a beam every
    angle_increment / (2 pi rate) s (period / beams for a full circle)."""
    return settings.sensor().angle_increment / (2.0 * math.pi * settings.rate)


@dataclass(frozen=True)
class SimulatedScan:
    """One finished scan: the sim time of its first beam (s) and its REP 117 readings."""

    stamp: float
    ranges: FloatArray


def moving_disks(moving: tuple[MovingObstacle, ...], times: FloatArray) -> FloatArray:
    """(len(times), m, 3): the moving obstacles as disks [x, y, r] at each of `times`."""
    out = np.empty((len(times), len(moving), 3))
    if moving:
        centres = np.empty((len(times), len(moving), 2))
        moving_centres(motion_data(0, moving), np.asarray(times, dtype=float), centres)
        out[:, :, :2] = centres
        out[:, :, 2] = [o.radius for o in moving]
    return out


@dataclass
class SimulatedLaser:
    """The laser over the plant's motion: scan n starts at n / rate; beam i of it is taken at
    n / rate + i * time_increment from the pose the plant reaches then (the step's held
    command integrated for the part of the step before the beam, `plant_step`), against
    `disks`, `grid` and the `moving` obstacles where they are at that time (in map). Noise
    from one generator seeded `settings.seed`, drawn scan by scan: a lockstep run gives the
    same scans every time."""

    settings: LidarSettings
    disks: FloatArray
    grid: Grid | None = None
    map_odom: MapOdom = field(default_factory=MapOdom)
    moving: tuple[MovingObstacle, ...] = ()
    scan: int = 0  # the scan being taken
    taken: int = 0  # its beams taken so far

    def __post_init__(self) -> None:
        self.disks = disk_array(self.disks)
        self.configure(self.settings, 0.0)

    def configure(self, settings: LidarSettings, t: float) -> None:
        """Settings from sim time `t` on: a scan under way is dropped, the next starts at the
        first n / rate at or after `t`, the noise afresh from the seed."""
        self.settings, self.lidar = settings, settings.sensor()
        self.increment = time_increment(settings)
        self.rng = settings.rng()
        self.poses = np.zeros((settings.beams, 3))
        self.scan, self.taken = math.ceil(t * settings.rate - 1e-9), 0

    def beam_time(self, i: Any) -> Any:
        return self.scan / self.settings.rate + i * self.increment

    def advance(self, system: System, t0: float, state: State, twist: Twist, dt: float
                ) -> list[SimulatedScan]:
        """A plant step from `t0` at `state` with `twist` held for `dt`: the beams taken in
        [t0, t0 + dt), and the scans they finish."""
        done = []
        end = t0 + dt
        beams, lidar = self.settings.beams, self.lidar
        while True:
            while self.taken < beams and (tau := self.beam_time(self.taken)) < end:
                s = max(tau - t0, 0.0)
                at = state if s == 0.0 else plant_step(system, state, twist, s)
                self.poses[self.taken] = self.map_odom.true_pose(tau, at)
                self.taken += 1
            if self.taken < beams:
                return done
            movers = None
            if self.moving:  # each beam sees them at its own time
                movers = moving_disks(self.moving, self.beam_time(np.arange(beams)))
            true = lidar.swept_ranges(self.poses, self.disks, self.grid, movers)
            done.append(SimulatedScan(self.beam_time(0), rep117(
                true, lidar.range_min, lidar.range_max, lidar.noise_std, self.rng)))
            self.scan, self.taken = self.scan + 1, 0


def own_obstacles(scenario: Scenario) -> FloatArray:
    """The scenario's obstacles without the disks covering its map (the laser sees the
    cells themselves)."""
    return scenario.listed_obstacles.reshape(-1, 3)


def hidden_field(unknown: FloatArray, robot_radius: float) -> FieldData:
    """The unknown obstacles as the collision check (`segment_hits`) takes them."""
    obs = disk_array(unknown)
    return LyapunovField((0.0, 0.0), 0.0, 0.0, obs[:, :2], obs[:, 2], np.zeros(len(obs)),
                         robot_radius).data


class Hit(NamedTuple):
    """What a step entered: `index` into the scenario's list `where` (-1: nothing), and for
    a moving obstacle whether it `struck` the robot (else the contact is the robot's)."""

    index: int
    where: str = "obstacles"  # obstacles, unknown_obstacles or moving_obstacles
    struck: bool = False

    @property
    def name(self) -> str:
        """obstacles[k], and for a moving obstacle its kind: "moving_obstacles[j] (struck)"
        or "(the robot's)"."""
        kind = ""
        if self.where == "moving_obstacles":
            kind = " (struck)" if self.struck else " (the robot's)"
        return f"{self.where}[{self.index}]{kind}"


NO_HIT = Hit(-1)


@dataclass
class SimWorld:
    """What the plant's collision check adds: the unknown obstacles, the true pose, and the
    moving obstacles of the plant's system (`System.motion`) over each step."""

    map_odom: MapOdom
    unknown: FieldData | None = None

    @property
    def trivial(self) -> bool:
        return self.map_odom.identity and self.unknown is None

    def collision(self, system: System, t0: float, a: State, t1: float, b: State) -> Hit:
        """What the move a -> b (odom poses at t0, t1) enters in the true world: a still
        obstacle (the chord, `segment_hits`), an unknown one, or a moving one (over [t0, t1],
        `held_moving_contact`: a car's arc within its sagitta of the chord)."""
        if self.map_odom.identity:
            pa, pb = a, b
        else:
            pa, pb = self.map_odom.true_pose(t0, a), self.map_odom.true_pose(t1, b)
        ax, ay, bx, by = float(pa[0]), float(pa[1]), float(pb[0]), float(pb[1])
        k = (segment_hits_disks(system.still_obstacles, ax, ay, bx, by) if system.moving
             else segment_hits_obstacle(system, pa, pb))
        if k >= 0:
            return Hit(k)
        if self.unknown is not None:
            j = segment_hits(self.unknown, ax, ay, bx, by)
            if j >= 0:
                return Hit(j, "unknown_obstacles")
        if system.moving:  # the heading's change is the odom one (map -> odom turns slowly)
            j, struck, _ = held_moving_contact(system.field.data.obstacles, system.motion,
                                               system.model == "car", float(t0), float(t1),
                                               ax, ay, float(a[2]), bx, by, float(b[2]))
            if j >= 0:
                return Hit(int(j), "moving_obstacles", bool(struck))
        return NO_HIT

