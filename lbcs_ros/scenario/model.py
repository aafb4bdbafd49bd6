# SPDX-License-Identifier: Apache-2.0
"""The scenario: one world, its gains and its run, as validated data.

`lbcs_ros.scenario.parse` makes it from a file, `lbcs_ros.scenario.build` makes its closed
loop and runs it, `lbcs_ros.scenario.serialise` writes it back as plain data.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from lbcs_ros.core.controllers import AccelerationLimits
from lbcs_ros.core.guard import GuardSettings
from lbcs_ros.core.motion import MovingObstacle
from lbcs_ros.core.potentials import FloatArray, LyapunovField
from lbcs_ros.core.record import Run
from lbcs_ros.core.stall import EscapeSettings, StallSettings
from lbcs_ros.core.switching import DetectionRegion
from lbcs_ros.core.system import System
from lbcs_ros.core.vehicles import protective_radius
from lbcs_ros.io.limits import MAX_STEPS_PER_RUN
from lbcs_ros.planning.landmarks import LandmarkPlan, PlanningSettings
from lbcs_ros.planning.paths import PlannedPath
from lbcs_ros.scenario import build, serialise
from lbcs_ros.scenario.lidar import LidarSettings
from lbcs_ros.scenario.world_map import MapSettings


@dataclass(frozen=True)
class CarParams:
    """Section 9: axle distance eta, axle length l, clearances, speed and steering limits."""

    eta: float
    l: float  # noqa: E741 - the paper's name for the axle length
    clearance: tuple[float, float]
    v_max: float
    chi: float
    phi_max: float
    steering: str = "paper"  # "feasible": (43)/(46) with the limit (47) enforced

    @property
    def protective_radius(self) -> float:
        return protective_radius(self.eta, self.l, *self.clearance)

    @property
    def rho(self) -> float:
        """rho of (47): the steering limit is |w| <= |v| / rho."""
        return self.eta / math.tan(self.phi_max)


@dataclass(frozen=True)
class Gains:
    """Gains of (16)/(27), (11)/(25) and (39); alpha has n+1 entries, beta q."""

    mu: float
    varphi: float
    alpha: tuple[float, ...]
    gamma: float
    beta: tuple[float, ...]
    lam: float
    epsilon: float
    beta_found: float = 0.0
    """beta_k of the disks a scan finds: gains.beta if one number, else the largest listed
    (a found obstacle repels at least as strongly as any listed one)."""


@dataclass(frozen=True)
class Integration:
    mode: str
    dt: float
    t_final: float
    safe_fraction: float
    stop_at_target: bool
    max_steps: int = MAX_STEPS_PER_RUN
    delay_steps: int = 0  # sampled mode: command k is applied during step k + delay_steps


@dataclass(frozen=True)
class Scenario:
    """One world, its gains and how to integrate it.

    Landmarks and obstacles are (n, 3) arrays of [x, y, r]. A planned scenario
    (`plan_scenario`, or a file with ``planning: {enabled: true}``) has rule "planned",
    its landmarks in path order (r = the capture distance) and `landmark_plan`.
    """

    name: str
    description: str
    model: str
    rule: str
    start: tuple[float, float, float]
    target: tuple[float, float]
    target_radius: float
    robot_radius: float
    car: CarParams | None
    landmarks: FloatArray
    obstacles: FloatArray
    gains: Gains
    detection: DetectionRegion | None
    integration: Integration
    stall: StallSettings = dataclasses.field(default_factory=StallSettings)
    escape: EscapeSettings = dataclasses.field(default_factory=EscapeSettings)
    source: str = "<scenario>"
    planning: PlanningSettings = dataclasses.field(default_factory=PlanningSettings)
    landmark_plan: LandmarkPlan | None = None
    limits: AccelerationLimits = dataclasses.field(default_factory=AccelerationLimits)
    v_max: float = 0.0  # the point mass's speed limit (m/s), 0 = none; the car's is car.v_max
    guard: GuardSettings = dataclasses.field(default_factory=GuardSettings)
    warnings: tuple[str, ...] = ()
    """One line each: what the file allows but the run may not like (e.g. a detection
    world's landmark in an obstacle's reach)."""
    world_map: MapSettings | None = None  # the `map:` section; its disks are in obstacles
    moving_obstacles: tuple[MovingObstacle, ...] = ()  # issue 20; beta_k after the still ones
    lidar: LidarSettings | None = None  # the simulated laser (`lidar:`): the scan is on
    unknown_obstacles: FloatArray = dataclasses.field(
        default_factory=lambda: np.zeros((0, 3)))
    """Disks only the simulated world holds, found through the scan (not in `obstacles`)."""

    @property
    def listed_obstacles(self) -> FloatArray:
        """The obstacles without the disks covering the `map:` section's cells (they come
        last in `obstacles`)."""
        if self.world_map is None:
            return self.obstacles
        return self.obstacles[:len(self.obstacles) - len(self.world_map.disks())]

    def without_moving(self) -> Scenario:
        """This scenario without its `moving_obstacles` (and their beta_k, last): with a
        `lidar` the moving disks are the simulated world's, and the robot knows them only
        through its tracks (the offline loop, the detector and the controller alike)."""
        if not self.moving_obstacles:
            return self
        q = len(self.obstacles)
        return dataclasses.replace(self, moving_obstacles=(), gains=dataclasses.replace(
            self.gains, beta=self.gains.beta[:q]))

    @property
    def plan(self) -> PlannedPath | None:
        """The planned path the landmarks lie on (None if the landmarks were not planned)."""
        return self.landmark_plan.path if self.landmark_plan is not None else None

    def field(self, target: tuple[float, float] | None = None) -> LyapunovField:
        """The world's L1p/L2p functions (11)/(25), for this or another target. The moving
        obstacles are its last rows, at their centres at t = 0 (`core.motion`)."""
        o = self.obstacles
        if self.moving_obstacles:
            o = np.vstack([o, [[*m.start(), m.radius] for m in self.moving_obstacles]])
        return LyapunovField(target if target is not None else self.target, self.gains.gamma,
                             self.gains.epsilon, o[:, :2], o[:, 2], np.asarray(self.gains.beta),
                             self.robot_radius)

    def build_system(self) -> System:
        """The closed loop of this scenario (`lbcs_ros.scenario.build`)."""
        return build.build_system(self)

    def run(self, mode: str | None = None, dt: float | None = None,
            t_final: float | None = None) -> Run:
        """Simulate with the file's integration settings unless overridden."""
        return build.run(self, mode, dt, t_final)

    def to_mapping(self, map_by_file: bool = False) -> dict[str, Any]:
        """This scenario as a mapping `parse_scenario` accepts (`serialise.to_mapping`)."""
        return serialise.to_mapping(self, map_by_file)

    def world(self) -> dict[str, Any]:
        """The resolved world as plain data (JSON), for CSV headers, bags and plots."""
        return serialise.world(self)
