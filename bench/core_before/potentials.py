# SPDX-License-Identifier: Apache-2.0
"""Potential and Lyapunov-like functions of the LbCS, and their gradients.

One vectorised implementation serves both scenarios of the paper: with no obstacles and
``epsilon = 0`` the target attraction H (23) is R (10) and L2p (25) is L1p (11), so
(28)-(29) reduce to (14)-(15). Obstacles are arrays, evaluated with numpy in one pass;
the robot's position is a pair of floats, so no array is built per call.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def landmark_attraction(x: float, y: float, xl: float, yl: float) -> float:
    """V_p, eq. (9): attraction to landmark p at (xl, yl)."""
    return 0.5 * ((x - xl) ** 2 + (y - yl) ** 2)


def target_attraction(x: float, y: float, a: float, b: float, epsilon: float = 0.0) -> float:
    """R, eq. (10), or H = R + eps^2, eq. (23): attraction to the target centre (a, b)."""
    return 0.5 * ((x - a) ** 2 + (y - b) ** 2) + epsilon * epsilon


def obstacle_avoidance(x: float, y: float, centres: FloatArray, reach: FloatArray) -> FloatArray:
    """W_k, eq. (24), for every obstacle: positive outside the disk of radius r_ok + r_a.

    `reach` holds r_ok + r_a per obstacle.
    """
    dx = x - centres[:, 0]
    dy = y - centres[:, 1]
    return 0.5 * (dx * dx + dy * dy - reach * reach)


@dataclass(frozen=True)
class Subsystem:
    """The subsystem in force: which landmark attracts, and how strongly.

    `p` is the paper's 1-based subsystem index (under rule (39), 0 means no action
    landmark); `landmark` is the landmark id (scenario order, the target is id n) or -1;
    `alpha` is alpha_p of (11)/(25), 0 when no landmark attracts.
    """

    p: int
    landmark: int
    alpha: float
    xl: float = 0.0
    yl: float = 0.0


NO_LANDMARK = Subsystem(p=0, landmark=-1, alpha=0.0)


class LyapunovField:
    """The Lyapunov-like functions (11)/(25) of one world and their gradients.

    Arrays are built once here and reused by every evaluation.
    """

    def __init__(
        self,
        target: tuple[float, float],
        gamma: float,
        epsilon: float,
        obstacle_centres: FloatArray,
        obstacle_radii: FloatArray,
        beta: FloatArray,
        robot_radius: float,
    ) -> None:
        self.a, self.b = float(target[0]), float(target[1])
        self.gamma = float(gamma)
        self.eps2 = float(epsilon) ** 2
        self.ox = np.ascontiguousarray(obstacle_centres[:, 0], dtype=float)
        self.oy = np.ascontiguousarray(obstacle_centres[:, 1], dtype=float)
        self.radii = np.asarray(obstacle_radii, dtype=float)
        self.reach = self.radii + float(robot_radius)
        self.half_reach2 = 0.5 * self.reach * self.reach
        self.beta = np.asarray(beta, dtype=float)
        self.has_obstacles = self.ox.size > 0

    def barriers(self, x: float, y: float) -> FloatArray:
        """W_k (24) for all obstacles at (x, y)."""
        dx = x - self.ox
        dy = y - self.oy
        return 0.5 * (dx * dx + dy * dy) - self.half_reach2

    def clearance(self, x: float, y: float) -> float:
        """Gap between the robot's disk and the nearest obstacle (inf with no obstacles)."""
        if not self.has_obstacles:
            return float("inf")
        return float(np.min(np.hypot(x - self.ox, y - self.oy) - self.reach))

    def value(self, x: float, y: float, sub: Subsystem) -> float:
        """L1p (11) / L2p (25) of subsystem `sub` at (x, y)."""
        h = 0.5 * ((x - self.a) ** 2 + (y - self.b) ** 2) + self.eps2
        total = self.gamma * h
        if sub.alpha:
            total += sub.alpha * landmark_attraction(x, y, sub.xl, sub.yl) * h
        if self.has_obstacles:
            total += h * float(np.sum(self.beta / self.barriers(x, y)))
        return total

    def gradient(self, x: float, y: float, sub: Subsystem) -> tuple[float, float]:
        """(f, g): (14)-(15) without obstacles, (28)-(29) with them."""
        xa = x - self.a
        yb = y - self.b
        h = 0.5 * (xa * xa + yb * yb) + self.eps2
        coeff = self.gamma
        f = 0.0
        g = 0.0
        if sub.alpha:
            xl = x - sub.xl
            yl = y - sub.yl
            coeff += sub.alpha * 0.5 * (xl * xl + yl * yl)
            f = sub.alpha * h * xl
            g = sub.alpha * h * yl
        if self.has_obstacles:
            dx = x - self.ox
            dy = y - self.oy
            w = 0.5 * (dx * dx + dy * dy) - self.half_reach2
            bw = self.beta / w
            bw2 = bw / w
            coeff += float(bw.sum())
            f -= h * float(bw2 @ dx)
            g -= h * float(bw2 @ dy)
        return f + coeff * xa, g + coeff * yb
