# SPDX-License-Identifier: Apache-2.0
"""Switching rules: the hierarchical rule (12)/(26) and detection with rule (39).

Both are pure functions of the position (and, for (12), of the fixed start x(t0)), so a
process that restarts mid-run selects the same subsystem. Each rule hands the kernels a
`RuleData`: its subsystems as table rows [p, landmark, alpha, xl, yl] in the order the rule
walks them, and a small state (the path rule's landmark, the escape's virtual landmark);
the compiled `select` returns a row: -1 for no landmark, -2 for the virtual landmark.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.core.jit import jit
from lbcs_ros.core.potentials import NO_LANDMARK, FloatArray, Subsystem

HIERARCHICAL, DETECTION, PATH = 0, 1, 2
# Columns of RuleData.table.
P, LANDMARK, ALPHA, XL, YL = 0, 1, 2, 3, 4
NONE_ROW, VIRTUAL_ROW = -1, -2
# RuleData.state: the path rule's index; the escape's virtual landmark (active flag, position,
# alpha, p, release radius, release distance to the target).
INDEX, V_ACTIVE, V_X, V_Y, V_ALPHA, V_P, V_RELEASE, V_RELEASE_DISTANCE = range(8)


class RuleData(NamedTuple):
    """A switching rule as the kernels take it (see the module docstring)."""

    kind: int
    x0: float
    y0: float
    keys: FloatArray  # hierarchical: sorted d_LMp (8); detection: sorted d_p of (39)
    table: FloatArray
    range_: float
    half_angle: float
    tx: float
    ty: float
    capture: float
    state: FloatArray


def rule_data(kind: int, table: FloatArray, keys: FloatArray | None = None,
              start: tuple[float, float] = (0.0, 0.0), target: tuple[float, float] = (0.0, 0.0),
              range_: float = 0.0, half_angle: float = 0.0, capture: float = 0.0) -> RuleData:
    """A `RuleData` with every field of the kernels' types (one compiled specialization)."""
    return RuleData(kind, float(start[0]), float(start[1]),
                    np.ascontiguousarray(keys if keys is not None else np.zeros(0), dtype=float),
                    np.ascontiguousarray(table, dtype=float).reshape(-1, 5), float(range_),
                    float(half_angle), float(target[0]), float(target[1]), float(capture),
                    np.zeros(8))


def subsystem_table(subs: Sequence[Subsystem]) -> FloatArray:
    return np.array([[s.p, s.landmark, s.alpha, s.xl, s.yl] for s in subs], dtype=float)


class SwitchingRule(Protocol):
    """Chooses the subsystem in force at a position."""

    # Landmark ids 0..n-1 in scenario order, then the target as id n: shape (n + 1, 2).
    positions: FloatArray
    data: RuleData

    def select(self, x: float, y: float) -> Subsystem: ...

    def subsystem_of(self, landmark: int) -> Subsystem: ...


def landmark_at(rule: SwitchingRule, x: float, y: float, tolerance: float = 1e-9) -> int:
    """The id of the landmark (or target, id n) at (x, y), or -1 if none is there.

    Nodes pass the action landmark as a point; this maps it back to its subsystem.
    """
    gap = np.hypot(rule.positions[:, 0] - x, rule.positions[:, 1] - y)
    best = int(np.argmin(gap))
    return best if gap[best] <= tolerance * max(1.0, abs(x), abs(y)) else -1


@jit
def wrap(angle: float) -> float:
    """`angle` wrapped into (-pi, pi]."""
    return math.pi - (math.pi - angle) % (2.0 * math.pi)



@jit
def bisect_right(keys: FloatArray, d: float) -> int:
    """How many of the sorted `keys` are <= d (NaN: all of them, as `bisect.bisect_right`)."""
    lo = 0
    hi = keys.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if d < keys[mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo


@jit
def hierarchical_subsystem(rule: RuleData, x: float, y: float) -> int:
    """Rule (12)/(26): subsystem p while d_LM(p-1) <= d < d_LMp, d = |x - x(t0)|."""
    return bisect_right(rule.keys, math.hypot(x - rule.x0, y - rule.y0))


@jit
def detected(lx: float, ly: float, d_p: float, x: float, y: float, d_robot: float, phi: float,
             range_: float, half_angle: float) -> bool:
    """Def. 8.1: the landmark at (lx, ly), d_p from the target, is in the detection region.

    `d_robot` = |x - x_target|, `phi` the bearing from the robot to the target. The bearing
    difference is wrapped into (-pi, pi] (a literal |Psi_p - Phi| fails across the +-pi cut),
    and a landmark at the robot's own position counts as inside the sector.
    """
    if not d_p <= d_robot:  # 3: no farther from the target than the robot
        return False
    dx = lx - x
    dy = ly - y
    if not (-range_ <= dx <= range_ and -range_ <= dy <= range_):  # 2, cheapest first
        return False
    dist = math.hypot(dx, dy)
    if not dist <= range_:  # 2: in range (NaN fails)
        return False
    if dist == 0.0:
        return True
    return abs(wrap(math.atan2(dy, dx) - phi)) <= half_angle  # 1: within psi of the target


@jit
def action_landmark(rule: RuleData, x: float, y: float) -> int:
    """Rule (39): the detected candidate nearest the target (its table row), or -1.

    The table is sorted by d_p = |U - x_LMp| (stable: the lowest id first on ties), so the
    first detected row is the action landmark, and the walk ends at the first d_p beyond
    the robot's own distance to the target (condition 3 of Def. 8.1).
    """
    d_robot = math.hypot(x - rule.tx, y - rule.ty)
    phi = math.atan2(rule.ty - y, rule.tx - x)
    t = rule.table
    for k in range(t.shape[0]):
        if rule.keys[k] > d_robot:
            break
        if detected(t[k, XL], t[k, YL], rule.keys[k], x, y, d_robot, phi, rule.range_,
                    rule.half_angle):
            return k
    return NONE_ROW


@jit
def detected_rows(rule: RuleData, x: float, y: float) -> np.ndarray:
    """Def. 8.1 for every row of a detection rule's table."""
    d_robot = math.hypot(x - rule.tx, y - rule.ty)
    phi = math.atan2(rule.ty - y, rule.tx - x)
    t = rule.table
    out = np.zeros(t.shape[0], dtype=np.bool_)
    for k in range(t.shape[0]):
        out[k] = detected(t[k, XL], t[k, YL], rule.keys[k], x, y, d_robot, phi, rule.range_,
                          rule.half_angle)
    return out


@jit
def path_landmark(rule: RuleData, x: float, y: float) -> int:
    """Path order: the active landmark, after advancing past those within `capture`."""
    t = rule.table
    n = t.shape[0] - 1
    index = int(rule.state[INDEX])
    while index < n and math.hypot(x - t[index, XL], y - t[index, YL]) <= rule.capture:
        index += 1
    rule.state[INDEX] = index
    return index


@jit
def select(rule: RuleData, x: float, y: float) -> int:
    """The table row of the subsystem in force at (x, y) (-1: none, -2: virtual landmark).

    A virtual landmark (the escape, `lbcs_ros.core.stall`) holds until the robot is within
    its release radius, or nearer the target than the release distance; then the rule.
    """
    s = rule.state
    if s[V_ACTIVE] != 0.0:
        if not (math.hypot(x - s[V_X], y - s[V_Y]) <= s[V_RELEASE]
                or math.hypot(x - rule.tx, y - rule.ty) < s[V_RELEASE_DISTANCE]):
            return VIRTUAL_ROW
        s[V_ACTIVE] = 0.0
    if rule.kind == HIERARCHICAL:
        return hierarchical_subsystem(rule, x, y)
    if rule.kind == DETECTION:
        return action_landmark(rule, x, y)
    return path_landmark(rule, x, y)


@jit
def subsystem(rule: RuleData, row: int) -> tuple[int, int, float, float, float]:
    """(p, landmark, alpha, xl, yl) of a row `select` returned."""
    if row == NONE_ROW:
        return 0, -1, 0.0, 0.0, 0.0
    if row == VIRTUAL_ROW:
        s = rule.state
        return int(s[V_P]), -2, s[V_ALPHA], s[V_X], s[V_Y]
    t = rule.table
    return int(t[row, P]), int(t[row, LANDMARK]), t[row, ALPHA], t[row, XL], t[row, YL]


class TableRule:
    """What the three rules share: the table, its `Subsystem`s, and `select`."""

    data: RuleData
    positions: FloatArray

    def _set_table(self, subs: Sequence[Subsystem]) -> None:
        self.rows = list(subs)
        self._by_landmark = {sub.landmark: sub for sub in subs}

    def select(self, x: float, y: float) -> Subsystem:
        """The subsystem in force at (x, y) (compiled `select`)."""
        row = select(self.data, float(x), float(y))
        return self.rows[row] if row >= 0 else NO_LANDMARK

    def subsystem_of(self, landmark: int) -> Subsystem:
        """The subsystem whose attracting landmark is `landmark`."""
        return self._by_landmark.get(landmark, NO_LANDMARK) if landmark >= 0 else NO_LANDMARK


class HierarchicalRule(TableRule):
    """Rule (12)/(26): subsystem p is active while d_LM(p-1) <= d < d_LMp.

    d is the distance of the robot from its start x(t0); landmarks are ranked by their
    distance d_LMp from the start (8), and the target is landmark n+1.
    """

    def __init__(self, start: tuple[float, float], landmarks: FloatArray,
                 target: tuple[float, float], alpha: Sequence[float]) -> None:
        n = len(landmarks)
        if len(alpha) != n + 1:
            raise ScenarioError("gains.alpha", f"needs {n + 1} values (landmarks, then target)")
        self.x0, self.y0 = float(start[0]), float(start[1])
        self.positions = np.vstack([np.asarray(landmarks, dtype=float).reshape(-1, 2),
                                    np.asarray([target], dtype=float)])
        d_target = math.hypot(target[0] - self.x0, target[1] - self.y0)
        d_lm = [math.hypot(lx - self.x0, ly - self.y0) for lx, ly in landmarks]
        for i, d in enumerate(d_lm):
            if d >= d_target:
                raise ScenarioError(
                    f"landmarks[{i}]",
                    f"is {d:.6g} from the start, not nearer than the target ({d_target:.6g}); "
                    "the hierarchical rule (12) needs d_LM1 < ... < d_LM(n+1)",
                )
        order = sorted(range(n), key=lambda i: d_lm[i])
        self.order = order
        self.thresholds = [d_lm[i] for i in order]
        self.subsystems = [
            Subsystem(p=k + 1, landmark=i, alpha=float(alpha[i]),
                      xl=float(landmarks[i][0]), yl=float(landmarks[i][1]))
            for k, i in enumerate(order)
        ] + [Subsystem(p=n + 1, landmark=n, alpha=float(alpha[n]),
                       xl=float(target[0]), yl=float(target[1]))]
        self._set_table(self.subsystems)
        self.data = rule_data(HIERARCHICAL, subsystem_table(self.subsystems),
                              np.asarray(self.thresholds, dtype=float), start=(self.x0, self.y0),
                              target=target)


@dataclass(frozen=True)
class DetectionRegion:
    """Def. 8.1: a sector of range `range_` and half angle `half_angle`, aimed at the target."""

    range_: float
    half_angle: float

    def detected(
        self, x: float, y: float, landmarks: FloatArray, target: tuple[float, float]
    ) -> np.ndarray:
        """Mask of the landmarks (rows of `landmarks`) in the detection region at (x, y)."""
        return DetectionRule(landmarks, target, self, 0.0).detected(x, y)[:-1]


class DetectionRule(TableRule):
    """Rule (39): alpha = lambda for the detected landmark nearest the target, 0 otherwise.

    Candidates are the n landmarks and the target itself (landmark n+1, id n). With none
    detected, no landmark attracts (`NO_LANDMARK`, p = 0).
    """

    def __init__(self, landmarks: FloatArray, target: tuple[float, float],
                 region: DetectionRegion, lam: float) -> None:
        self.target = (float(target[0]), float(target[1]))
        self.positions = np.vstack([np.asarray(landmarks, dtype=float).reshape(-1, 2),
                                    np.asarray([self.target])])
        self.region = region
        self.lam = float(lam)
        # d_p of (39) per candidate, sorted by it (stable); floats, not numpy rows: it is fast.
        points = self.positions.tolist()
        d = [math.hypot(px - self.target[0], py - self.target[1]) for px, py in points]
        self.to_target = np.array(d)
        self.order = sorted(range(len(points)), key=d.__getitem__)
        subs = [Subsystem(p=i + 1, landmark=i, alpha=self.lam, xl=px, yl=py)
                for i, (px, py) in enumerate(points)]
        self._set_table([subs[i] for i in self.order])
        self.data = rule_data(DETECTION, subsystem_table(self.rows), self.to_target[self.order],
                              target=self.target, range_=region.range_,
                              half_angle=region.half_angle)

    def detected(self, x: float, y: float) -> np.ndarray:
        """Mask over landmark ids 0..n (n is the target) of the detected set M."""
        mask = np.zeros(len(self.positions), dtype=bool)
        mask[self.order] = detected_rows(self.data, float(x), float(y))
        return mask
