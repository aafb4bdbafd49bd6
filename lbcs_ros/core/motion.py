# SPDX-License-Identifier: Apache-2.0
"""Moving obstacles (issue 20): each one's centre o_k(t) of W_k (24), its velocity, and the
relative motion of the robot and a moving disk over one step.

An obstacle moves at a constant velocity, or round a closed loop of waypoints at a constant
speed (from the first waypoint at t = 0, back to it after the last). The kernels take them as
`MotionData` (arrays, one row per moving obstacle); the moving obstacles are the last rows of
`FieldData.obstacles`, from `first` on, and `place_obstacles` writes their centres at t there.

Over a step [t0, t1] a disk moving at a constant velocity moves on the segment o(t0) -> o(t1),
linearly in time. A loop's disk that passes a waypoint in the step is off that segment by at
most its path length over the step, s (t1 - t0) (`corner_allowance`): at any time in the
step the true centre and the point of the segment at the same fraction are both within the
path length of o(t0) along the path and of o(t1) the other way, so within that length of each
other (twice the shorter part, at most the whole). Every contact test adds it to the reach.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from lbcs_ros.core.jit import inline, jit
from lbcs_ros.core.potentials import OX, OY, REACH, FloatArray

IntArray = np.ndarray


class MotionData(NamedTuple):
    """The moving obstacles of one world, as the compiled kernels take them (m rows)."""

    first: int  # row of FieldData.obstacles of the first moving obstacle
    origin: FloatArray  # (m, 2): centre at t = 0 (constant velocity)
    velocity: FloatArray  # (m, 2): constant velocity (unused for a loop)
    points: FloatArray  # (m, P, 2): a loop's waypoints, padded
    lengths: FloatArray  # (m, P + 1): path length from the first waypoint to each, then round
    count: IntArray  # (m,) waypoints of the loop; 0: constant velocity
    speed: FloatArray  # (m,) a loop's speed


@dataclass(frozen=True)
class MovingObstacle:
    """One entry of the scenario's `moving_obstacles`: a disk at a constant velocity
    (`position`, `velocity`) or round the closed loop `waypoints` at `speed`."""

    radius: float
    position: tuple[float, float] = (0.0, 0.0)
    velocity: tuple[float, float] = (0.0, 0.0)
    waypoints: tuple[tuple[float, float], ...] = ()
    speed: float = 0.0

    @property
    def top_speed(self) -> float:
        return self.speed if self.waypoints else math.hypot(*self.velocity)

    def start(self) -> tuple[float, float]:
        """The centre at t = 0."""
        return self.waypoints[0] if self.waypoints else self.position


def motion_data(first: int, moving: tuple[MovingObstacle, ...]) -> MotionData:
    """`MotionData` of `moving`, the rows of FieldData.obstacles from `first` on."""
    m = len(moving)
    size = max([len(o.waypoints) for o in moving] + [1])
    origin, velocity, speed = np.zeros((m, 2)), np.zeros((m, 2)), np.zeros(m)
    points, lengths = np.zeros((m, size, 2)), np.zeros((m, size + 1))
    count = np.zeros(m, dtype=np.int64)
    for j, o in enumerate(moving):
        origin[j], velocity[j] = o.position, o.velocity
        if o.waypoints:
            n = len(o.waypoints)
            pts = np.asarray(o.waypoints, dtype=float)
            points[j, :n] = pts
            legs = np.hypot(*(np.roll(pts, -1, axis=0) - pts).T)
            lengths[j, 1:n + 1] = np.cumsum(legs)
            count[j], speed[j] = n, o.speed
    return MotionData(int(first), origin, velocity, points, lengths, count, speed)


NO_MOTION = motion_data(0, ())


@inline
def moving_centre(motion: MotionData, j: int, t: float) -> tuple[float, float, float, float]:
    """(o_k1, o_k2, velocity x, velocity y) of moving obstacle j at time t."""
    n = motion.count[j]
    if n == 0:
        vx, vy = motion.velocity[j, 0], motion.velocity[j, 1]
        return motion.origin[j, 0] + vx * t, motion.origin[j, 1] + vy * t, vx, vy
    lengths = motion.lengths[j]
    s = (motion.speed[j] * t) % lengths[n]
    i = 0
    while i < n - 1 and lengths[i + 1] <= s:
        i += 1
    ax, ay = motion.points[j, i, 0], motion.points[j, i, 1]
    nxt = i + 1 if i + 1 < n else 0
    ex, ey = motion.points[j, nxt, 0] - ax, motion.points[j, nxt, 1] - ay
    leg = lengths[i + 1] - lengths[i]
    u = (s - lengths[i]) / leg
    return ax + u * ex, ay + u * ey, motion.speed[j] * ex / leg, motion.speed[j] * ey / leg


@inline
def corner_allowance(motion: MotionData, j: int, t0: float, t1: float) -> float:
    """How far obstacle j's centre may be from the segment o(t0) -> o(t1) (same fraction of
    the step): 0 at a constant velocity or within one leg, else the path length over it."""
    n = motion.count[j]
    if n == 0:
        return 0.0
    lengths = motion.lengths[j]
    s0 = (motion.speed[j] * t0) % lengths[n]
    i = 0
    while i < n - 1 and lengths[i + 1] <= s0:
        i += 1
    path = motion.speed[j] * (t1 - t0)
    return 0.0 if s0 + path < lengths[i + 1] else path


@jit
def place_obstacles(obstacles: FloatArray, motion: MotionData, t: float) -> None:
    """Write the moving obstacles' centres at time t into their rows of `obstacles`."""
    for j in range(motion.count.shape[0]):
        ox, oy, _, _ = moving_centre(motion, j, t)
        obstacles[motion.first + j, OX] = ox
        obstacles[motion.first + j, OY] = oy


@jit
def moving_centres(motion: MotionData, times: FloatArray, out: FloatArray) -> None:
    """out[i, j] = the centre of moving obstacle j at times[i] (out: (len(times), m, 2)): the
    simulator's laser (one row per beam) and markers."""
    for i in range(times.shape[0]):
        for j in range(motion.count.shape[0]):
            ox, oy, _, _ = moving_centre(motion, j, times[i])
            out[i, j, 0] = ox
            out[i, j, 1] = oy


@inline
def relative_contact(ex: float, ey: float, dx: float, dy: float, rho: float) -> float:
    """The fraction u in [0, 1] of the relative motion e + u d at which it first reaches the
    circle of radius rho about 0 (the start outside it), inf if never; 0 if it starts inside."""
    c = ex * ex + ey * ey - rho * rho
    if not c > 0.0:
        return 0.0
    b = ex * dx + ey * dy
    if b >= 0.0:
        return math.inf
    a = dx * dx + dy * dy
    disc = b * b - a * c
    if disc < 0.0:
        return math.inf
    u = c / (-b + math.sqrt(disc))  # the smaller root (stable form)
    return u if u <= 1.0 else math.inf


@jit
def moving_contact(obstacles: FloatArray, motion: MotionData, t0: float, t1: float, x0: float,
                   y0: float, x1: float, y1: float, allowance: float
                   ) -> tuple[int, float, float, float, float, float]:
    """The first contact of the robot moving on the segment (x0, y0) -> (x1, y1) over
    [t0, t1] (linearly in time) with a moving obstacle: W_k (24) <= 0 at the obstacles'
    positions at the same time, within `allowance` (the robot's own deviation from its chord)
    plus `corner_allowance`. Returns (j, u, nx, ny, robot's closing, obstacle's closing): the
    moving obstacle (-1: none), the fraction of the step, the unit normal from the obstacle
    to the robot there, and how fast each moved along -n and n (per step)."""
    best, hit = math.inf, -1
    nx = ny = closing_robot = closing_obstacle = 0.0
    for j in range(motion.count.shape[0]):
        ax, ay, _, _ = moving_centre(motion, j, t0)
        bx, by, _, _ = moving_centre(motion, j, t1)
        rho = obstacles[motion.first + j, REACH] + allowance + corner_allowance(motion, j, t0, t1)
        ex, ey = x0 - ax, y0 - ay
        dx, dy = (x1 - x0) - (bx - ax), (y1 - y0) - (by - ay)
        u = relative_contact(ex, ey, dx, dy, rho)
        if u < best:
            best, hit = u, j
            px, py = ex + u * dx, ey + u * dy
            norm = math.hypot(px, py)
            nx, ny = (px / norm, py / norm) if norm > 0.0 else (0.0, 0.0)
            closing_robot = -(nx * (x1 - x0) + ny * (y1 - y0))
            closing_obstacle = nx * (bx - ax) + ny * (by - ay)
    return hit, best, nx, ny, closing_robot, closing_obstacle


@inline
def struck(closing_robot: float, closing_obstacle: float) -> bool:
    """A contact's kind: struck when the obstacle closed in (n . do > 0) and the robot did
    not (-n . dx <= 0: still, or moving away or along); else the robot's, even when both
    closed in (the robot's own approach was part of it)."""
    return closing_obstacle > 0.0 and not closing_robot > 0.0


@jit
def moving_step_clear(obstacles: FloatArray, motion: MotionData, t0: float, t1: float,
                      x0: float, y0: float, x1: float, y1: float, fraction: float) -> bool:
    """The safe step's test for the moving obstacles: each relative displacement over
    [t0, t1], plus `corner_allowance`, is less than `fraction` of the gap at t0, so the
    relative chord stays farther than (1 - fraction) of that gap from every reach."""
    for j in range(motion.count.shape[0]):
        ax, ay, _, _ = moving_centre(motion, j, t0)
        bx, by, _, _ = moving_centre(motion, j, t1)
        gap = math.hypot(x0 - ax, y0 - ay) - obstacles[motion.first + j, REACH]
        moved = math.hypot((x1 - x0) - (bx - ax), (y1 - y0) - (by - ay))
        if not moved + corner_allowance(motion, j, t0, t1) < fraction * gap:
            return False
    return True


@jit
def moving_clearance(obstacles: FloatArray, motion: MotionData, t0: float, t1: float,
                     x0: float, y0: float, x1: float, y1: float) -> float:
    """min over [t0, t1] and the moving obstacles of |x - o_k| - (r_ok + r_a), the robot on
    the segment (x0, y0) -> (x1, y1) linearly in time (less `corner_allowance`); inf if none."""
    best = math.inf
    for j in range(motion.count.shape[0]):
        ax, ay, _, _ = moving_centre(motion, j, t0)
        bx, by, _, _ = moving_centre(motion, j, t1)
        ex, ey = x0 - ax, y0 - ay
        dx, dy = (x1 - x0) - (bx - ax), (y1 - y0) - (by - ay)
        a = dx * dx + dy * dy
        u = min(max(-(ex * dx + ey * dy) / a, 0.0), 1.0) if a > 0.0 else 0.0
        gap = (math.hypot(ex + u * dx, ey + u * dy) - obstacles[motion.first + j, REACH]
               - corner_allowance(motion, j, t0, t1))
        if gap < best:
            best = gap
    return best
