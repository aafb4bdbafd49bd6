# SPDX-License-Identifier: Apache-2.0
"""Switching rules: the hierarchical rule (12)/(26), detection with rule (39), and path order.

The first two are pure functions of the position (and, for (12), of the fixed start
x(t0)), so a process that restarts mid-run selects the same subsystem it had. The path
rule (`PathRule`, for planned landmarks) is stateful: it remembers which landmark is
active, as the escape of `lbcs_ros.core.stall` remembers its virtual landmark; see its
docstring for how a restarted process resumes it.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.core.potentials import NO_LANDMARK, FloatArray, Subsystem


class SwitchingRule(Protocol):
    """Chooses the subsystem in force at a position."""

    # Landmark ids 0..n-1 in scenario order, then the target as id n: shape (n + 1, 2).
    positions: FloatArray

    def select(self, x: float, y: float) -> Subsystem: ...

    def subsystem_of(self, landmark: int) -> Subsystem: ...


def landmark_at(rule: SwitchingRule, x: float, y: float, tolerance: float = 1e-9) -> int:
    """The id of the landmark (or target, id n) at (x, y), or -1 if none is there.

    Nodes pass the action landmark as a point; this maps it back to its subsystem.
    """
    gap = np.hypot(rule.positions[:, 0] - x, rule.positions[:, 1] - y)
    best = int(np.argmin(gap))
    return best if gap[best] <= tolerance * max(1.0, abs(x), abs(y)) else -1


def wrap_angle(angle: float | FloatArray) -> FloatArray | float:
    """Wrap into (-pi, pi]."""
    wrapped = np.pi - np.mod(np.pi - np.asarray(angle, dtype=float), 2.0 * np.pi)
    return float(wrapped) if np.ndim(wrapped) == 0 else wrapped


class HierarchicalRule:
    """Rule (12)/(26): subsystem p is active while d_LM(p-1) <= d < d_LMp.

    d is the distance of the robot from its start x(t0); landmarks are ranked by their
    distance d_LMp from the start (8), and the target is landmark n+1.
    """

    def __init__(
        self,
        start: tuple[float, float],
        landmarks: FloatArray,
        target: tuple[float, float],
        alpha: Sequence[float],
    ) -> None:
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
        self._by_landmark = {sub.landmark: sub for sub in self.subsystems}

    def distance_from_start(self, x: float, y: float) -> float:
        """d of (12)."""
        return math.hypot(x - self.x0, y - self.y0)

    def select(self, x: float, y: float) -> Subsystem:
        """The subsystem of (12)/(26) at (x, y)."""
        return self.subsystems[bisect_right(self.thresholds, self.distance_from_start(x, y))]

    def subsystem_of(self, landmark: int) -> Subsystem:
        """The subsystem whose attracting landmark is `landmark` (its rank by (8))."""
        return self._by_landmark[landmark] if landmark >= 0 else NO_LANDMARK


@dataclass(frozen=True)
class DetectionRegion:
    """Def. 8.1: a sector of range `range_` and half angle `half_angle`, aimed at the target."""

    range_: float
    half_angle: float

    def detected(
        self, x: float, y: float, landmarks: FloatArray, target: tuple[float, float]
    ) -> np.ndarray:
        """Mask of the landmarks (rows of `landmarks`) in the detection region at (x, y).

        The three conditions of Def. 8.1; the bearing difference is wrapped into (-pi, pi]
        (a literal |Psi_p - Phi| fails across the +-pi cut), and a landmark at the robot's
        own position counts as inside the sector.
        """
        dx = landmarks[:, 0] - x
        dy = landmarks[:, 1] - y
        dist = np.hypot(dx, dy)
        phi = math.atan2(target[1] - y, target[0] - x)
        bearing = np.abs(wrap_angle(np.arctan2(dy, dx) - phi))
        in_sector = (bearing <= self.half_angle) | (dist == 0.0)
        in_range = dist <= self.range_
        to_target = np.hypot(landmarks[:, 0] - target[0], landmarks[:, 1] - target[1])
        ahead = to_target <= math.hypot(x - target[0], y - target[1])
        return in_sector & in_range & ahead


class DetectionRule:
    """Rule (39): alpha = lambda for the detected landmark nearest the target, 0 otherwise.

    Candidates are the n landmarks and the target itself (landmark n+1, id n). With none
    detected, no landmark attracts (`NO_LANDMARK`, p = 0).

    `select` is the hot path of every step, so it does not build the mask of `detected`:
    the candidates are sorted once by d_p = |U - x_LMp| (stable, so equal distances keep
    the lowest id first, the tie rule of argmin over the mask), condition 3 of Def. 8.1
    becomes a bisection on that order, and the walk stops at the first candidate that
    also meets conditions 1 and 2: by the sort it is the detected one nearest the target.
    """

    # Decisions within this margin of the range or half angle are recomputed with numpy
    # (math.hypot and math.atan2 can differ from np.hypot and np.arctan2 by an ulp), so
    # `select` agrees bit for bit with `detected`.
    _MARGIN = 1e-12

    def __init__(
        self,
        landmarks: FloatArray,
        target: tuple[float, float],
        region: DetectionRegion,
        lam: float,
    ) -> None:
        self.target = (float(target[0]), float(target[1]))
        self.positions = np.vstack([np.asarray(landmarks, dtype=float).reshape(-1, 2),
                                    np.asarray([self.target])])
        self.region = region
        self.lam = float(lam)
        # d_p of (39), computed as `DetectionRegion.detected` computes it (np.hypot).
        self.to_target = np.hypot(self.positions[:, 0] - self.target[0],
                                  self.positions[:, 1] - self.target[1])
        order = sorted(range(len(self.positions)), key=lambda i: float(self.to_target[i]))
        self._sorted_d = [float(self.to_target[i]) for i in order]
        self._sorted_x = [float(self.positions[i, 0]) for i in order]
        self._sorted_y = [float(self.positions[i, 1]) for i in order]
        self._sorted_sub = [self.subsystem_of(i) for i in order]  # built once, not per call
        r, psi = float(region.range_), float(region.half_angle)
        self._range = (r, r * (1.0 - self._MARGIN), r * (1.0 + self._MARGIN))
        self._psi = (psi, psi - self._MARGIN, psi + self._MARGIN)

    def detected(self, x: float, y: float) -> np.ndarray:
        """Mask over landmark ids 0..n (n is the target) of the detected set M."""
        return self.region.detected(x, y, self.positions, self.target)

    def select(self, x: float, y: float) -> Subsystem:
        """The action landmark of (39) at (x, y), as a subsystem (p = id + 1).

        Same result as the detected landmark of least d_p in `detected(x, y)`, lowest id
        on ties; NO_LANDMARK when none is detected (also when x or y is NaN).
        """
        tx, ty = self.target
        r, r_lo, r_hi = self._range
        psi, psi_lo, psi_hi = self._psi
        # Condition 3: d_p <= |x - U|, i.e. a prefix of the sorted candidates.
        ahead = bisect_right(self._sorted_d, math.hypot(x - tx, y - ty))
        phi = math.atan2(ty - y, tx - x)  # bearing to the target
        xs, ys = self._sorted_x, self._sorted_y
        for k in range(ahead):
            dx = xs[k] - x
            dy = ys[k] - y
            # Condition 2 (range), cheapest first; written so that NaN fails it.
            if not (-r <= dx <= r and -r <= dy <= r):
                continue
            dist = math.hypot(dx, dy)
            if not dist <= r_lo and not (dist <= r_hi and float(np.hypot(dx, dy)) <= r):
                continue
            if dist == 0.0:  # a landmark at the robot counts as inside the sector
                return self._sorted_sub[k]
            # Condition 1: |Psi_p - Phi| <= psi, the difference wrapped into (-pi, pi].
            bearing = abs(_wrap(math.atan2(dy, dx) - phi))
            if bearing > psi_lo and (
                    bearing > psi_hi or abs(_wrap(float(np.arctan2(dy, dx)) - phi)) > psi):
                continue
            return self._sorted_sub[k]
        return NO_LANDMARK

    def subsystem_of(self, landmark: int) -> Subsystem:
        """Landmark `landmark` as the action landmark: alpha = lambda, p = id + 1."""
        if landmark < 0:
            return NO_LANDMARK
        xl, yl = self.positions[landmark]
        return Subsystem(p=landmark + 1, landmark=landmark, alpha=self.lam, xl=float(xl),
                         yl=float(yl))


_PI = math.pi
_TWO_PI = 2.0 * math.pi


def _wrap(angle: float) -> float:
    """`wrap_angle` for one float, into (-pi, pi], with the same operations (bit-identical)."""
    return _PI - (_PI - angle) % _TWO_PI


class PathPlan(Protocol):
    """What a replan gives `PathRule`: landmarks (n, 2) in path order, n + 1 alphas."""

    landmarks: FloatArray
    alpha: tuple[float, ...]


class PathRule:
    """Path order (planned landmarks): landmark p is active until the robot comes within
    `capture` of it, then p + 1; the target (id n) last. Each piece is L2p (25) with that
    landmark's alpha_p. `lbcs_ros.core.planned` explains why every switch happens.

    Unlike (12), which ranks landmarks by their distance from the start, this follows a path
    that may turn back. The rule is stateful: `index` is the active landmark id, and it only
    moves forward. `select` is idempotent at a position (it advances past every landmark
    already captured), so calling it twice per step changes nothing.

    Resuming after a restart (the same plan): a process that kept `index` restores it with
    `resume(index=...)`; one that did not calls `resume(x, y)`, which takes the landmark
    after the piece of the chain start, landmarks..., target nearest the robot (the piece it
    is driving along), then skips landmarks already within capture. A process that lost a
    replanned plan plans again from where the robot stands instead
    (`scenario.plan_scenario(scenario, start=pose)`), which starts at index 0.

    A stall (the detector of `lbcs_ros.core.stall`) calls `on_stall`: with a `replanner`
    and attempts left, the rule loads a new plan from where the robot stands. For this rule
    a stall is no progress for `stall.dwell`, whatever the gradient
    (`stall_without_progress`): a replan helps a robot held away from any minimum too, e.g.
    a car whose steering-feasible law chatters on its gear change (A = 0 in
    `controllers.feasible_steering_law`) against an obstacle. Subsystem
    numbers continue across replans (the first plan is p = 1..n+1, the next starts at
    n + 2), so the run's table never gives two pieces the same p.
    """

    stall_without_progress = True

    def __init__(
        self,
        start: tuple[float, float],
        landmarks: FloatArray,
        target: tuple[float, float],
        alpha: Sequence[float],
        capture: float,
        replanner: Callable[[float, float, int], PathPlan | None] | None = None,
        attempts: int = 0,
    ) -> None:
        n = len(landmarks)
        if len(alpha) != n + 1:
            raise ScenarioError("gains.alpha", f"needs {n + 1} values (landmarks, then target)")
        if not capture > 0.0:
            raise ScenarioError("planning.capture", f"must be > 0, got {capture!r}")
        self.target = (float(target[0]), float(target[1]))
        self.capture = float(capture)
        self.replanner = replanner
        self.attempts = attempts
        self._initial = (float(start[0]), float(start[1]),
                         np.asarray(landmarks, dtype=float).reshape(-1, 2), tuple(alpha))
        self.reset()

    def reset(self) -> None:
        """Back to the first plan, its first landmark (`integration.simulate` starts here)."""
        x0, y0, landmarks, alpha = self._initial
        self.replans: list[dict[str, Any]] = []
        self._load((x0, y0), landmarks, alpha, first_p=1)

    def _load(self, start: tuple[float, float], landmarks: FloatArray,
              alpha: Sequence[float], first_p: int) -> None:
        self.start = start
        self.positions = np.vstack([landmarks.reshape(-1, 2), np.asarray([self.target])])
        self.subsystems = [
            Subsystem(p=first_p + i, landmark=i, alpha=float(alpha[i]),
                      xl=float(self.positions[i, 0]), yl=float(self.positions[i, 1]))
            for i in range(len(self.positions))]
        self.index = 0

    @property
    def n(self) -> int:
        """Landmarks of the plan in force (the target is id n)."""
        return len(self.positions) - 1

    def select(self, x: float, y: float) -> Subsystem:
        """The active landmark's subsystem, after advancing past the captured ones."""
        n = self.n
        pos = self.positions
        c = self.capture
        while self.index < n and math.hypot(x - pos[self.index, 0],
                                            y - pos[self.index, 1]) <= c:
            self.index += 1
        return self.subsystems[self.index]

    def subsystem_of(self, landmark: int) -> Subsystem:
        return self.subsystems[landmark] if 0 <= landmark <= self.n else NO_LANDMARK

    def resume(self, x: float | None = None, y: float | None = None,
               index: int | None = None) -> int:
        """Set the active landmark after a restart (class doc); returns it."""
        if index is not None:
            if not 0 <= index <= self.n:
                raise ValueError(f"index: must be in 0..{self.n}, got {index}")
            self.index = index
            return index
        if x is None or y is None:
            raise ValueError("resume: give the position (x, y) or the index")
        chain = np.vstack([np.asarray([self.start]), self.positions])
        a, b = chain[:-1], chain[1:]
        d = b - a
        length2 = np.einsum("ij,ij->i", d, d)
        u = np.clip(np.einsum("ij,ij->i", np.array([x, y]) - a, d)
                    / np.where(length2 > 0.0, length2, 1.0), 0.0, 1.0)
        gap = np.hypot(a[:, 0] + u * d[:, 0] - x, a[:, 1] + u * d[:, 1] - y)
        self.index = int(np.argmin(gap))  # piece i leads to landmark i
        self.select(x, y)
        return self.index

    def on_stall(self, x: float, y: float) -> bool:
        """Replan from (x, y); False when there is no replanner, no attempt left, or no way."""
        if self.replanner is None or len(self.replans) >= self.attempts:
            return False
        plan = self.replanner(x, y, len(self.replans))
        if plan is None:
            return False
        next_p = self.subsystems[-1].p + 1
        self.replans.append({"at": [float(x), float(y)], "first_p": next_p, "plan": plan})
        self._load((float(x), float(y)), np.asarray(plan.landmarks, dtype=float),
                   plan.alpha, first_p=next_p)
        return True

    def notes(self) -> dict[str, Any]:
        """For the run's record: the replans, in order."""
        return {"replans": list(self.replans)}
