# SPDX-License-Identifier: Apache-2.0
"""The schema of a scenario file: its sections, its keys, and what each value may hold.

The validator (`lbcs_ros.scenario.parse`) and the nodes' parameters (`ros2 param describe`
shows the range) both read this table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.core.guard import GuardSettings
from lbcs_ros.core.integration import MODES
from lbcs_ros.core.stall import EscapeSettings, StallSettings
from lbcs_ros.io.checks import Checks
from lbcs_ros.io.limits import MAX_NUMBER, MAX_STEPS_PER_RUN
from lbcs_ros.planning.landmarks import PlanningSettings
from lbcs_ros.scenario.lidar import KEYS as LIDAR_KEYS
from lbcs_ros.scenario.lidar import LidarSettings

MODELS = ("point_mass", "car")
RULES = ("hierarchical", "detection", "planned")
STEERING = ("paper", "feasible")
REQUIRED = None  # a Leaf default: the file must give it (or it follows from other keys)
# Squares and products of the potentials stay finite within +-MAX_NUMBER.
CHECKS = Checks(ScenarioError, limit=MAX_NUMBER)

KEYS: dict[str, tuple[str, ...]] = {
    "": ("name", "description", "model", "rule", "start", "target", "robot_radius", "v_max",
         "car", "landmarks", "obstacles", "gains", "detection", "integration", "stall",
         "escape", "planning", "limits", "guard", "map", "moving_obstacles",
         "lidar", "unknown_obstacles"),
    "target": ("position", "radius"),
    "car": ("eta", "l", "clearance", "v_max", "chi", "phi_max", "steering"),
    "gains": ("mu", "varphi", "alpha", "gamma", "beta", "lambda", "epsilon"),
    "detection": ("range", "half_angle"),
    "integration": ("mode", "dt", "t_final", "safe_fraction", "stop_at_target", "max_steps",
                    "delay_steps"),
    "random": ("count", "seed", "area", "radius", "min_gap"),
    "stall": ("enabled", "speed", "gradient", "dwell"),
    "escape": ("enabled", "alpha", "margin", "release", "attempts"),
    "planning": ("enabled", "margin", "spacing", "capture", "alpha", "replan"),
    "limits": ("max_accel", "max_decel"),
    "guard": ("enabled", "latency_steps", "margin"),
    "lidar": LIDAR_KEYS,
}


@dataclass(frozen=True)
class Leaf:
    """One value of the schema that is not a mapping: its default and what it may hold.

    `kind` is number, integer, flag, text, choice, vector (`size` numbers) or gain (a
    number or one per item); numbers lie in [lo, hi] (lo excluded with `lo_open`).
    `only` names the model or rule the key belongs to. The validator and the nodes'
    parameters (`ros2 param describe` shows the range) both read this table.
    """

    kind: str
    default: Any = REQUIRED
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    choices: tuple[str, ...] = ()
    size: int = 0
    only: str = ""


_POSITIVE = {"lo": 0.0, "lo_open": True}
_STALL = StallSettings()
_ESCAPE = EscapeSettings()
_PLANNING = PlanningSettings()
_GUARD = GuardSettings()
_LIDAR = LidarSettings()
LEAVES: dict[str, Leaf] = {
    "name": Leaf("text"), "description": Leaf("text", ""),
    "model": Leaf("choice", choices=MODELS), "rule": Leaf("choice", choices=RULES),
    "start": Leaf("vector", size=3), "target.position": Leaf("vector", size=2),
    "target.radius": Leaf("number", **_POSITIVE),
    "robot_radius": Leaf("number", **_POSITIVE),  # the car's protective radius r_v if unset
    "v_max": Leaf("number", 0.0, lo=0.0, only="point_mass"),  # m/s, 0 = none; car: car.v_max
    "car.eta": Leaf("number", **_POSITIVE, only="car"),
    "car.l": Leaf("number", **_POSITIVE, only="car"),
    "car.clearance": Leaf("gain", 0.0, lo=0.0, size=2, only="car"),
    "car.v_max": Leaf("number", **_POSITIVE, only="car"),
    "car.chi": Leaf("number", **_POSITIVE, only="car"),
    "car.phi_max": Leaf("number", math.atan(2.0), hi=math.pi / 2 - 1e-9, **_POSITIVE,
                        only="car"),
    "car.steering": Leaf("choice", "paper", choices=STEERING, only="car"),
    "gains.mu": Leaf("number", 1.0, **_POSITIVE),
    "gains.varphi": Leaf("number", 1.0, **_POSITIVE),
    "gains.alpha": Leaf("gain", **_POSITIVE, only="hierarchical"),
    "gains.gamma": Leaf("number", **_POSITIVE),
    "gains.beta": Leaf("gain", **_POSITIVE),
    "gains.lambda": Leaf("number", **_POSITIVE, only="detection"),
    "gains.epsilon": Leaf("number", 0.0, lo=0.0),
    "detection.range": Leaf("number", **_POSITIVE, only="detection"),
    "detection.half_angle": Leaf("number", hi=math.pi, **_POSITIVE, only="detection"),
    "integration.mode": Leaf("choice", "safe", choices=MODES),
    "integration.dt": Leaf("number", **_POSITIVE),
    "integration.t_final": Leaf("number", **_POSITIVE),
    "integration.safe_fraction": Leaf("number", 0.5, hi=1.0, **_POSITIVE),
    "integration.stop_at_target": Leaf("flag", True),
    "integration.max_steps": Leaf("integer", MAX_STEPS_PER_RUN, lo=1.0),  # t_final / dt
    "integration.delay_steps": Leaf("integer", 0, lo=0.0),  # sampled: command k in step k+d
    "stall.enabled": Leaf("flag", _STALL.enabled),
    "stall.speed": Leaf("number", _STALL.speed, **_POSITIVE),
    "stall.gradient": Leaf("number", _STALL.gradient, **_POSITIVE),
    "stall.dwell": Leaf("number", _STALL.dwell, **_POSITIVE),
    "escape.enabled": Leaf("flag", _ESCAPE.enabled),
    "escape.alpha": Leaf("number", **_POSITIVE),  # lambda, or the largest alpha_p, if unset
    "escape.margin": Leaf("number", _ESCAPE.margin, lo=0.0),
    "escape.release": Leaf("number", _ESCAPE.release, **_POSITIVE),
    "escape.attempts": Leaf("integer", _ESCAPE.attempts, lo=1.0),
    "planning.enabled": Leaf("flag", _PLANNING.enabled),
    "planning.margin": Leaf("number", _PLANNING.margin, lo=0.0),
    "planning.spacing": Leaf("number", _PLANNING.spacing, **_POSITIVE),
    "planning.capture": Leaf("number", _PLANNING.capture, **_POSITIVE),
    "planning.alpha": Leaf("number", **_POSITIVE),  # lambda, or the largest alpha_p, if unset
    "planning.replan": Leaf("integer", _PLANNING.replan, lo=0.0),
    "limits.max_accel": Leaf("number", 0.0, lo=0.0),  # m/s^2; 0 = no limit
    "limits.max_decel": Leaf("number", 0.0, lo=0.0),
    "guard.enabled": Leaf("flag", _GUARD.enabled),  # sampled mode and the controller node
    "guard.latency_steps": Leaf("number", _GUARD.latency_steps, lo=0.0),  # hold (1 + this) dt
    "guard.margin": Leaf("number", _GUARD.margin, **_POSITIVE),  # m, beyond r_ok + r_a
    # The simulated laser (scenario.lidar); its presence switches the scan on.
    "lidar.beams": Leaf("integer", _LIDAR.beams, lo=1.0, hi=100_000.0),
    "lidar.field_of_view": Leaf("number", _LIDAR.field_of_view, hi=2.0 * math.pi, **_POSITIVE),
    "lidar.range_min": Leaf("number", _LIDAR.range_min, lo=0.0, hi=1000.0),  # m
    "lidar.range_max": Leaf("number", _LIDAR.range_max, hi=1000.0, **_POSITIVE),  # m
    "lidar.rate": Leaf("number", _LIDAR.rate, hi=1000.0, **_POSITIVE),  # Hz of simulated time
    "lidar.noise_std": Leaf("number", _LIDAR.noise_std, lo=0.0, hi=10.0),  # m, returns only
    "lidar.mounting": Leaf("vector", list(_LIDAR.mounting), size=3),  # x, y, yaw on base_link
    "lidar.seed": Leaf("integer", _LIDAR.seed, lo=0.0, hi=2.0**31 - 1),
}


def scenario_leaves(model: str, rule: str) -> dict[str, Leaf]:
    """The schema's leaves that a scenario of this model and rule can hold."""
    return {key: leaf for key, leaf in LEAVES.items() if leaf.only in ("", model, rule)}


