# SPDX-License-Identifier: Apache-2.0
"""Switching rules: the hierarchical rule (12)/(26) and detection with rule (39).

Both are pure functions of the position (and, for (12), of the fixed start x(t0)), so a
process that restarts mid-run selects the same subsystem it had.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from lbcs_ros.core.errors import ScenarioError

from .potentials import NO_LANDMARK, FloatArray, Subsystem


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
    """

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
        self.to_target = np.hypot(self.positions[:, 0] - self.target[0],
                                  self.positions[:, 1] - self.target[1])

    def detected(self, x: float, y: float) -> np.ndarray:
        """Mask over landmark ids 0..n (n is the target) of the detected set M."""
        return self.region.detected(x, y, self.positions, self.target)

    def select(self, x: float, y: float) -> Subsystem:
        """The action landmark of (39) at (x, y), as a subsystem (p = id + 1)."""
        mask = self.detected(x, y)
        if not mask.any():
            return NO_LANDMARK
        ids = np.flatnonzero(mask)
        return self.subsystem_of(int(ids[np.argmin(self.to_target[ids])]))

    def subsystem_of(self, landmark: int) -> Subsystem:
        """Landmark `landmark` as the action landmark: alpha = lambda, p = id + 1."""
        if landmark < 0:
            return NO_LANDMARK
        xl, yl = self.positions[landmark]
        return Subsystem(p=landmark + 1, landmark=landmark, alpha=self.lam, xl=float(xl),
                         yl=float(yl))
