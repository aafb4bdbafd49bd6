# SPDX-License-Identifier: Apache-2.0
"""The world a run was simulated in, read from `Run.world` for plotting.

`Run.world` is plain JSON (the CSV's first line, or what a bag exporter fills in): this
module checks it once and gives the panels arrays, the paper's landmark numbering and
the detection rule of Def. 8.1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.core.motion import motion_data, moving_centre
from lbcs_ros.core.potentials import FloatArray
from lbcs_ros.core.record import Run
from lbcs_ros.core.switching import DetectionRegion, DetectionRule, HierarchicalRule
from lbcs_ros.scenario.moving import parse_moving
from lbcs_ros.viz.errors import PlotError


@dataclass(frozen=True)
class CarShape:
    """Section 9: axle distance eta (along the heading), axle length l, limits."""

    eta: float
    l: float  # noqa: E741 - the paper's name for the axle length
    phi_max: float
    v_max: float


@dataclass(frozen=True)
class PlanShape:
    """A planned path (polyline) and its landmarks, both (k, 2); `at` is where a replan
    started (None for the first plan); its subsystems are p = first_p, ... (the target last).
    """

    path: FloatArray
    landmarks: FloatArray
    at: tuple[float, float] | None = None
    first_p: int = 1


@dataclass(frozen=True)
class World:
    """Landmarks and obstacles are (n, 3) arrays of [x, y, r]; the target is [x, y, r].

    `plans`: the planned path of a run with planned landmarks, then one per replan.
    """

    name: str
    model: str
    rule: str
    start: tuple[float, float, float] | None
    target: tuple[float, float, float] | None
    robot_radius: float
    landmarks: FloatArray
    obstacles: FloatArray
    detection: tuple[float, float] | None
    car: CarShape | None
    plans: tuple[PlanShape, ...] = ()
    map_file: str | None = None  # the map_server YAML of a scenario's `map:` section
    unknown_is_occupied: bool = True
    # Moving obstacles (issue 20): each one's centres at the run's rows, and its radius.
    moving_tracks: tuple[FloatArray, ...] = ()
    moving_radii: tuple[float, ...] = ()
    unknown_obstacles: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    scan_points: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))
    """The returns of the run's last simulated scan (a scenario with `lidar`)."""

    @property
    def n(self) -> int:
        return len(self.landmarks)

    def numbers(self) -> list[int]:
        """The paper's number of each landmark id 0..n-1.

        Hierarchical rule: its rank p by distance from the start (8), as in Figs. 3a/4a/9a;
        detection rule: id + 1, which is the p of rule (39).
        """
        n = self.n
        if self.rule != "hierarchical" or self.start is None or self.target is None or n == 0:
            return list(range(1, n + 1))
        try:
            order = HierarchicalRule(self.start[:2], self.landmarks[:, :2], self.target[:2],
                                     [0.0] * (n + 1)).order
        except ScenarioError:  # a world the rule rejects: rank by distance ourselves
            d = np.hypot(self.landmarks[:, 0] - self.start[0], self.landmarks[:, 1] - self.start[1])
            order = [int(i) for i in np.argsort(d, kind="stable")]
        rank = [0] * n
        for k, i in enumerate(order):
            rank[i] = k + 1
        return rank

    def landmark_name(self, landmark: int, p: int | None = None) -> str:
        """How the figures name landmark id `landmark` (the target is id n).

        After a replan the ids are the new plan's: subsystem `p` tells which plan it is.
        """
        replans = [k for k, plan in enumerate(self.plans) if plan.at is not None]
        if p is not None and replans:
            plan = max((q for q in self.plans if q.first_p <= p), key=lambda q: q.first_p,
                       default=None)
            if plan is not None and plan.at is not None:
                k = [q.first_p for q in self.plans if q.at is not None].index(plan.first_p) + 1
                i = p - plan.first_p
                return "target" if i >= len(plan.landmarks) else f"landmark {i + 1} of replan {k}"
        if landmark == self.n:
            return "target"
        if 0 <= landmark < self.n:
            return f"landmark {self.numbers()[landmark]}"
        return "no action landmark"

    def detection_rule(self) -> DetectionRule:
        """Def. 8.1 and (39) over this world's landmarks and target."""
        if self.detection is None or self.target is None:
            raise PlotError("panel detection: the run's world has no detection region or target")
        region = DetectionRegion(self.detection[0], self.detection[1])
        return DetectionRule(self.landmarks[:, :2], self.target[:2], region, 1.0)


def _floats(value: Any, where: str, size: int | None = None) -> list[float]:
    if not isinstance(value, list | tuple) or (size is not None and len(value) != size):
        want = f"{size} numbers" if size is not None else "numbers"
        raise PlotError(f"run world: {where}: must be a list of {want}")
    try:
        out = [float(v) for v in value]
    except (TypeError, ValueError):
        raise PlotError(f"run world: {where}: must hold numbers") from None
    if not all(math.isfinite(v) for v in out):
        raise PlotError(f"run world: {where}: must be finite")
    return out


def _disks(value: Any, where: str) -> FloatArray:
    if value is None:
        return np.zeros((0, 3))
    if not isinstance(value, list | tuple):
        raise PlotError(f"run world: {where}: must be a list of [x, y, r]")
    rows = [_floats(item, f"{where}[{i}]", 3) for i, item in enumerate(value)]
    return np.asarray(rows, dtype=float).reshape(-1, 3)


def _points(value: Any, where: str) -> FloatArray:
    if not isinstance(value, list | tuple):
        raise PlotError(f"run world: {where}: must be a list of [x, y]")
    rows = [_floats(item, f"{where}[{i}]", 2) for i, item in enumerate(value)]
    return np.asarray(rows, dtype=float).reshape(-1, 2)


def _plans(w: dict[str, Any]) -> tuple[PlanShape, ...]:
    """The plan and the replans of a run's world ({"path", "landmarks"}, "at" for a replan)."""
    entries = ([("plan", w["plan"])] if w.get("plan") is not None else [])
    replans = w.get("replans") or []
    if not isinstance(replans, list):
        raise PlotError("run world: replans: must be a list")
    entries += [(f"replans[{i}]", r) for i, r in enumerate(replans)]
    out = []
    for where, entry in entries:
        if not isinstance(entry, dict):
            raise PlotError(f"run world: {where}: must be {{path, landmarks}}")
        at = entry.get("at")
        point = _floats(at, f"{where}.at", 2) if at is not None else None
        first = entry.get("first_p", 1)
        if isinstance(first, bool) or not isinstance(first, int):
            raise PlotError(f"run world: {where}.first_p: must be a whole number")
        out.append(PlanShape(_points(entry.get("path"), f"{where}.path"),
                             _points(entry.get("landmarks", []), f"{where}.landmarks"),
                             (point[0], point[1]) if point is not None else None, first))
    return tuple(out)


def world_of(run: Run) -> World:
    """The checked world of `run`; an empty world (no landmarks, obstacles or target)
    when the run carries none. Raises PlotError for a malformed one."""
    w = run.world if isinstance(run.world, dict) else {}
    steer = np.asarray(run.columns.get("steering_angle", np.array([])), dtype=float)
    model = str(w.get("model") or ("car" if np.any(np.isfinite(steer)) else "point_mass"))
    start = _floats(w["start"], "start", 3) if w.get("start") is not None else None
    target = _floats(w["target"], "target", 3) if w.get("target") is not None else None
    det = w.get("detection")
    detection = None
    if det is not None:
        if not isinstance(det, dict):
            raise PlotError("run world: detection: must be {range, half_angle}")
        detection_values = _floats([det.get("range"), det.get("half_angle")], "detection", 2)
        detection = (detection_values[0], detection_values[1])
    car = None
    c = w.get("car")
    if c is not None:
        if not isinstance(c, dict):
            raise PlotError("run world: car: must be {eta, l, phi_max, v_max}")
        eta, length, phi_max = _floats(
            [c.get("eta"), c.get("l"), c.get("phi_max", math.atan(2.0))], "car", 3)
        v_max = _floats([c["v_max"]], "car.v_max", 1)[0] if c.get("v_max") is not None \
            else math.inf
        car = CarShape(eta, length, phi_max, v_max)
    radius = w.get("robot_radius", 0.0)
    robot_radius = _floats([radius], "robot_radius", 1)[0] if radius is not None else 0.0
    return World(
        name=str(w.get("name", "")), model=model, rule=str(w.get("rule", "")),
        start=(start[0], start[1], start[2]) if start else None,
        target=(target[0], target[1], target[2]) if target else None,
        robot_radius=robot_radius,
        landmarks=_disks(w.get("landmarks"), "landmarks"),
        obstacles=_disks(w.get("obstacles"), "obstacles"),
        detection=detection, car=car, plans=_plans(w), **_map(w.get("map")),
        unknown_obstacles=_disks(w.get("unknown_obstacles"), "unknown_obstacles"),
        scan_points=_scan_points(w.get("scan")),
        **_moving(w.get("moving_obstacles"), run))


def _moving(value: Any, run: Run) -> dict[str, Any]:
    """The moving obstacles' tracks over the run's times (`lbcs_ros.core.motion`)."""
    if not value:
        return {}
    try:
        moving = parse_moving(value, 0.0, (math.inf, math.inf))
    except ScenarioError as exc:
        raise PlotError(f"run world: {exc}") from None
    motion = motion_data(0, moving)
    times = np.asarray(run.columns.get("t", np.array([0.0])), dtype=float)
    tracks = tuple(np.array([moving_centre(motion, j, float(t))[:2] for t in times])
                   .reshape(-1, 2) for j in range(len(moving)))
    return {"moving_tracks": tracks, "moving_radii": tuple(o.radius for o in moving)}


def _scan_points(value: Any) -> FloatArray:
    if value is None:
        return np.zeros((0, 2))
    if not isinstance(value, dict):
        raise PlotError("run world: scan: must be {scans, replans, last_scan, ...}")
    return _points(value.get("last_scan", []), "scan.last_scan")


def _map(value: Any) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, dict) or not isinstance(value.get("file"), str):
        raise PlotError("run world: map: must be {file, unknown_is_occupied}")
    return {"map_file": value["file"],
            "unknown_is_occupied": value.get("unknown_is_occupied", True) is not False}
