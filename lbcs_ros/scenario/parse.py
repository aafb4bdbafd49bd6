# SPDX-License-Identifier: Apache-2.0
"""Scenario parsing: YAML in, every key checked, a `Scenario` out.

`load_scenario` reads YAML, applies dotted overrides (``{"integration.dt": 0.05}``),
checks every key against `lbcs_ros.scenario.schema`, and returns a `Scenario`. Every
problem raises `ScenarioError` naming the field. Random landmarks and obstacles are drawn
from the seed in the file (`lbcs_ros.scenario.random_worlds`), so a scenario is one world,
always.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from lbcs_ros.core.controllers import AccelerationLimits
from lbcs_ros.core.errors import ScenarioError, ScenarioFileError
from lbcs_ros.core.guard import GuardSettings
from lbcs_ros.core.integration import MODES
from lbcs_ros.core.potentials import FloatArray
from lbcs_ros.core.stall import EscapeSettings, StallSettings
from lbcs_ros.core.switching import DetectionRegion
from lbcs_ros.io.checks import kind
from lbcs_ros.io.files import read_yaml
from lbcs_ros.planning.landmarks import (
    PlanningSettings,
    base_alpha,
    inside,
    plan_scenario,
)
from lbcs_ros.scenario.lidar import LidarSettings
from lbcs_ros.scenario.model import CarParams, Gains, Integration, Scenario
from lbcs_ros.scenario.moving import parse_moving
from lbcs_ros.scenario.random_worlds import random_disks
from lbcs_ros.scenario.schema import CHECKS, KEYS, LEAVES, MODELS, RULES, STEERING
from lbcs_ros.scenario.world_map import MapSettings, join_obstacles, parse_map

_mapping = CHECKS.mapping
_require = CHECKS.require
_whole = CHECKS.whole
_number = CHECKS.number
_vector = CHECKS.numbers


def _check_keys(mapping: dict[str, Any], schema: str, where: str) -> None:
    CHECKS.keys(mapping, KEYS[schema], where)


def load_scenario(path: str | Path, overrides: Mapping[str, Any] | None = None) -> Scenario:
    """Read, override and validate a scenario file. Raises `ScenarioError`."""
    path = Path(path)
    return parse_scenario(read_yaml(path, ScenarioFileError), overrides, source=str(path))


def apply_overrides(data: dict[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """A copy of `data` with dotted keys (``gains.mu``) set to new values."""
    out = copy.deepcopy(data)
    for dotted, value in overrides.items():
        node = out
        parts = dotted.split(".")
        for part in parts[:-1]:
            child = node.get(part)
            if not isinstance(child, dict):
                child = {}
                node[part] = child
            node = child
        node[parts[-1]] = value
    return out


def parse_scenario(data: Any, overrides: Mapping[str, Any] | None = None,
                   source: str = "<scenario>") -> Scenario:
    """Validate a scenario mapping (already loaded from YAML). Raises `ScenarioError`."""
    root = _mapping(data, "scenario")
    if overrides:
        root = apply_overrides(root, overrides)
    _check_keys(root, "", "")
    model = _choice(root, "model", MODELS)
    rule = _choice(root, "rule", RULES)
    start = _vector(_require(root, "start", ""), "start", 3)
    target_map = _mapping(_require(root, "target", ""), "target")
    _check_keys(target_map, "target", "target")
    target = _vector(_require(target_map, "position", "target"), "target.position", 2)
    target_radius = _leaf(_require(target_map, "radius", "target"), "target.radius")

    car = None
    v_max = 0.0
    if model == "car":
        if "v_max" in root:
            raise ScenarioError("v_max", "only for model: point_mass (the car's is car.v_max)")
        car = _car(_mapping(_require(root, "car", ""), "car"))
        robot_radius = (car.protective_radius if "robot_radius" not in root else
                        _leaf(root["robot_radius"], "robot_radius"))
    else:
        if "car" in root:
            raise ScenarioError("car", "only for model: car")
        robot_radius = _leaf(_require(root, "robot_radius", ""), "robot_radius")
        v_max = _leaf(root.get("v_max", LEAVES["v_max"].default), "v_max")

    world_map = _world_map(root, source)
    obstacles = join_obstacles(_disks(root.get("obstacles", []), "obstacles", robot_radius,
                                      start[:2], target, None, positive_radius=True), world_map)
    lidar = _lidar(root)
    unknown = _disks(root.get("unknown_obstacles", []), "unknown_obstacles", robot_radius,
                     start[:2], target, None, positive_radius=True)
    if len(unknown) and lidar is None:
        raise ScenarioError("unknown_obstacles", "need a lidar section (they are found only "
                            "through the simulated scan)")
    everything = np.vstack((obstacles, unknown))  # the true world, for the checks below
    landmarks = _disks(root.get("landmarks", []), "landmarks", robot_radius, start[:2], target,
                       everything, positive_radius=False)
    n, q = len(landmarks), len(obstacles)
    moving = parse_moving(root.get("moving_obstacles"), robot_radius, (start[0], start[1]))

    detection = None
    if rule == "detection":
        det = _mapping(_require(root, "detection", ""), "detection")
        _check_keys(det, "detection", "detection")
        detection = DetectionRegion(
            _leaf(_require(det, "range", "detection"), "detection.range"),
            _leaf(_require(det, "half_angle", "detection"), "detection.half_angle"))
    elif "detection" in root:
        raise ScenarioError("detection", "only for rule: detection")

    # beta_k: one per obstacle, the still ones then the moving ones (or one for all)
    gains = _gains(_mapping(_require(root, "gains", ""), "gains"), rule, n, q + len(moving),
                   scanned=lidar is not None)
    integ = _integration(_mapping(_require(root, "integration", ""), "integration"))
    # Local-minimum detection (on by default): slow and flat for `dwell` seconds.
    stall = StallSettings(**_settings(_mapping(root.get("stall", {}), "stall"), "stall"))
    # The escape through a virtual landmark, and planned landmarks (both off by default).
    default_alpha = base_alpha(rule, gains.lam, gains.alpha)
    escape = EscapeSettings(**_settings(_mapping(root.get("escape", {}), "escape"), "escape",
                                        alpha=default_alpha))
    planning = PlanningSettings(**_settings(_mapping(root.get("planning", {}), "planning"),
                                            "planning", alpha=default_alpha))
    # Acceleration limits of the sampled loop and the controller node (off by default).
    limits = AccelerationLimits(**_settings(_mapping(root.get("limits", {}), "limits"),
                                            "limits"))
    # The held-command guard of the sampled loop and the controller node (on by default).
    guard = GuardSettings(**_settings(_mapping(root.get("guard", {}), "guard"), "guard"))
    if planning.enabled and escape.enabled:
        raise ScenarioError("escape.enabled", "not with planning.enabled (a planned run "
                            "replans on a stall: planning.replan)")
    # A landmark in an obstacle's reach is never reached (the barrier of (25)); planned runs
    # replace the landmarks. The detection rule only steers by its landmarks (39), and the
    # paper's random landmarks are not kept out of the obstacles: there it is a warning.
    hand_placed = () if planning.enabled else enumerate(landmarks)
    for what, point in (("start", start[:2]), ("target.position", target)):
        _check_outside(point, what, obstacles, unknown, robot_radius)
    warnings: list[str] = []
    for i, lm in hand_placed:
        if rule != "detection":
            _check_outside(lm[:2], f"landmarks[{i}]", obstacles, unknown, robot_radius)
        elif (reason := _inside(lm[:2], obstacles, unknown, robot_radius)):
            warnings.append(f"landmarks[{i}]: {reason}; the robot cannot reach it, only "
                            "be steered by it")
    if start[0] == target[0] and start[1] == target[1]:  # else (12) blames landmarks[0]
        raise ScenarioError("start", f"is the target position ({target[0]:g}, {target[1]:g}): "
                            "the robot is already there; move the start or the target")
    scenario = Scenario(
        name=str(root.get("name", Path(source).stem)), description=str(root.get("description", "")),
        model=model, rule=rule, start=(start[0], start[1], start[2]),
        target=(target[0], target[1]), target_radius=target_radius, robot_radius=robot_radius,
        car=car, landmarks=landmarks, obstacles=obstacles, gains=gains, detection=detection,
        integration=integ, stall=stall, escape=escape, source=source, planning=planning,
        limits=limits, v_max=v_max, guard=guard, warnings=tuple(warnings), world_map=world_map,
        moving_obstacles=moving, lidar=lidar, unknown_obstacles=unknown)
    if not planning.enabled:
        scenario.build_system()  # the rules' own checks (e.g. a landmark beyond the target)
    _check_steps(integ)  # last of the checks, before any work (planning is work)
    return plan_scenario(scenario) if planning.enabled else scenario


def _world_map(root: dict[str, Any], source: str) -> MapSettings | None:
    """The `map:` section (`lbcs_ros.scenario.world_map`); with a map, beta is one number."""
    if "map" not in root:
        return None
    settings = parse_map(root["map"], source)
    beta = root.get("gains", {}).get("beta") if isinstance(root.get("gains"), dict) else None
    if isinstance(beta, list | tuple):
        raise ScenarioError("gains.beta", "must be one number with a map (one beta for the "
                            "listed obstacles and the map's disks alike)")
    return settings


def _inside(point: Any, obstacles: FloatArray, unknown: FloatArray, robot_radius: float
            ) -> str | None:
    """`inside` for the true world: the listed obstacles, then the unknown ones."""
    reason = inside(point, obstacles, robot_radius)
    if reason is None and len(unknown):
        reason = inside(point, unknown, robot_radius)
        if reason is not None:
            reason = "inside unknown_" + reason.removeprefix("inside ")
    return reason


def _check_outside(point: Any, what: str, obstacles: FloatArray, unknown: FloatArray,
                   robot_radius: float) -> None:
    if (reason := _inside(point, obstacles, unknown, robot_radius)) is not None:
        raise ScenarioError(what, reason)


def _lidar(root: dict[str, Any]) -> LidarSettings | None:
    """The `lidar:` section (`lbcs_ros.scenario.lidar`)."""
    if "lidar" not in root:
        return None
    section = _mapping(root["lidar"], "lidar")
    _check_keys(section, "lidar", "lidar")
    values: dict[str, Any] = {}
    for key in KEYS["lidar"]:
        where, leaf = f"lidar.{key}", LEAVES[f"lidar.{key}"]
        value = section.get(key, leaf.default)
        if leaf.kind == "integer":
            values[key] = _whole(value, where, int(leaf.lo or 0))
            if leaf.hi is not None and values[key] > leaf.hi:
                raise ScenarioError(where, f"must be <= {leaf.hi:.0f}, got {values[key]}")
        elif leaf.kind == "vector":
            values[key] = tuple(_vector(value, where, leaf.size))
        else:
            values[key] = _leaf(value, where)
    return LidarSettings(**values)


def _choice(mapping: dict[str, Any], key: str, options: tuple[str, ...]) -> str:
    value = _require(mapping, key, "")
    if value not in options:
        raise ScenarioError(key, f"must be one of {', '.join(options)}, got {value!r}")
    return str(value)



def _leaf(value: Any, key: str) -> float:
    """A number of the schema, in its leaf's range."""
    leaf = LEAVES[key]
    return _number(value, key, lo=leaf.lo, hi=leaf.hi, lo_open=leaf.lo_open)



def _per_item(value: Any, where: str, count: int) -> tuple[float, ...]:
    """A gain given as one number for all, or as a list of `count` numbers."""
    leaf = LEAVES[where]
    lo, lo_open = leaf.lo, leaf.lo_open
    if isinstance(value, list | tuple):
        if len(value) != count:
            raise ScenarioError(where, f"needs {count} values, got {len(value)}")
        return tuple(_number(v, f"{where}[{i}]", lo=lo, lo_open=lo_open)
                     for i, v in enumerate(value))
    return (_number(value, where, lo=lo, lo_open=lo_open),) * count


def _car(car: dict[str, Any]) -> CarParams:
    _check_keys(car, "car", "car")
    clearance = car.get("clearance", LEAVES["car.clearance"].default)
    if isinstance(clearance, list | tuple):
        eps = _vector(clearance, "car.clearance", 2)
    else:
        eps = [_number(clearance, "car.clearance")] * 2
    for i, e in enumerate(eps):
        if e < 0.0:
            raise ScenarioError(f"car.clearance[{i}]", f"must be >= 0, got {e:g}")
    steering = car.get("steering", LEAVES["car.steering"].default)
    if steering not in STEERING:
        raise ScenarioError("car.steering", f"must be one of {', '.join(STEERING)}, got "
                            f"{steering!r}")
    return CarParams(
        steering=str(steering),
        eta=_leaf(_require(car, "eta", "car"), "car.eta"),
        l=_leaf(_require(car, "l", "car"), "car.l"),
        clearance=(eps[0], eps[1]),
        v_max=_leaf(_require(car, "v_max", "car"), "car.v_max"),
        chi=_leaf(_require(car, "chi", "car"), "car.chi"),
        phi_max=_leaf(car.get("phi_max", LEAVES["car.phi_max"].default), "car.phi_max"),
    )


def _gains(g: dict[str, Any], rule: str, n: int, q: int, scanned: bool = False) -> Gains:
    """The gains; `scanned` (a lidar): obstacles may be found, so beta and epsilon are
    needed even with none listed (`Gains.beta_found`)."""
    _check_keys(g, "gains", "gains")
    if rule in ("hierarchical", "planned"):
        alpha = _per_item(_require(g, "alpha", "gains"), "gains.alpha", n + 1)
        lam = 0.0
        if "lambda" in g:
            raise ScenarioError("gains.lambda", "only for rule: detection (rule (39))")
    else:
        if "alpha" in g:
            raise ScenarioError("gains.alpha", "not used by rule: detection; set gains.lambda")
        alpha = (0.0,) * (n + 1)
        lam = _leaf(_require(g, "lambda", "gains"), "gains.lambda")
    beta: tuple[float, ...] = ()
    beta_found = 0.0
    if q:
        beta = _per_item(_require(g, "beta", "gains"), "gains.beta", q)
        beta_found = max(beta)
    if scanned:
        if "beta" not in g:
            raise ScenarioError("gains.beta", "needed with a lidar (the beta_k of the "
                                "obstacles the scan finds)")
        if not q:
            beta_found = _per_item(g["beta"], "gains.beta", 1)[0]
    epsilon = _leaf(g.get("epsilon", LEAVES["gains.epsilon"].default), "gains.epsilon")
    if (q or scanned) and epsilon == 0.0:
        raise ScenarioError("gains.epsilon", "must be > 0 with obstacles or a lidar (H of "
                            "(23))")
    return Gains(
        mu=_leaf(g.get("mu", LEAVES["gains.mu"].default), "gains.mu"),
        varphi=_leaf(g.get("varphi", LEAVES["gains.varphi"].default), "gains.varphi"),
        alpha=alpha,
        gamma=_leaf(_require(g, "gamma", "gains"), "gains.gamma"),
        beta=beta, lam=lam, epsilon=epsilon, beta_found=beta_found)


def _settings(m: dict[str, Any], section: str, **defaults: Any) -> dict[str, Any]:
    """A section of flags and numbers (stall, escape, planning, limits, guard), key by key as its
    leaves say; `defaults` for the keys whose default follows from other sections."""
    _check_keys(m, section, section)
    out: dict[str, Any] = {}
    for key in KEYS[section]:
        where, leaf = f"{section}.{key}", LEAVES[f"{section}.{key}"]
        value = m.get(key, defaults.get(key, leaf.default))
        if leaf.kind == "flag":
            if not isinstance(value, bool):
                raise ScenarioError(where, f"must be true or false, got {value!r}")
            out[key] = value
        elif leaf.kind == "integer":
            out[key] = _whole(value, where, int(leaf.lo or 0))
        else:
            out[key] = _leaf(value, where)
    return out


def _integration(i: dict[str, Any]) -> Integration:
    _check_keys(i, "integration", "integration")
    mode = i.get("mode", LEAVES["integration.mode"].default)
    if mode not in MODES:
        raise ScenarioError("integration.mode", f"must be one of {', '.join(MODES)}, got {mode!r}")
    stop = i.get("stop_at_target", LEAVES["integration.stop_at_target"].default)
    if not isinstance(stop, bool):
        raise ScenarioError("integration.stop_at_target", f"must be true or false, got {stop!r}")
    dt = _leaf(_require(i, "dt", "integration"), "integration.dt")
    t_final = _leaf(_require(i, "t_final", "integration"), "integration.t_final")
    if t_final < dt:
        raise ScenarioError("integration.t_final", f"must be >= dt ({dt:g}), got {t_final:g}")
    max_steps = _whole(i.get("max_steps", LEAVES["integration.max_steps"].default),
                       "integration.max_steps", 1)
    delay = _whole(i.get("delay_steps", LEAVES["integration.delay_steps"].default),
                   "integration.delay_steps", 0)
    return Integration(mode=str(mode), dt=dt, t_final=t_final, max_steps=max_steps,
                       delay_steps=delay,
                       safe_fraction=_leaf(i.get("safe_fraction",
                                                 LEAVES["integration.safe_fraction"].default),
                                           "integration.safe_fraction"),
                       stop_at_target=stop)


def _check_steps(integ: Integration) -> None:
    """A run bounded before it starts: t_final / dt steps (one recorded state each) within
    `integration.max_steps` (default `lbcs_ros.io.limits.MAX_STEPS_PER_RUN`)."""
    steps = integ.t_final / integ.dt
    if steps > integ.max_steps:
        raise ScenarioError("integration.t_final", f"{integ.t_final:g} s at dt {integ.dt:g} s "
                            f"is {steps:.3g} steps per run, over the limit of "
                            f"{integ.max_steps:,} (raise integration.max_steps, or lbcs "
                            "simulate --max-steps N)")


def _disks(value: Any, where: str, robot_radius: float, start: list[float], target: list[float],
           obstacles: FloatArray | None, positive_radius: bool) -> FloatArray:
    """Landmarks or obstacles: a list of [x, y, r], or {random: {...}}."""
    if isinstance(value, dict):
        if set(value) != {"random"}:
            raise ScenarioError(where, "must be a list of [x, y, r] or {random: {...}}")
        return random_disks(_mapping(value["random"], f"{where}.random"), f"{where}.random",
                             robot_radius, start, target, obstacles, positive_radius)
    if value is None:
        value = []
    if not isinstance(value, list):
        raise ScenarioError(where, f"must be a list of [x, y, r], got {kind(value)}")
    rows = []
    for i, item in enumerate(value):
        x, y, r = _vector(item, f"{where}[{i}]", 3)
        if r < 0.0 or (positive_radius and r == 0.0):
            bound = ">" if positive_radius else ">="
            raise ScenarioError(f"{where}[{i}]", f"radius must be {bound} 0, got {r:g}")
        rows.append((x, y, r))
    return np.asarray(rows, dtype=float).reshape(-1, 3)


