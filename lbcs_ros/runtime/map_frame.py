# SPDX-License-Identifier: Apache-2.0
"""What the detector keeps in `map` and plans with in odom (no ROS in here).

Localization (AMCL, slam_toolbox) publishes map -> odom on /tf and moves it: a correction
jumps it, a drifting odometry slides it. A goal given in `map` and the disks covering the
map's cells (`lbcs_ros.maps.cover`, (22)) are fixed in `map`; the potentials (24), the
planner and the guard take disks in odom. `MapView` keeps both in `map` and says where they
are in odom with the latest map -> odom, and how far they moved since the plan in force was
made (`moved`), so the detector replans when that exceeds its tolerance. Why there, and not
in the controller: the controller rebuilds each plan from its inputs to the bit; a target
or disks that it moved itself would no longer be the plan's, so every re-expression is a
new plan, with a new id, that the followers take by the plan protocol
(`lbcs_ros.runtime.goals`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lbcs_ros.core.potentials import FloatArray
from lbcs_ros.perception.transforms import Pose2D, TransformBuffer, TransformError

NO_DISKS = np.zeros((0, 3))


@dataclass(frozen=True)
class FramedGoal:
    """A goal position (x, y) in `frame`."""

    frame: str
    x: float
    y: float

    def in_frame(self, buffer: TransformBuffer, odom_frame: str, stamp_ns: int | None
                 ) -> tuple[float, float]:
        """The goal in `odom_frame` at `stamp_ns` (None: the latest transform): odom ->
        frame applied to the goal; the goal itself when it is given in odom."""
        if self.frame in ("", odom_frame):
            return self.x, self.y
        p = buffer.lookup_2d(odom_frame, self.frame, stamp_ns).apply([[self.x, self.y]])[0]
        return float(p[0]), float(p[1])


def disks_in(transform: Pose2D, disks: FloatArray) -> FloatArray:
    """(k, 3) disks [x, y, r] of a child frame in the parent frame `transform` maps into."""
    d = np.asarray(disks, dtype=float).reshape(-1, 3)
    if not len(d):
        return NO_DISKS
    return np.column_stack((transform.apply(d[:, :2]), d[:, 2]))


def displacement(a: Pose2D, b: Pose2D, points: FloatArray) -> float:
    """The farthest any of `points` lands apart under `a` and under `b` (m). A rigid motion
    moves the points of a convex region farthest at its corners, so the corners of a box
    bound the motion of everything inside it."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if not len(p):
        return 0.0
    return float(np.max(np.hypot(*(a.apply(p) - b.apply(p)).T)))


@dataclass
class MapView:
    """The goal (when given in `map_frame`) and the map's disks, kept in their own frames.

    `used` is odom -> map (a point of map in odom) that the plan in force was made with;
    `map_disks` are in `disks_frame` (the OccupancyGrid's frame), `corners` (4, 2) the box
    around the map's cells there.
    """

    buffer: TransformBuffer
    odom_frame: str
    map_frame: str
    goal: FramedGoal | None = None
    map_disks: FloatArray = field(default_factory=lambda: NO_DISKS)
    disks_frame: str = ""
    corners: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))
    used: Pose2D | None = None

    def to_odom(self, frame: str) -> Pose2D:
        """odom -> `frame` with the latest transforms; raises TransformError."""
        if frame in ("", self.odom_frame):
            return Pose2D(0.0, 0.0, 0.0)
        return self.buffer.lookup_2d(self.odom_frame, frame, None)

    def kept(self) -> bool:
        """True when something is kept in `map_frame` (a goal or the map's disks)."""
        return (self.goal is not None and self.goal.frame == self.map_frame) or (
            len(self.map_disks) > 0 and self.disks_frame == self.map_frame)

    def now(self) -> Pose2D | None:
        """odom -> map with the latest transforms (the identity when nothing is kept in
        map), or None while map -> odom is not known."""
        if not self.kept():
            return Pose2D(0.0, 0.0, 0.0)
        try:
            return self.to_odom(self.map_frame)
        except TransformError:
            return None

    def goal_in_odom(self, transform: Pose2D) -> tuple[float, float] | None:
        if self.goal is None:
            return None
        if self.goal.frame in ("", self.odom_frame):
            return self.goal.x, self.goal.y
        p = transform.apply([[self.goal.x, self.goal.y]])[0]
        return float(p[0]), float(p[1])

    def disks_in_odom(self, transform: Pose2D) -> FloatArray:
        if not len(self.map_disks) or self.disks_frame in ("", self.odom_frame):
            return self.map_disks
        return disks_in(transform, self.map_disks)

    def moved(self, transform: Pose2D) -> float:
        """How far the goal or any map disk moved in odom since the plan in force (m)."""
        if self.used is None:
            return 0.0
        points = [self.corners] if len(self.map_disks) else []
        if self.goal is not None and self.goal.frame not in ("", self.odom_frame):
            points.append(np.array([[self.goal.x, self.goal.y]]))
        if not points:
            return 0.0
        return displacement(self.used, transform, np.vstack(points))
