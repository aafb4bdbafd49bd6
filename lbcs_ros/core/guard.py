# SPDX-License-Identifier: Apache-2.0
"""The held-command guard: a command held for its whole hold never enters an obstacle.

A robot gets its command as a twist held until the next one arrives, for dt and, when the
next one is late, longer: the guard checks the motion the command causes over the hold
`dt + latency` (`GuardSettings.hold`), in closed form, and scales the command by the largest
factor s in [0, 1] that keeps W_k (24) > 0 along all of it (with a small margin).

- Point mass (5): under a constant velocity (v, w) the centre moves on a segment.
- Car (41): under constant (v, w) the heading turns at the rate w and the rear axle,
  eta/2 behind the centre, moves at v along the heading: it circles the point C at
  R = v / w to its left, and the centre, rigidly eta/2 ahead of it, circles the same C
  at r = sqrt(R^2 + eta^2/4). With w = 0 (or a turn too slight to tell) it is a segment.

Scaling v and w by one s keeps R = v / w, so C and r: the scaled motion over the hold is
the first part (a fraction s) of the unscaled one, and the largest safe s is the first
contact along it, a circle-circle (arc) or ray-circle (segment) intersection. Scaling keeps
the curvature w / v, so the steering angle (tan phi = eta w / v) and the limit (47)
v^2 >= rho^2 w^2; and it keeps the direction: dL/dt along (5) is f v + g w, along (41)
v A - (eta / 2) w B (A = f cos th + g sin th, B = f sin th - g cos th), both linear in
(v, w), so the scaled command's dL/dt is s times the law's: <= 0 by (17)/(30), and for
the car by the line under (43), dL/dt = -(1/kappa)(v^2 + eta^2 w^2 / 4).
The theory, with the margins, is in docs/held-commands.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from lbcs_ros.core.jit import inline, jit
from lbcs_ros.core.motion import MotionData, corner_allowance, moving_centre, relative_contact
from lbcs_ros.core.potentials import OX, OY, REACH, FloatArray

_TWO_PI = 2.0 * math.pi
# Below this product of path length and turn (m rad) the arc is taken as its chord: the two
# differ by its sagitta, about a eighth of it (1.25e-7 m), which the margin covers.
_STRAIGHT = 1e-6


@dataclass(frozen=True)
class GuardSettings:
    """The scenario's `guard`: on, the latency allowance in steps, the margin in m."""

    enabled: bool = True
    latency_steps: float = 1.0
    margin: float = 1e-3

    def hold(self, dt: float) -> float:
        """How long a command is checked for: dt plus the latency allowance."""
        return dt * (1.0 + self.latency_steps)


@inline
def _displacement(car: bool, eta: float, theta: float, v: float, w: float,
                  t: float) -> tuple[float, float, float]:
    """(dx, dy, dtheta) of the centre under (v, w) held for t: (5), or (41) exactly.

    For the car, with phi = w t and the mid heading m = theta + phi / 2, the rear axle moves
    v t sinc(phi / 2) along m and the centre's offset eta/2 (cos, sin) turns by phi.
    """
    if not car:
        return v * t, w * t, 0.0
    turn = w * t
    half = 0.5 * turn
    sinc = math.sin(half) / half if half != 0.0 else 1.0
    mid = theta + half
    cm, sm = math.cos(mid), math.sin(mid)
    step = v * t * sinc
    side = eta * math.sin(half)
    return step * cm - side * sm, step * sm + side * cm, turn


@jit
def held_pose(car: bool, eta: float, x: float, y: float, theta: float, v: float, w: float,
              t: float) -> tuple[float, float, float]:
    """The pose after (v, w) is held for t (`_displacement`)."""
    dx, dy, turn = _displacement(car, eta, theta, v, w, t)
    return x + dx, y + dy, theta + turn


@inline
def held_motion(car: bool, eta: float, x: float, y: float, theta: float, v: float, w: float,
                t: float) -> tuple[bool, float, float, float, float, float, float, float]:
    """The motion of the centre under (v, w) held for t, as (straight, dx, dy, cx, cy, r,
    a0, turn): a segment of displacement (dx, dy), or the arc about (cx, cy) of radius r
    from the angle a0 through the signed angle `turn` = w t (41). The point mass's (v, w) is
    its velocity (5)."""
    dx, dy, turn = _displacement(car, eta, theta, v, w, t)
    if not car:
        return True, dx, dy, 0.0, 0.0, 0.0, 0.0, 0.0
    half = 0.5 * eta
    length = math.hypot(v, half * w) * t  # |centre velocity| is constant along the arc
    if abs(turn) * length < _STRAIGHT:
        return True, dx, dy, 0.0, 0.0, 0.0, 0.0, turn  # the chord
    big_r = v / w
    c, s = math.cos(theta), math.sin(theta)
    # C = rear axle + R (-sin th, cos th); the centre is eta/2 ahead of the rear axle.
    rx, ry = half * c + big_r * s, half * s - big_r * c  # centre - C
    return False, 0.0, 0.0, x - rx, y - ry, math.hypot(big_r, half), math.atan2(ry, rx), turn


@inline
def _first_contact(straight: bool, dx: float, dy: float, cx: float, cy: float, r: float,
                   a0: float, turn: float, px: float, py: float, ox: float, oy: float,
                   rho: float) -> float:
    """The fraction u of the motion from (px, py) at which the centre first reaches the
    circle of radius rho about (ox, oy), the start being outside it; inf if never."""
    if straight:  # |p - o + u d|^2 = rho^2, the smaller root (stable form)
        ex, ey = px - ox, py - oy
        b = ex * dx + ey * dy
        if b >= 0.0:
            return math.inf  # moving away (or not at all)
        a = dx * dx + dy * dy
        c = ex * ex + ey * ey - rho * rho
        disc = b * b - a * c
        if disc < 0.0:
            return math.inf
        return c / (-b + math.sqrt(disc))
    gx, gy = ox - cx, oy - cy
    d = math.hypot(gx, gy)
    if abs(d - r) >= rho:
        return math.inf  # the circle of the motion misses the disk
    # The half-angle of the chord the disk cuts from the circle: sin^2(delta / 2) =
    # (rho^2 - (d - r)^2) / (4 r d) (acos of its cosine loses half the digits near 0).
    sin2 = (rho * rho - (d - r) * (d - r)) / (4.0 * r * d)
    delta = 2.0 * math.asin(math.sqrt(min(max(sin2, 0.0), 1.0)))
    sign = 1.0 if turn > 0.0 else -1.0
    ahead = (sign * (math.atan2(gy, gx) - a0)) % _TWO_PI  # o's bearing, in the turn's sense
    return max(ahead - delta, 0.0) / abs(turn)


@jit
def guard_scale(obstacles: FloatArray, car: bool, eta: float, x: float, y: float,
                theta: float, v: float, w: float, hold: float, margin: float) -> float:
    """The largest s in [0, 1] such that (s v, s w) held for `hold` keeps every W_k (24) > 0.

    `obstacles` are `FieldData.obstacles` (REACH = r_ok + r_a: the protective disk's centre
    stays farther than that from o_k). The contact circle is REACH + margin (a turn too
    slight to tell from its chord: plus the chord's sagitta); nearer than that already,
    half the gap left (the robot may still slide along the obstacle). A start inside an
    obstacle gives 0.
    """
    straight, dx, dy, cx, cy, r, a0, turn = held_motion(car, eta, x, y, theta, v, w, hold)
    length = math.hypot(dx, dy) if straight else r * abs(turn)
    if length == 0.0:
        return 1.0
    keep = margin + (0.125 * length * abs(turn) if straight else 0.0)  # a chord's sagitta
    s = 1.0
    for k in range(obstacles.shape[0]):
        ex, ey = x - obstacles[k, OX], y - obstacles[k, OY]
        reach = obstacles[k, REACH]
        far = reach + keep + length
        dist2 = ex * ex + ey * ey
        if dist2 > far * far:
            continue  # the whole motion stays within `length` of the start
        gap = math.sqrt(dist2) - reach
        if not gap > 0.0:
            return 0.0
        u = _first_contact(straight, dx, dy, cx, cy, r, a0, turn, x, y, obstacles[k, OX],
                           obstacles[k, OY], reach + min(keep, 0.5 * gap))
        if u < s:
            s = u
    return max(s, 0.0)


@inline
def _distance_to_motion(straight: bool, dx: float, dy: float, cx: float, cy: float, r: float,
                        a0: float, turn: float, px: float, py: float, ox: float,
                        oy: float) -> float:
    """The least distance from (ox, oy) to the motion from (px, py)."""
    if straight:
        ex, ey = ox - px, oy - py
        a = dx * dx + dy * dy
        u = min(max((ex * dx + ey * dy) / a, 0.0), 1.0) if a > 0.0 else 0.0
        return math.hypot(ex - u * dx, ey - u * dy)
    gx, gy = ox - cx, oy - cy
    d = math.hypot(gx, gy)
    sign = 1.0 if turn > 0.0 else -1.0
    ahead = (sign * (math.atan2(gy, gx) - a0)) % _TWO_PI
    if ahead <= abs(turn):
        return abs(d - r)  # o's bearing from C is passed: the nearest point of the circle
    end = a0 + turn
    return min(math.hypot(ox - px, oy - py),
               math.hypot(ox - cx - r * math.cos(end), oy - cy - r * math.sin(end)))


@jit
def motion_contact(obstacles: FloatArray, car: bool, eta: float, x: float, y: float,
                   theta: float, v: float, w: float, t: float) -> tuple[float, int]:
    """(clearance, k): min over the motion under (v, w) held for t of min_k |x - o_k| -
    (r_ok + r_a), the clearance of the whole held motion, not only of its ends, and the
    obstacle it is nearest (inf and -1 without obstacles). A turn too slight to tell from
    its chord counts the chord's sagitta (below 1.25e-7 m) off."""
    straight, dx, dy, cx, cy, r, a0, turn = held_motion(car, eta, x, y, theta, v, w, t)
    length = math.hypot(dx, dy) if straight else r * abs(turn)
    sag = 0.125 * length * abs(turn) if straight else 0.0  # a chord: at most this far off
    best, nearest = math.inf, -1
    for k in range(obstacles.shape[0]):
        ex, ey = x - obstacles[k, OX], y - obstacles[k, OY]
        low = math.hypot(ex, ey) - obstacles[k, REACH] - length
        if low >= best:
            continue  # no point of the motion is nearer than that
        gap = _distance_to_motion(straight, dx, dy, cx, cy, r, a0, turn, x, y,
                                  obstacles[k, OX], obstacles[k, OY]) - obstacles[k, REACH]
        gap -= sag
        if gap < best or nearest < 0:
            best, nearest = gap, k
    if obstacles.shape[0] and not (x == x and y == y):
        best = math.nan
    return best, nearest


@jit
def motion_clearance(obstacles: FloatArray, car: bool, eta: float, x: float, y: float,
                     theta: float, v: float, w: float, t: float) -> float:
    """The clearance of `motion_contact`."""
    return motion_contact(obstacles, car, eta, x, y, theta, v, w, t)[0]


@inline
def _moving_point_contact(cx: float, cy: float, qx: float, qy: float, dx: float, dy: float,
                          rho: float) -> float:
    """The least s in [0, 1] at which the segment from 0 to q + s d reaches the disk of
    radius rho about c (0 outside it, and the segment to q clear of it); inf if none.

    The points q whose segment from 0 meets the disk (its shadow from 0) form a convex set:
    the disk and the part of its tangent cone beyond the chord of contact. So the s at which
    q + s d meets it form an interval, and its first end is where q + s d enters the disk
    through its near side or crosses a tangent ray beyond its point of contact: the least of
    those candidates.
    """
    best = relative_contact(qx - cx, qy - cy, dx, dy, rho)  # the end enters the disk
    dist = math.hypot(cx, cy)
    tangent = math.sqrt(max(dist * dist - rho * rho, 0.0))
    ux, uy = cx / dist, cy / dist
    ca, sa = tangent / dist, rho / dist
    for side in (-1.0, 1.0):
        tx, ty = ca * ux - side * sa * uy, ca * uy + side * sa * ux  # a tangent's direction
        across = dx * ty - dy * tx
        along = -(qx * ty - qy * tx)  # s = along / across, wanted in [0, 1]
        if across == 0.0 or abs(along) > abs(across):
            continue
        s = along / across
        if 0.0 <= s < best and (qx + s * dx) * tx + (qy + s * dy) * ty >= tangent:
            best = s
    return best


@jit
def moving_guard_scale(obstacles: FloatArray, motion: MotionData, t: float, car: bool,
                       eta: float, x: float, y: float, theta: float, v: float, w: float,
                       hold: float, margin: float) -> float:
    """`guard_scale` with the moving obstacles (`motion`, the last rows of `obstacles`) where
    they are over [t, t + hold]: the largest s such that every s' in [0, s] keeps W_k > 0
    along the held motion at the obstacles' positions at the same time.

    Point mass: in the frame of a disk moving linearly (from o(t) by do over the hold), the
    centre moves on the segment from x - o(t) to x - o(t) + s d - do, d = (v, w) hold; its
    first contact in s is `_moving_point_contact`, exact. Car: the arc is checked against the
    disk that holds the whole swept one (centre midway, radius plus |do| / 2): safe, not
    least. The margin and `corner_allowance` add to the reach. If even s = 0 is struck (the
    disk reaches the still robot within the hold), the full command if it escapes every disk,
    else 0: the robot stops, and a contact is the obstacle's (`motion.struck`).
    """
    first = motion.first
    s = guard_scale(obstacles[:first], car, eta, x, y, theta, v, w, hold, margin)
    straight, dx, dy, ccx, ccy, r, a0, turn = held_motion(car, eta, x, y, theta, v, w, hold)
    length = math.hypot(dx, dy) if straight else r * abs(turn)
    keep = margin + (0.125 * length * abs(turn) if straight else 0.0)
    struck_still = False
    for j in range(motion.count.shape[0]):
        ax, ay, _, _ = moving_centre(motion, j, t)
        bx, by, _, _ = moving_centre(motion, j, t + hold)
        reach = obstacles[first + j, REACH] + corner_allowance(motion, j, t, t + hold)
        ox, oy = bx - ax, by - ay
        if car:  # the disk about the midpoint that holds the swept disk
            mx, my = 0.5 * (ax + bx) - x, 0.5 * (ay + by) - y
            reach += 0.5 * math.hypot(ox, oy)
            ox = oy = 0.0
        else:
            mx, my = ax - x, ay - y
        gap = math.hypot(mx, my) - reach
        if not gap > 0.0:
            return 0.0
        rho = reach + min(keep, 0.5 * gap)
        if relative_contact(-mx, -my, -ox, -oy, rho) <= 1.0:
            struck_still = True  # the still robot is reached: only running may help
            continue
        if car:
            u = _first_contact(straight, dx, dy, ccx, ccy, r, a0, turn, x, y, x + mx, y + my,
                               rho)
        else:
            u = _moving_point_contact(mx, my, -ox, -oy, dx, dy, rho)
        if u < s:
            s = u
    if struck_still:
        if s < 1.0 or car:
            return 0.0
        for j in range(motion.count.shape[0]):  # the full command escapes every disk?
            ax, ay, _, _ = moving_centre(motion, j, t)
            bx, by, _, _ = moving_centre(motion, j, t + hold)
            rho = (obstacles[first + j, REACH] + corner_allowance(motion, j, t, t + hold)
                   + margin)
            if relative_contact(x - ax, y - ay, dx - (bx - ax), dy - (by - ay), rho) <= 1.0:
                return 0.0
        return 1.0
    return max(s, 0.0)
