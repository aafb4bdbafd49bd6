# SPDX-License-Identifier: Apache-2.0
"""The scenario's `lidar:` section (the simulated laser) and `unknown_obstacles` (docs/scans.md).

    lidar:
      beams: 360
      field_of_view: 6.283185307179586   # rad, centred on the laser's x axis
      range_min: 0.12                    # m
      range_max: 12.0                    # m
      rate: 10.0                         # Hz, scans per second of (simulated) time
      noise_std: 0.0                     # m, on returns only
      mounting: [0.0, 0.0, 0.0]          # x, y, yaw of the laser frame on base_link
      seed: 0                            # of the range noise
    unknown_obstacles: [[x, y, r], ...]  # disks only the simulated world holds

The section switches the simulated scan on (the simulator node and `lbcs simulate`); the
unknown obstacles are found only through it, so they are refused without it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.perception.lidar import TWO_PI, Lidar
from lbcs_ros.perception.transforms import Pose2D

KEYS = ("beams", "field_of_view", "range_min", "range_max", "rate", "noise_std", "mounting",
        "seed")


@dataclass(frozen=True)
class LidarSettings:
    """The simulated laser of a scenario: `sensor()` the beams, `rate` scans per second of
    simulated time, `seed` the noise generator's."""

    beams: int = 360
    field_of_view: float = TWO_PI
    range_min: float = 0.12
    range_max: float = 12.0
    rate: float = 10.0
    noise_std: float = 0.0
    mounting: tuple[float, float, float] = (0.0, 0.0, 0.0)
    seed: int = 0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate) and self.rate > 0.0):
            raise ScenarioError("lidar.rate", f"must be > 0, got {self.rate!r}")
        self.sensor()  # Lidar's own checks, naming the lidar.* field

    @property
    def period(self) -> float:
        """Seconds of simulated time between two scans."""
        return 1.0 / self.rate

    def sensor(self) -> Lidar:
        return Lidar(self.beams, self.field_of_view, self.range_min, self.range_max,
                     self.noise_std, Pose2D(*self.mounting))

    def rng(self) -> np.random.Generator:
        """The noise generator of one run (a fresh one per run: runs repeat)."""
        return np.random.default_rng(self.seed)

    def to_mapping(self) -> dict[str, Any]:
        return {"beams": self.beams, "field_of_view": self.field_of_view,
                "range_min": self.range_min, "range_max": self.range_max, "rate": self.rate,
                "noise_std": self.noise_std, "mounting": list(self.mounting),
                "seed": self.seed}
