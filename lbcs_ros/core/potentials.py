# SPDX-License-Identifier: Apache-2.0
"""Potential and Lyapunov-like functions of the LbCS, and their gradients, compiled.

One implementation serves both scenarios of the paper: with no obstacles and eps = 0, H
(23) is R (10), L2p (25) is L1p (11) and (28)-(29) reduce to (14)-(15). The kernels take a
world's field as `FieldData`: target, gamma, eps^2 and a row per obstacle [o_k1, o_k2,
(r_ok + r_a)^2 / 2, r_ok + r_a, beta_k]; a subsystem as alpha_p and its landmark (xl, yl).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from lbcs_ros.core.jit import inline, jit

FloatArray = NDArray[np.float64]

# Columns of FieldData.obstacles.
OX, OY, HALF_REACH2, REACH, BETA = 0, 1, 2, 3, 4


class FieldData(NamedTuple):
    """The numbers of one world's field, as the compiled kernels take them."""

    a: float
    b: float
    gamma: float
    eps2: float
    obstacles: FloatArray  # (q, 5), columns OX..BETA


@inline
def landmark_attraction(x: float, y: float, xl: float, yl: float) -> float:
    """V_p, eq. (9): attraction to landmark p at (xl, yl)."""
    dx, dy = x - xl, y - yl
    return 0.5 * (dx * dx + dy * dy)


@inline
def target_attraction(x: float, y: float, a: float, b: float, eps2: float) -> float:
    """R, eq. (10), or H = R + eps^2, eq. (23): attraction to the target centre (a, b)."""
    dx, dy = x - a, y - b
    return 0.5 * (dx * dx + dy * dy) + eps2


@inline
def obstacle_avoidance(x: float, y: float, ox: float, oy: float, half_reach2: float) -> float:
    """W_k, eq. (24): positive outside the disk of radius r_ok + r_a about (ox, oy).

    `half_reach2` is (r_ok + r_a)^2 / 2.
    """
    dx, dy = x - ox, y - oy
    return 0.5 * (dx * dx + dy * dy) - half_reach2


@inline
def barrier_sums(field: FieldData, x: float, y: float) -> tuple[bool, float, float, float]:
    """The obstacles' part of (25) and (28)-(29) at (x, y), one pass over the W_k (24):
    (all W_k > 0, sum_k beta_k / W_k, sum_k beta_k / W_k^2 (x - o_k1), the same in y). It
    does not depend on the subsystem: one pass serves L_p and (f, g) of any p."""
    obs = field.obstacles
    outside = True
    inverse_sum = sum_x = sum_y = 0.0
    for k in range(obs.shape[0]):
        w = obstacle_avoidance(x, y, obs[k, OX], obs[k, OY], obs[k, HALF_REACH2])
        if not w > 0.0:
            outside = False
        bw = obs[k, BETA] / w
        bw2 = bw / w
        inverse_sum += bw
        sum_x += bw2 * (x - obs[k, OX])
        sum_y += bw2 * (y - obs[k, OY])
    return outside, inverse_sum, sum_x, sum_y


@inline
def obstacle_clearance(field: FieldData, x: float, y: float) -> float:
    """min_k |x - o_k| - (r_ok + r_a): inf without obstacles, NaN at a NaN x."""
    obs = field.obstacles
    clearance = math.inf
    for k in range(obs.shape[0]):
        gap = math.hypot(x - obs[k, OX], y - obs[k, OY]) - obs[k, REACH]
        if gap < clearance:
            clearance = gap
    if obs.shape[0] and (x != x or y != y):
        clearance = math.nan
    return clearance


@inline
def lyapunov(field: FieldData, alpha: float, xl: float, yl: float, x: float, y: float,
             inverse_sum: float) -> float:
    """L1p (11) / L2p (25): gamma H + alpha_p V_p H + H sum_k beta_k / W_k.

    `inverse_sum` is sum_k beta_k / W_k at (x, y) (`barrier_sums`, which the caller has).
    """
    h = target_attraction(x, y, field.a, field.b, field.eps2)
    total = field.gamma * h
    if alpha != 0.0:
        total += alpha * landmark_attraction(x, y, xl, yl) * h
    if field.obstacles.shape[0]:
        total += h * inverse_sum
    return total


@inline
def gradient_from_sums(field: FieldData, alpha: float, xl: float, yl: float, x: float,
                       y: float, inverse_sum: float, sum_x: float,
                       sum_y: float) -> tuple[float, float]:
    """(f, g): (14)-(15) without obstacles, (28)-(29) with them, from `barrier_sums`: f =
    alpha_p H (x - x_LMp) + (alpha_p V_p + gamma + sum_k beta_k / W_k)(x - a)
    - H sum_k beta_k / W_k^2 (x - o_k1), and g the same in y."""
    h = target_attraction(x, y, field.a, field.b, field.eps2)
    coeff = field.gamma
    f = g = 0.0
    if alpha != 0.0:
        coeff += alpha * landmark_attraction(x, y, xl, yl)
        f = alpha * h * (x - xl)
        g = alpha * h * (y - yl)
    if field.obstacles.shape[0]:
        coeff += inverse_sum
        f -= h * sum_x
        g -= h * sum_y
    return f + coeff * (x - field.a), g + coeff * (y - field.b)


@inline
def lyapunov_gradient(field: FieldData, alpha: float, xl: float, yl: float, x: float,
                      y: float) -> tuple[float, float]:
    """(f, g) of (14)-(15) / (28)-(29) at (x, y)."""
    _, inverse_sum, sum_x, sum_y = barrier_sums(field, x, y)
    return gradient_from_sums(field, alpha, xl, yl, x, y, inverse_sum, sum_x, sum_y)


@jit
def barriers(field: FieldData, x: float, y: float) -> FloatArray:
    """W_k (24) of every obstacle at (x, y)."""
    obs = field.obstacles
    out = np.empty(obs.shape[0])
    for k in range(obs.shape[0]):
        out[k] = obstacle_avoidance(x, y, obs[k, OX], obs[k, OY], obs[k, HALF_REACH2])
    return out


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
    """At one position: all W_k > 0, and sum_k beta_k / W_k of (25)."""

    outside: bool
    inverse_sum: float


class LyapunovField:
    """The Lyapunov-like functions (11)/(25) of one world and their gradients.

    A thin holder of the world's `FieldData` for callers outside the kernels (nodes,
    planning, records); every method is one compiled function above.
    """

    def __init__(self, target: tuple[float, float], gamma: float, epsilon: float,
                 obstacle_centres: FloatArray, obstacle_radii: FloatArray, beta: FloatArray,
                 robot_radius: float) -> None:
        self.a, self.b = float(target[0]), float(target[1])
        self.gamma = float(gamma)
        self.eps2 = float(epsilon) ** 2
        centres = np.asarray(obstacle_centres, dtype=float).reshape(-1, 2)
        self.ox = np.ascontiguousarray(centres[:, 0])
        self.oy = np.ascontiguousarray(centres[:, 1])
        self.radii = np.asarray(obstacle_radii, dtype=float).reshape(-1)
        self.reach = self.radii + float(robot_radius)
        self.beta = np.asarray(beta, dtype=float).reshape(-1)
        self.has_obstacles = self.ox.size > 0
        rows = np.empty((self.ox.size, 5))
        rows[:, OX], rows[:, OY] = self.ox, self.oy
        rows[:, HALF_REACH2] = 0.5 * self.reach * self.reach
        rows[:, REACH], rows[:, BETA] = self.reach, self.beta
        self.data = FieldData(self.a, self.b, self.gamma, self.eps2, rows)

    def barriers(self, x: float, y: float) -> FloatArray:
        """W_k (24) for all obstacles at (x, y)."""
        return barriers(self.data, float(x), float(y))

    def obstacle_terms(self, x: float, y: float) -> ObstacleTerms:
        """W_k > 0 for all k, and sum_k beta_k / W_k (25): one pass (`barrier_sums`)."""
        outside, inverse_sum, _, _ = barrier_sums(self.data, float(x), float(y))
        return ObstacleTerms(outside, inverse_sum)

    def clearance(self, x: float, y: float) -> float:
        """Gap between the robot's disk and the nearest obstacle (inf with no obstacles)."""
        return obstacle_clearance(self.data, float(x), float(y))

    def value(self, x: float, y: float, sub: Subsystem,
              terms: ObstacleTerms | None = None) -> float:
        """L1p (11) / L2p (25) of subsystem `sub` at (x, y); `terms` as `obstacle_terms`."""
        x, y = float(x), float(y)
        inverse_sum = (terms.inverse_sum if terms is not None
                       else barrier_sums(self.data, x, y)[1])
        return lyapunov(self.data, sub.alpha, sub.xl, sub.yl, x, y, inverse_sum)

    def gradient(self, x: float, y: float, sub: Subsystem) -> tuple[float, float]:
        """(f, g) of (14)-(15) / (28)-(29) for subsystem `sub` at (x, y)."""
        return lyapunov_gradient(self.data, sub.alpha, sub.xl, sub.yl, float(x), float(y))
