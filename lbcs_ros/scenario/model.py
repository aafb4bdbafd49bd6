# SPDX-License-Identifier: Apache-2.0
"""Scenario files: the documented, validated contract of a world, its gains and its run.

`load_scenario` reads YAML, applies dotted overrides (``{"integration.dt": 0.05}``),
checks every key, and returns a `Scenario`. Every problem raises `ScenarioError` naming
the field. Random landmarks and obstacles are drawn from the seed in the file, so a
scenario is one world, always.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lbcs_ros.core.controllers import (
    FEASIBLE_LAW,
    POINT_MASS_LAW,
    STEERING_LAW,
    AccelerationLimits,
    LawData,
)
from lbcs_ros.core.errors import ScenarioError, ScenarioFileError
from lbcs_ros.core.integration import MODES, simulate
from lbcs_ros.core.potentials import FloatArray, LyapunovField
from lbcs_ros.core.record import Run
from lbcs_ros.core.stall import EscapeSettings, StallSettings
from lbcs_ros.core.switching import (
    DetectionRegion,
    DetectionRule,
    HierarchicalRule,
    SwitchingRule,
)
from lbcs_ros.core.system import System
from lbcs_ros.core.vehicles import protective_radius
from lbcs_ros.io.files import read_yaml
from lbcs_ros.io.limits import MAX_NUMBER, MAX_STEPS_PER_RUN
from lbcs_ros.planning.landmarks import (
    LandmarkPlan,
    PathRule,
    PlanningSettings,
    plan_landmarks,
    plan_record,
    plan_scenario,
)
from lbcs_ros.planning.paths import PlannedPath

MODELS = ("point_mass", "car")
RULES = ("hierarchical", "detection", "planned")
STEERING = ("paper", "feasible")
_MAX_PLACEMENT_TRIES = 10_000
REQUIRED = None  # a Leaf default: the file must give it (or it follows from other keys)

_KEYS: dict[str, tuple[str, ...]] = {
    "": ("name", "description", "model", "rule", "start", "target", "robot_radius", "car",
         "landmarks", "obstacles", "gains", "detection", "integration", "stall", "escape",
         "planning", "limits"),
    "target": ("position", "radius"),
    "car": ("eta", "l", "clearance", "v_max", "chi", "phi_max", "steering"),
    "gains": ("mu", "varphi", "alpha", "gamma", "beta", "lambda", "epsilon"),
    "detection": ("range", "half_angle"),
    "integration": ("mode", "dt", "t_final", "safe_fraction", "stop_at_target", "max_steps"),
    "random": ("count", "seed", "area", "radius", "min_gap"),
    "stall": ("enabled", "speed", "gradient", "dwell"),
    "escape": ("enabled", "alpha", "margin", "release", "attempts"),
    "planning": ("enabled", "margin", "spacing", "capture", "alpha", "replan"),
    "limits": ("max_accel", "max_decel"),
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
LEAVES: dict[str, Leaf] = {
    "name": Leaf("text"), "description": Leaf("text", ""),
    "model": Leaf("choice", choices=MODELS), "rule": Leaf("choice", choices=RULES),
    "start": Leaf("vector", size=3), "target.position": Leaf("vector", size=2),
    "target.radius": Leaf("number", **_POSITIVE),
    "robot_radius": Leaf("number", **_POSITIVE),  # the car's protective radius r_v if unset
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
}


def scenario_leaves(model: str, rule: str) -> dict[str, Leaf]:
    """The schema's leaves that a scenario of this model and rule can hold."""
    return {key: leaf for key, leaf in LEAVES.items() if leaf.only in ("", model, rule)}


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


@dataclass(frozen=True)
class Integration:
    mode: str
    dt: float
    t_final: float
    safe_fraction: float
    stop_at_target: bool
    max_steps: int = MAX_STEPS_PER_RUN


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
    warnings: tuple[str, ...] = ()
    """One line each: what the file allows but the run may not like (e.g. a detection
    world's landmark in an obstacle's reach)."""

    @property
    def plan(self) -> PlannedPath | None:
        """The planned path the landmarks lie on (None if the landmarks were not planned)."""
        return self.landmark_plan.path if self.landmark_plan is not None else None

    def field(self, target: tuple[float, float] | None = None) -> LyapunovField:
        """The world's L1p/L2p functions (11)/(25), for this or another target."""
        o = self.obstacles
        return LyapunovField(target if target is not None else self.target, self.gains.gamma,
                             self.gains.epsilon, o[:, :2], o[:, 2], np.asarray(self.gains.beta),
                             self.robot_radius)

    def build_system(self) -> System:
        """The closed loop of this scenario."""
        field = self.field()
        rule: SwitchingRule
        if self.rule == "hierarchical":
            rule = HierarchicalRule(
                self.start[:2], self.landmarks[:, :2], self.target, self.gains.alpha)
        elif self.rule == "planned":
            target = self.target

            def replan(x: float, y: float, attempt: int) -> LandmarkPlan | None:
                try:
                    plan = plan_landmarks(self, (x, y), target, attempt)
                except ScenarioError:  # over MAX_PLANNED_LANDMARKS at spacing / k: no replan
                    return None
                return plan if isinstance(plan, LandmarkPlan) else None

            rule = PathRule(self.start[:2], self.landmarks[:, :2], self.target, self.gains.alpha,
                            self.planning.capture, replan, self.planning.replan)
        else:
            assert self.detection is not None
            rule = DetectionRule(self.landmarks[:, :2], self.target, self.detection,
                                 self.gains.lam)
        if self.car is None:
            law = LawData(POINT_MASS_LAW, mu=float(self.gains.mu),
                          varphi=float(self.gains.varphi))
        else:
            car = self.car
            law = LawData(FEASIBLE_LAW if car.steering == "feasible" else STEERING_LAW,
                          eta=float(car.eta), v_max=float(car.v_max), chi=float(car.chi),
                          rho=float(car.rho), speed_limit=float(car.v_max))
        return System(field, rule, law, self.target, self.target_radius)

    def run(self, mode: str | None = None, dt: float | None = None,
            t_final: float | None = None) -> Run:
        """Simulate with the file's integration settings unless overridden."""
        integ = self.integration
        run = simulate(self.build_system(), self.start, dt or integ.dt, t_final or integ.t_final,
                       mode or integ.mode, integ.safe_fraction, integ.stop_at_target,
                       self.stall, self.escape, self.limits)
        run.world = self.world()
        replans = run.notes.get("replans")
        if replans is not None:
            run.world["replans"] = [{"at": r["at"], "first_p": r["first_p"],
                                     **plan_record(r["plan"])} for r in replans]
        return run

    def to_mapping(self) -> dict[str, Any]:
        """This scenario as a mapping `parse_scenario` accepts, random worlds resolved.

        Recordings carry it (topic lbcs/scenario), so a bag can be replayed through the
        same closed loop it was made with.
        """
        g = self.gains
        gains: dict[str, Any] = {"mu": g.mu, "varphi": g.varphi, "gamma": g.gamma,
                                 "epsilon": g.epsilon}
        if self.rule in ("hierarchical", "planned"):
            gains["alpha"] = list(g.alpha)
        else:
            gains["lambda"] = g.lam
        if len(self.obstacles):
            gains["beta"] = list(g.beta)
        i = self.integration
        out: dict[str, Any] = {
            "name": self.name, "description": self.description, "model": self.model,
            "rule": self.rule, "start": list(self.start),
            "target": {"position": list(self.target), "radius": self.target_radius},
            "robot_radius": self.robot_radius,
            "landmarks": self.landmarks.tolist(), "obstacles": self.obstacles.tolist(),
            "gains": gains,
            "integration": {"mode": i.mode, "dt": i.dt, "t_final": i.t_final,
                            "safe_fraction": i.safe_fraction, "stop_at_target": i.stop_at_target},
        }
        if i.max_steps != MAX_STEPS_PER_RUN:  # only then: recordings stay as they were
            out["integration"]["max_steps"] = i.max_steps
        out["stall"] = dataclasses.asdict(self.stall)
        out["escape"] = dataclasses.asdict(self.escape)
        out["planning"] = dataclasses.asdict(self.planning)
        if self.limits.enabled:  # only then: recordings of runs without them stay as they were
            out["limits"] = dataclasses.asdict(self.limits)
        if self.car is not None:
            c = self.car
            out["car"] = {"eta": c.eta, "l": c.l, "clearance": list(c.clearance),
                          "v_max": c.v_max, "chi": c.chi, "phi_max": c.phi_max,
                          "steering": c.steering}
        if self.detection is not None:
            out["detection"] = {"range": self.detection.range_,
                                "half_angle": self.detection.half_angle}
        return out

    def world(self) -> dict[str, Any]:
        """The resolved world as plain data (JSON), for CSV headers, bags and plots."""
        out: dict[str, Any] = {
            "name": self.name, "model": self.model, "rule": self.rule,
            "start": list(self.start), "target": [*self.target, self.target_radius],
            "robot_radius": self.robot_radius,
            "landmarks": self.landmarks.tolist(), "obstacles": self.obstacles.tolist(),
        }
        if self.detection is not None:
            out["detection"] = {"range": self.detection.range_,
                                "half_angle": self.detection.half_angle}
        if self.car is not None:
            out["car"] = {"eta": self.car.eta, "l": self.car.l, "phi_max": self.car.phi_max,
                          "v_max": self.car.v_max, "steering": self.car.steering}
        if self.landmark_plan is not None:
            out["plan"] = plan_record(self.landmark_plan)
        return out


def _base_alpha(rule: str, gains: Gains) -> float:
    """alpha of planned landmarks by default: lambda (detection) or the largest alpha."""
    return gains.lam if rule == "detection" else max(gains.alpha)


def _inside(point: Sequence[float], obstacles: FloatArray, robot_radius: float) -> str | None:
    """"inside obstacles[k] (...)" if the robot's disk at `point` overlaps one, else None."""
    reach = obstacles[:, 2] + robot_radius
    w = 0.5 * ((point[0] - obstacles[:, 0]) ** 2 + (point[1] - obstacles[:, 1]) ** 2 - reach**2)
    inside = np.flatnonzero(w <= 0.0)
    if not inside.size:
        return None
    k = int(inside[0])
    return f"inside obstacles[{k}] (W_{k + 1} = {w[k]:.6g} <= 0, counting the robot radius)"


def _check_outside(point: Sequence[float], what: str, obstacles: FloatArray,
                   robot_radius: float) -> None:
    """ScenarioError naming `what` if the robot's disk at `point` overlaps an obstacle."""
    reason = _inside(point, obstacles, robot_radius)
    if reason is not None:
        raise ScenarioError(what, reason)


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
    if model == "car":
        car = _car(_mapping(_require(root, "car", ""), "car"))
        robot_radius = (car.protective_radius if "robot_radius" not in root else
                        _leaf(root["robot_radius"], "robot_radius"))
    else:
        if "car" in root:
            raise ScenarioError("car", "only for model: car")
        robot_radius = _leaf(_require(root, "robot_radius", ""), "robot_radius")

    obstacles = _disks(root.get("obstacles", []), "obstacles", robot_radius, start[:2], target,
                       None, positive_radius=True)
    landmarks = _disks(root.get("landmarks", []), "landmarks", robot_radius, start[:2], target,
                       obstacles, positive_radius=False)
    n, q = len(landmarks), len(obstacles)

    detection = None
    if rule == "detection":
        det = _mapping(_require(root, "detection", ""), "detection")
        _check_keys(det, "detection", "detection")
        detection = DetectionRegion(
            _leaf(_require(det, "range", "detection"), "detection.range"),
            _leaf(_require(det, "half_angle", "detection"), "detection.half_angle"))
    elif "detection" in root:
        raise ScenarioError("detection", "only for rule: detection")

    gains = _gains(_mapping(_require(root, "gains", ""), "gains"), rule, n, q)
    integ = _integration(_mapping(_require(root, "integration", ""), "integration"))
    stall = _stall(_mapping(root.get("stall", {}), "stall"))
    default_alpha = _base_alpha(rule, gains)
    escape = _escape(_mapping(root.get("escape", {}), "escape"), default_alpha)
    planning = _planning(_mapping(root.get("planning", {}), "planning"), default_alpha)
    limits = _limits(_mapping(root.get("limits", {}), "limits"))
    if planning.enabled and escape.enabled:
        raise ScenarioError("escape.enabled", "not with planning.enabled (a planned run "
                            "replans on a stall: planning.replan)")
    # A landmark in an obstacle's reach is never reached (the barrier of (25)); planned runs
    # replace the landmarks. The detection rule only steers by its landmarks (39), and the
    # paper's random landmarks are not kept out of the obstacles: there it is a warning.
    hand_placed = () if planning.enabled else enumerate(landmarks)
    for what, point in (("start", start[:2]), ("target.position", target)):
        _check_outside(point, what, obstacles, robot_radius)
    warnings: list[str] = []
    for i, lm in hand_placed:
        if rule != "detection":
            _check_outside(lm[:2], f"landmarks[{i}]", obstacles, robot_radius)
        elif (reason := _inside(lm[:2], obstacles, robot_radius)):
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
        limits=limits, warnings=tuple(warnings))
    if not planning.enabled:
        scenario.build_system()  # the rules' own checks (e.g. a landmark beyond the target)
    _check_steps(integ)  # last of the checks, before any work (planning is work)
    return plan_scenario(scenario) if planning.enabled else scenario


# --- field checks -------------------------------------------------------------------------


def _mapping(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ScenarioError(where, f"must be a mapping, got {_kind(value)}")
    return value


def _kind(value: Any) -> str:
    return "nothing" if value is None else type(value).__name__


def unknown_key_hint(key: Any, allowed: Sequence[str]) -> str:
    """The tail of an "unknown key" error: the nearest allowed key, else all of them."""
    near = difflib.get_close_matches(str(key), allowed, n=1)
    return f" (did you mean '{near[0]}'?)" if near else f" (allowed: {', '.join(allowed)})"


def _check_keys(mapping: dict[str, Any], schema: str, where: str) -> None:
    allowed = _KEYS[schema]
    for key in mapping:
        if key not in allowed:
            hint = unknown_key_hint(key, allowed)
            name = str(key) if str(key).isprintable() else repr(str(key))  # one line
            raise ScenarioError(f"{where}.{name}" if where else name, f"unknown key{hint}")


def _require(mapping: dict[str, Any], key: str, where: str) -> Any:
    if key not in mapping:
        raise ScenarioError(f"{where}.{key}" if where else key, "missing")
    return mapping[key]


def _choice(mapping: dict[str, Any], key: str, options: tuple[str, ...]) -> str:
    value = _require(mapping, key, "")
    if value not in options:
        raise ScenarioError(key, f"must be one of {', '.join(options)}, got {value!r}")
    return str(value)


def _number(value: Any, where: str, lo: float | None = None, hi: float | None = None,
            lo_open: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ScenarioError(where, f"must be a number, got {_kind(value)} {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise ScenarioError(where, f"must be finite, got {x}")
    if abs(x) > MAX_NUMBER:  # squares and products of the potentials stay finite
        raise ScenarioError(where, f"must be within +-{MAX_NUMBER:g}, got {x:g}")
    if lo is not None and (x <= lo if lo_open else x < lo):
        raise ScenarioError(where, f"must be {'>' if lo_open else '>='} {lo:g}, got {x:g}")
    if hi is not None and x > hi:
        raise ScenarioError(where, f"must be <= {hi:g}, got {x:g}")
    return x


def _leaf(value: Any, key: str) -> float:
    """A number of the schema, in its leaf's range."""
    leaf = LEAVES[key]
    return _number(value, key, lo=leaf.lo, hi=leaf.hi, lo_open=leaf.lo_open)


def _whole(value: Any, where: str, lo: int) -> int:
    if isinstance(value, float) and value.is_integer() and abs(value) < 2.0**63:
        value = int(value)  # `1e5` is a float by YAML 1.2, and a whole number
    if isinstance(value, bool) or not isinstance(value, int) or value < lo:
        raise ScenarioError(where, f"must be a whole number >= {lo}, got {value!r}")
    return value


def _vector(value: Any, where: str, size: int) -> list[float]:
    if not isinstance(value, list | tuple) or len(value) != size:
        raise ScenarioError(where, f"must be a list of {size} numbers, got {value!r}")
    return [_number(v, f"{where}[{i}]") for i, v in enumerate(value)]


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


def _gains(g: dict[str, Any], rule: str, n: int, q: int) -> Gains:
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
    if q:
        beta = _per_item(_require(g, "beta", "gains"), "gains.beta", q)
    epsilon = _leaf(g.get("epsilon", LEAVES["gains.epsilon"].default), "gains.epsilon")
    if q and epsilon == 0.0:
        raise ScenarioError("gains.epsilon", "must be > 0 with obstacles (H of (23))")
    return Gains(
        mu=_leaf(g.get("mu", LEAVES["gains.mu"].default), "gains.mu"),
        varphi=_leaf(g.get("varphi", LEAVES["gains.varphi"].default), "gains.varphi"),
        alpha=alpha,
        gamma=_leaf(_require(g, "gamma", "gains"), "gains.gamma"),
        beta=beta, lam=lam, epsilon=epsilon)


def _flag(mapping: dict[str, Any], key: str, where: str, default: bool) -> bool:
    value = mapping.get(key, default)
    if not isinstance(value, bool):
        raise ScenarioError(f"{where}.{key}", f"must be true or false, got {value!r}")
    return value


def _stall(m: dict[str, Any]) -> StallSettings:
    """Local-minimum detection (on by default): slow and flat for `dwell` seconds."""
    _check_keys(m, "stall", "stall")
    d = StallSettings()
    return StallSettings(
        enabled=_flag(m, "enabled", "stall", d.enabled),
        speed=_leaf(m.get("speed", d.speed), "stall.speed"),
        gradient=_leaf(m.get("gradient", d.gradient), "stall.gradient"),
        dwell=_leaf(m.get("dwell", d.dwell), "stall.dwell"))


def _escape(m: dict[str, Any], default_alpha: float) -> EscapeSettings:
    """The escape from a local minimum through a virtual landmark (off by default)."""
    _check_keys(m, "escape", "escape")
    d = EscapeSettings()
    attempts = _whole(m.get("attempts", d.attempts), "escape.attempts", 1)
    return EscapeSettings(
        enabled=_flag(m, "enabled", "escape", d.enabled),
        alpha=_leaf(m.get("alpha", default_alpha), "escape.alpha"),
        margin=_leaf(m.get("margin", d.margin), "escape.margin"),
        release=_leaf(m.get("release", d.release), "escape.release"),
        attempts=attempts)


def _planning(m: dict[str, Any], default_alpha: float) -> PlanningSettings:
    """Planned landmarks (off by default): `lbcs_ros.planning.landmarks`."""
    _check_keys(m, "planning", "planning")
    d = PlanningSettings()
    replan = _whole(m.get("replan", d.replan), "planning.replan", 0)
    return PlanningSettings(
        enabled=_flag(m, "enabled", "planning", d.enabled),
        margin=_leaf(m.get("margin", d.margin), "planning.margin"),
        spacing=_leaf(m.get("spacing", d.spacing), "planning.spacing"),
        capture=_leaf(m.get("capture", d.capture), "planning.capture"),
        alpha=_leaf(m.get("alpha", default_alpha), "planning.alpha"),
        replan=replan)


def _limits(m: dict[str, Any]) -> AccelerationLimits:
    """Acceleration limits of the sampled loop and the controller node (off by default)."""
    _check_keys(m, "limits", "limits")
    return AccelerationLimits(
        **{key: _leaf(m.get(key, LEAVES[f"limits.{key}"].default), f"limits.{key}")
           for key in _KEYS["limits"]})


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
    return Integration(mode=str(mode), dt=dt, t_final=t_final, max_steps=max_steps,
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
        return _random_disks(_mapping(value["random"], f"{where}.random"), f"{where}.random",
                             robot_radius, start, target, obstacles, positive_radius)
    if value is None:
        value = []
    if not isinstance(value, list):
        raise ScenarioError(where, f"must be a list of [x, y, r], got {_kind(value)}")
    rows = []
    for i, item in enumerate(value):
        x, y, r = _vector(item, f"{where}[{i}]", 3)
        if r < 0.0 or (positive_radius and r == 0.0):
            bound = ">" if positive_radius else ">="
            raise ScenarioError(f"{where}[{i}]", f"radius must be {bound} 0, got {r:g}")
        rows.append((x, y, r))
    return np.asarray(rows, dtype=float).reshape(-1, 3)


def _random_disks(spec: dict[str, Any], where: str, robot_radius: float, start: list[float],
                  target: list[float], obstacles: FloatArray | None,
                  positive_radius: bool) -> FloatArray:
    """Draw disks from `spec`'s seed.

    Obstacles keep `min_gap` (default: the robot's diameter) clear of the start, the target
    and each other; landmarks lie outside every obstacle's reach r_o + r_a, by `min_gap`
    (default 0), so each one can be reached.
    """
    _check_keys(spec, "random", where)
    count = _whole(_require(spec, "count", where), f"{where}.count", 0)
    seed = _whole(_require(spec, "seed", where), f"{where}.seed", 0)
    xmin, xmax, ymin, ymax = _vector(_require(spec, "area", where), f"{where}.area", 4)
    if not (xmin < xmax and ymin < ymax):
        raise ScenarioError(f"{where}.area", "must be [xmin, xmax, ymin, ymax] with min < max")
    radius = spec.get("radius", 0.5)
    if isinstance(radius, list | tuple):
        rmin, rmax = _vector(radius, f"{where}.radius", 2)
    else:
        rmin = rmax = _number(radius, f"{where}.radius")
    if rmin > rmax or rmin < 0.0 or (positive_radius and rmin == 0.0):
        raise ScenarioError(f"{where}.radius", "must be > 0 (or [min, max] with 0 < min <= max)")
    default_gap = 2.0 * robot_radius if obstacles is None else 0.0
    gap = _number(spec.get("min_gap", default_gap), f"{where}.min_gap", lo=0.0)
    rng = np.random.default_rng(seed)
    placed: list[tuple[float, float, float]] = []
    # As floats, (x, y, r_o + r_a + gap): a sweep tests thousands of draws a second.
    avoid = [(float(o[0]), float(o[1]), o[2] + robot_radius + gap)
             for o in (obstacles if obstacles is not None else ())]
    for _ in range(_MAX_PLACEMENT_TRIES):
        if len(placed) == count:
            break
        x = float(rng.uniform(xmin, xmax))
        y = float(rng.uniform(ymin, ymax))
        r = float(rng.uniform(rmin, rmax)) if rmax > rmin else rmin
        if obstacles is None:  # placing obstacles
            clear = r + robot_radius + gap
            if math.dist((x, y), start) <= clear or math.dist((x, y), target) <= clear:
                continue
            if any(math.dist((x, y), p[:2]) <= r + p[2] + gap for p in placed):
                continue
        elif any(math.hypot(x - ox, y - oy) <= reach for ox, oy, reach in avoid):
            continue
        placed.append((x, y, r))
    if len(placed) < count:
        raise ScenarioError(where, f"placed only {len(placed)} of {count} after "
                            f"{_MAX_PLACEMENT_TRIES} draws; enlarge the area or shrink "
                            "radius/min_gap")
    return np.asarray(placed, dtype=float).reshape(-1, 3)
