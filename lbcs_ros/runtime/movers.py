# SPDX-License-Identifier: Apache-2.0
"""The controller's moving obstacles at run time (issue 20), ROS-free.

`Movers` holds, per source (the name "tracks" for the detector's lbcs/tracks, or another
robot's odom topic), the disks [x, y, r, vx, vy] that source last gave, stamped at a time
t_s (seconds, odom clock), with a short history: two lockstep pipelines step at their own
pace, so one controller may answer a step older than the other robot's newest odometry,
and then the state at or before that step is the one extrapolated. `obstacles(t)` gives
them as constant-velocity `MovingObstacle`s (`core.motion`) whose t = 0 is the command's
time t: o_k(t + s) = o_k(t_s) + v_k (t - t_s + s). A source whose state is farther than
its timeout from t is not used; the line that says so is given once per silence.

`MoverRows` puts them into the field of the plan followed: the plan's own rows, then one
row per moving disk written at its centre at the command's time (W_k (24) at o_k(t)),
with a small bias for the symmetric head-on encounter (`pass_on_the_right`).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from lbcs_ros.core.motion import NO_MOTION, MotionData, MovingObstacle
from lbcs_ros.core.potentials import BETA, HALF_REACH2, OX, OY, REACH, FloatArray

TRACKS = "tracks"
NO_DISKS = np.zeros((0, 5))
HISTORY = 64  # states kept per source: steps a lockstep pipeline may lag the other
# The paper's example 8.2 beta_k: a mover's barrier gain when the scenario gives none.
DEFAULT_MOVER_BETA = 0.005
# Pass on the right: the bias of a closing mover's disk to the robot's left, as a fraction
# of its reach (r_ok + r_a), and never more than half the gap (docs/theory.md).
PASS_RIGHT_BIAS = 0.5


@dataclass
class _Source:
    timeout: float
    states: deque[tuple[float, FloatArray]] = field(
        default_factory=lambda: deque(maxlen=HISTORY))
    silent: bool = False


class Movers:
    """The moving disks of each source, and the constant-velocity obstacles at a time."""

    def __init__(self, timeout: float = 1.0) -> None:
        self.timeout = float(timeout)
        self.sources: dict[str, _Source] = {}
        self.said: list[str] = []  # lines for the node's log, taken by `take_said`

    def put(self, source: str, t_s: float, disks: FloatArray) -> None:
        """The disks (k, 5) [x, y, r, vx, vy] of `source` at t_s (an older stamp than the
        newest is a resend or out of order: kept in its place)."""
        rows = np.asarray(disks, dtype=float).reshape(-1, 5)
        s = self.sources.setdefault(source, _Source(self.timeout))
        states = s.states
        if states and t_s < states[-1][0]:
            items = sorted([*states, (float(t_s), rows)], key=lambda e: e[0])
            states.clear()
            states.extend(items[-HISTORY:])
        elif states and t_s == states[-1][0]:
            states[-1] = (float(t_s), rows)
        else:
            states.append((float(t_s), rows))

    def forget(self, source: str) -> None:
        self.sources.pop(source, None)

    def set_timeout(self, timeout: float) -> None:
        self.timeout = float(timeout)
        for s in self.sources.values():
            s.timeout = self.timeout

    def restart(self) -> None:
        """The odometry restarted: the stamps held are of the run before."""
        for s in self.sources.values():
            s.states.clear()
            s.silent = False

    def state_at(self, source: str, t: float) -> tuple[float, FloatArray] | None:
        """(t_s, disks) of `source` to extrapolate to t: the newest at or before t (the
        oldest if all are later), None when it is farther than the timeout from t."""
        s = self.sources.get(source)
        if s is None or not s.states:
            return None
        chosen = s.states[0]
        for entry in s.states:
            if entry[0] <= t:
                chosen = entry
            else:
                break
        if abs(t - chosen[0]) > s.timeout:
            if not s.silent:
                s.silent = True
                self.said.append(f"{source}: none within {s.timeout:g} s of t = {t:.3f} s "
                                 f"(movers_timeout); not used")
            return None
        if s.silent:
            s.silent = False
            self.said.append(f"{source}: receiving again")
        return chosen

    def disks(self, t: float) -> FloatArray:
        """Every source's disks (m, 5) [x, y, r, vx, vy] extrapolated to time t."""
        parts = []
        for name in self.sources:
            state = self.state_at(name, t)
            if state is not None and len(state[1]):
                t_s, rows = state
                moved = rows.copy()
                moved[:, :2] += rows[:, 3:5] * (t - t_s)
                parts.append(moved)
        return np.concatenate(parts) if parts else NO_DISKS

    def obstacles(self, t: float) -> tuple[MovingObstacle, ...]:
        """Every source's disks as constant-velocity obstacles, t = 0 being time t."""
        return tuple(MovingObstacle(float(r), (float(x), float(y)), (float(vx), float(vy)))
                     for x, y, r, vx, vy in self.disks(t))

    def take_said(self) -> list[str]:
        said, self.said = self.said, []
        return said


def pass_on_the_right(x: float, y: float, rows: FloatArray) -> None:
    """The tie-break of the head-on encounter, in place on `rows` (m, 5) [ox, oy, reach,
    vx, vy]: each closing mover's centre moves by b to the robot's left of the line of
    sight, and its reach grows by b, b = min(PASS_RIGHT_BIAS reach, gap / 2).

    Two robots that meet head-on each see the other straight ahead: the line through them
    is a saddle of L for both, and neither turns. With the bias each is pushed to its own
    right, the same way for both, so they pass on the right. The biased disk holds the true
    one at every time of the hold (|o' - o| = b, the reach grown by b), so W_k > 0 of the
    biased disk keeps the true W_k > 0; b <= gap / 2 keeps the robot outside it (its
    distance to o' is at least that to o, so the new gap is at least gap / 2)."""
    dx, dy = rows[:, 0] - x, rows[:, 1] - y
    dist = np.hypot(dx, dy)
    closing = (dist > 0.0) & (rows[:, 3] * dx + rows[:, 4] * dy < 0.0)
    if not closing.any():
        return
    b = np.minimum(PASS_RIGHT_BIAS * rows[:, 2], 0.5 * np.maximum(dist - rows[:, 2], 0.0))
    b = np.where(closing, b, 0.0) / np.where(closing, dist, 1.0)  # b / |d|
    rows[:, 0] -= b * dy
    rows[:, 1] += b * dx
    rows[:, 2] += b * dist


class MoverRows:
    """The field rows and `MotionData` of the plan's disks plus the movers at a command's
    time t: the plan's rows are copied once per plan (and mover count), its own moving rows
    (the scenario's, placed at t) and the movers' written in place. The motion keeps the
    plan's time base (the odom clock): a mover at (x, y) at t has its origin at
    (x, y) - v t."""

    def __init__(self) -> None:
        self.base: FloatArray | None = None
        self.rows: FloatArray = np.zeros((0, 5))

    def place(self, base: FloatArray, disks: FloatArray, robot_radius: float, beta: float,
              x: float, y: float, t: float = 0.0, motion: MotionData | None = None
              ) -> tuple[FloatArray, MotionData]:
        """(obstacles (q + m, 5), motion) among `base` (the plan's FieldData.obstacles, its
        last rows moving as `motion` says, if given) and the movers' `disks` (m, 5)
        [x, y, r, vx, vy] at time t, seen from the robot at (x, y) (`pass_on_the_right`)."""
        q, m = base.shape[0], len(disks)
        if m == 0:
            return base, NO_MOTION if motion is None else motion
        if self.base is not base or self.rows.shape[0] != q + m:
            self.base = base
            self.rows = np.empty((q + m, 5))
            self.rows[:q] = base
        elif motion is not None:
            self.rows[motion.first:q] = base[motion.first:q]  # placed at t by the plan
        movers = np.array(disks, dtype=float)
        movers[:, 2] += robot_radius
        pass_on_the_right(x, y, movers)
        out = self.rows
        out[q:, OX], out[q:, OY] = movers[:, 0], movers[:, 1]
        out[q:, REACH] = movers[:, 2]
        out[q:, HALF_REACH2] = 0.5 * movers[:, 2] ** 2
        out[q:, BETA] = beta
        origin = movers[:, :2] - movers[:, 3:5] * t
        own = MotionData(q, np.ascontiguousarray(origin), np.ascontiguousarray(movers[:, 3:5]),
                         np.zeros((m, 1, 2)), np.zeros((m, 2)), np.zeros(m, dtype=np.int64),
                         np.zeros(m))
        return out, own if motion is None else joined_motion(motion, own)


def joined_motion(a: MotionData, b: MotionData) -> MotionData:
    """The motion of a's rows followed by b's (b.first is the row after a's last)."""
    size = max(a.points.shape[1], b.points.shape[1])

    def padded(p: FloatArray) -> FloatArray:
        return np.pad(p, ((0, 0), (0, size - p.shape[1]), (0, 0)))

    def lengths(n: FloatArray) -> FloatArray:
        return np.pad(n, ((0, 0), (0, size + 1 - n.shape[1])))

    return MotionData(a.first, np.concatenate((a.origin, b.origin)),
                      np.concatenate((a.velocity, b.velocity)),
                      np.concatenate((padded(a.points), padded(b.points))),
                      np.concatenate((lengths(a.lengths), lengths(b.lengths))),
                      np.concatenate((a.count, b.count)), np.concatenate((a.speed, b.speed)))


def mover_beta(beta: tuple[float, ...], beta_found: float) -> float:
    """beta_k of a moving disk: the scenario's least (the scan's found disks take the same
    rule), `beta_found` without listed ones, else `DEFAULT_MOVER_BETA`."""
    if beta:
        return float(min(beta))
    return float(beta_found) if beta_found > 0.0 else DEFAULT_MOVER_BETA


def robot_radii(topics: list[str], radii: list[float], own: float) -> list[float] | str:
    """The radius of each other robot, or the one line that refuses the lists."""
    if len(radii) in (len(topics), 1) or not topics:
        return list(radii) if len(radii) == len(topics) else [radii[0]] * len(topics)
    if not radii:
        return [own] * len(topics)
    return (f"other_robot_radii: {len(radii)} radii for {len(topics)} other_robots (give "
            "one per topic, one for all, or none for our robot_radius)")


def planar_motion(yaw: float, vx_body: float, vy_body: float) -> tuple[float, float]:
    """An odometry twist's linear part (child frame, REP 105) in the header's frame."""
    c, s = math.cos(yaw), math.sin(yaw)
    return c * vx_body - s * vy_body, s * vx_body + c * vy_body


class ClockOffset:
    """Another robot's clock onto ours, in real time: at each arrival our newest odom
    stamp less theirs is the offset less the age of our odom (0 to one period) plus the
    delivery time (small), so the largest over the recent arrivals is the offset (to
    within the delivery time)."""

    def __init__(self, window: int = 50) -> None:
        self.seen: deque[float] = deque(maxlen=window)

    def mapped(self, own_stamp: float, their_stamp: float) -> float:
        self.seen.append(own_stamp - their_stamp)
        return their_stamp + max(self.seen)
