# SPDX-License-Identifier: Apache-2.0
"""Potential and Lyapunov-like functions of the LbCS, and their gradients.

One implementation of each formula serves both scenarios of the paper: with no obstacles
and ``epsilon = 0`` the target attraction H (23) is R (10) and L2p (25) is L1p (11), so
(28)-(29) reduce to (14)-(15). The robot's position is a pair of floats, so no array is
built per call. Only the sums over obstacles have two code paths, which agree to rounding:
a Python loop over per-obstacle tuples for few obstacles (a numpy ufunc call costs about
as much as one loop iteration, and (28)-(29) need a dozen of them), numpy from
`SCALAR_MAX_OBSTACLES` obstacles on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

# Obstacle counts below this use the scalar loops. bench/bench_core.py measures the crossover
# (`obstacle_paths`): on a 2-core Xeon with numpy 2.4 the numpy sums of (28)-(29) win from
# 45-50 obstacles on (the fused W_k terms only from about 80-120; one threshold for both).
SCALAR_MAX_OBSTACLES = 45


def landmark_attraction(x: float, y: float, xl: float, yl: float) -> float:
    """V_p, eq. (9): attraction to landmark p at (xl, yl)."""
    try:
        return 0.5 * ((x - xl) ** 2 + (y - yl) ** 2)
    except OverflowError:  # |x - xl| > ~1e154: float ** raises where * would give inf
        return math.inf


def target_attraction(x: float, y: float, a: float, b: float, epsilon: float = 0.0) -> float:
    """R, eq. (10), or H = R + eps^2, eq. (23): attraction to the target centre (a, b)."""
    try:
        return 0.5 * ((x - a) ** 2 + (y - b) ** 2) + epsilon * epsilon
    except OverflowError:
        return math.inf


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


class ObstacleTerms(NamedTuple):
    """The obstacle terms at one position, from one evaluation of every W_k (24).

    `outside`: all W_k > 0 (no obstacle entered); `clearance`: the gap between the robot's
    disk and the nearest obstacle, min_k |x - o_k| - (r_ok + r_a); `inverse_sum`:
    sum_k beta_k / W_k, the obstacle part of L2p (25) divided by H.
    """

    outside: bool
    clearance: float
    inverse_sum: float


NO_OBSTACLES = ObstacleTerms(True, math.inf, 0.0)


class LyapunovField:
    """The Lyapunov-like functions (11)/(25) of one world and their gradients.

    Arrays (and, for the scalar loops, per-obstacle tuples) are built once here and
    reused by every evaluation.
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
        # Per obstacle (o_k1, o_k2, (r_ok + r_a)^2 / 2, beta_k) and (..., r_ok + r_a, beta_k):
        # the same float64 numbers as the arrays, so each W_k is the same to the bit.
        self._rows = list(zip(self.ox.tolist(), self.oy.tolist(), self.half_reach2.tolist(),
                              self.beta.tolist(), strict=True))
        self._rows_reach = list(zip(self.ox.tolist(), self.oy.tolist(),
                                    self.half_reach2.tolist(), self.reach.tolist(),
                                    self.beta.tolist(), strict=True))
        # (o_k1, o_k2, (r_ok + r_a)^2) for scalar geometric tests (integration.py).
        self.discs = list(zip(self.ox.tolist(), self.oy.tolist(),
                              (self.reach * self.reach).tolist(), strict=True))
        self.scalar = self.ox.size < SCALAR_MAX_OBSTACLES
        self._gradient_sums = self.gradient_sums_loop if self.scalar else self.gradient_sums_numpy
        self._terms = self.obstacle_terms_loop if self.scalar else self.obstacle_terms_numpy

    def barriers(self, x: float, y: float) -> FloatArray:
        """W_k (24) for all obstacles at (x, y)."""
        dx = x - self.ox
        dy = y - self.oy
        return 0.5 * (dx * dx + dy * dy) - self.half_reach2

    def obstacle_terms(self, x: float, y: float) -> ObstacleTerms:
        """W_k > 0 for all k, the clearance, and sum_k beta_k / W_k (25), evaluated together."""
        return self._terms(x, y) if self.has_obstacles else NO_OBSTACLES

    def obstacle_terms_loop(self, x: float, y: float) -> ObstacleTerms:
        """`obstacle_terms` as a scalar loop over the obstacles (W_k of (24), (25))."""
        if x != x or y != y:  # NaN: numpy's propagation through min and all
            return self.obstacle_terms_numpy(x, y)
        outside = True
        clearance = math.inf
        inverse_sum = 0.0
        try:
            for ox, oy, half_reach2, reach, beta in self._rows_reach:
                dx = x - ox
                dy = y - oy
                w = 0.5 * (dx * dx + dy * dy) - half_reach2  # W_k (24)
                if not w > 0.0:
                    outside = False
                inverse_sum += beta / w
                gap = math.hypot(dx, dy) - reach
                if gap < clearance:
                    clearance = gap
        except ZeroDivisionError:  # on a disk's edge, W_k = 0: numpy's inf, as before
            return self.obstacle_terms_numpy(x, y)
        return ObstacleTerms(outside, clearance, inverse_sum)

    def obstacle_terms_numpy(self, x: float, y: float) -> ObstacleTerms:
        """`obstacle_terms` with numpy over the obstacle arrays (W_k of (24), (25))."""
        w = self.barriers(x, y)
        return ObstacleTerms(bool(np.all(w > 0.0)),
                             float(np.min(np.hypot(x - self.ox, y - self.oy) - self.reach)),
                             float(np.sum(self.beta / w)))

    def clearance(self, x: float, y: float) -> float:
        """Gap between the robot's disk and the nearest obstacle (inf with no obstacles)."""
        return self.obstacle_terms(x, y).clearance

    def value(self, x: float, y: float, sub: Subsystem,
              terms: ObstacleTerms | None = None) -> float:
        """L1p (11) / L2p (25) of subsystem `sub` at (x, y).

        `terms`, if given, must be `obstacle_terms(x, y)` (a caller that has it saves
        evaluating the W_k again).
        """
        try:
            h = 0.5 * ((x - self.a) ** 2 + (y - self.b) ** 2) + self.eps2
        except OverflowError:  # far beyond any world: ** raises where * would give inf
            return math.inf
        total = self.gamma * h
        if sub.alpha:
            total += sub.alpha * landmark_attraction(x, y, sub.xl, sub.yl) * h
        if self.has_obstacles:
            if terms is None:
                terms = self._terms(x, y)
            total += h * terms.inverse_sum
        return total

    def gradient(self, x: float, y: float, sub: Subsystem) -> tuple[float, float]:
        """(f, g): (14)-(15) without obstacles, (28)-(29) with them.

        f = alpha_p H (x - x_LMp) + (alpha_p V_p + gamma + sum_k beta_k / W_k)(x - a)
            - H sum_k beta_k / W_k^2 (x - o_k1), and g the same in y; the two obstacle
        sums come from `gradient_sums_loop` or `gradient_sums_numpy` (by obstacle count).
        """
        xa = x - self.a
        yb = y - self.b
        h = 0.5 * (xa * xa + yb * yb) + self.eps2  # H (23)
        coeff = self.gamma
        f = 0.0
        g = 0.0
        if sub.alpha:
            xl = x - sub.xl
            yl = y - sub.yl
            coeff += sub.alpha * 0.5 * (xl * xl + yl * yl)  # alpha_p V_p (9)
            f = sub.alpha * h * xl
            g = sub.alpha * h * yl
        if self.has_obstacles:
            inverse_sum, sum_x, sum_y = self._gradient_sums(x, y)
            coeff += inverse_sum
            f -= h * sum_x
            g -= h * sum_y
        return f + coeff * xa, g + coeff * yb

    def gradient_sums_loop(self, x: float, y: float) -> tuple[float, float, float]:
        """The obstacle sums of (28)-(29) as a scalar loop: sum_k beta_k / W_k and
        sum_k beta_k / W_k^2 (x - o_k1), sum_k beta_k / W_k^2 (y - o_k2), W_k of (24)."""
        inverse_sum = 0.0
        sum_x = 0.0
        sum_y = 0.0
        try:
            for ox, oy, half_reach2, beta in self._rows:
                dx = x - ox
                dy = y - oy
                w = 0.5 * (dx * dx + dy * dy) - half_reach2  # W_k (24)
                bw = beta / w
                bw2 = bw / w
                inverse_sum += bw
                sum_x += bw2 * dx
                sum_y += bw2 * dy
        except ZeroDivisionError:  # on a disk's edge, W_k = 0: numpy's inf, as before
            return self.gradient_sums_numpy(x, y)
        return inverse_sum, sum_x, sum_y

    def gradient_sums_numpy(self, x: float, y: float) -> tuple[float, float, float]:
        """The obstacle sums of (28)-(29) (see `gradient_sums_loop`) with numpy."""
        dx = x - self.ox
        dy = y - self.oy
        w = 0.5 * (dx * dx + dy * dy) - self.half_reach2  # W_k (24)
        bw = self.beta / w
        bw2 = bw / w
        return float(bw.sum()), float(bw2 @ dx), float(bw2 @ dy)
