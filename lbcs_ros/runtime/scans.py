# SPDX-License-Identifier: Apache-2.0
"""The controller's scan pipeline without ROS: odometry and scans in, new obstacle disks and
"the plan is blocked" out, within the scan that showed it.

A scan waits until odometry at or after its last beam has arrived (poses are interpolated,
never extrapolated); then its points go into the obstacle layer, and the disks of the cells
it newly marked are checked against the part of the plan still ahead (docs/scans.md).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from lbcs_ros.core.potentials import FloatArray
from lbcs_ros.perception.obstacle_layer import LayerUpdate, ObstacleLayer
from lbcs_ros.perception.scan import LaserScan, Mounting, ScanPoints, scan_points
from lbcs_ros.perception.transforms import NS, Pose2D
from lbcs_ros.planning.blocked import blocked_pieces
from lbcs_ros.planning.paths import PlannedPath


@dataclass(frozen=True)
class ScanResult:
    """One processed scan: its points, what the layer changed, the disks it added (of the
    cells not found before, with `ScanWatch.remembered`), the pieces of the plan those
    disks block (indices into the plan's pieces)."""

    stamp_ns: int
    points: ScanPoints
    update: LayerUpdate
    added_disks: FloatArray
    blocked: np.ndarray

    @property
    def replan(self) -> bool:
        return self.blocked.size > 0


@dataclass
class ScanWatch:
    """Odometry history, scans waiting for it, the layer, and the plan to check."""

    layer: ObstacleLayer
    mounting: Mounting
    radius: float
    margin: float = 0.0
    mark_range: float = math.inf
    clear_range: float | None = None
    history_ns: int = 2 * NS
    path: PlannedPath | None = None
    ahead: int = 0  # the first piece of the plan not yet passed
    stamps: deque[int] = field(default_factory=deque)
    poses: deque[tuple[float, float, float]] = field(default_factory=deque)
    waiting: deque[LaserScan] = field(default_factory=deque)
    dropped: int = 0  # scans older than the odometry kept (the node warns)
    remembered: np.ndarray | None = None
    """Cells found before (bool, the layer's shape), or None. Given, a cell the layer marks
    again after clearing it is not new (for a static world: a beam grazing an obstacle's
    edge clears its cell), and the mask grows by every new cell."""
    hold_out: Callable[[LaserScan, ScanPoints], np.ndarray] | None = None
    """Called with each scan and its points before the layer takes them: the beams (bool)
    that clear but mark nothing (a moving obstacle's: `runtime.sensing`'s tracker)."""

    def set_path(self, path: PlannedPath | None, ahead: int = 0) -> None:
        self.path, self.ahead = path, ahead

    def add_odometry(self, stamp_ns: int, pose: Pose2D) -> list[ScanResult]:
        """One odometry pose (odom -> base_link); the scans it completes, processed."""
        if self.stamps and stamp_ns <= self.stamps[-1]:
            return []  # a repeat or out of order: tf2 keeps the first
        self.stamps.append(int(stamp_ns))
        self.poses.append((pose.x, pose.y, pose.yaw))
        while len(self.stamps) > 2 and self.stamps[1] < stamp_ns - self.history_ns:
            self.stamps.popleft()
            self.poses.popleft()
        done = []
        while self.waiting and self.waiting[0].last_stamp_ns <= stamp_ns:
            result = self._process(self.waiting.popleft())
            if result is not None:
                done.append(result)
        return done

    def add_scan(self, scan: LaserScan) -> ScanResult | None:
        """Process `scan` now if odometry covers it, else keep it for `add_odometry`."""
        if self.stamps and scan.last_stamp_ns <= self.stamps[-1]:
            return self._process(scan)
        self.waiting.append(scan)
        return None

    def _process(self, scan: LaserScan) -> ScanResult | None:
        if not self.stamps or scan.stamp_ns < self.stamps[0]:
            self.dropped += 1  # older than the odometry kept: it cannot be placed
            return None
        stamps = np.fromiter(self.stamps, dtype=np.float64, count=len(self.stamps))
        poses = np.array(self.poses, dtype=np.float64)
        if len(stamps) == 1:  # one pose: the scan is at that instant
            stamps, poses = np.array([stamps[0], stamps[0] + 1.0]), np.vstack((poses, poses))
        points = scan_points(scan, stamps, poses, self.mounting, self.clear_range)
        clear = math.inf if self.clear_range is None else self.clear_range
        held = None if self.hold_out is None else self.hold_out(scan, points)
        update = self.layer.update(points, self.mark_range, clear, held)
        added = update.added
        if self.remembered is not None:
            added = added[~self.remembered[added[:, 0], added[:, 1]]]
            self.remembered[added[:, 0], added[:, 1]] = True
        disks = self.layer.disks(added)
        blocked = np.zeros(0, dtype=np.int64)
        if self.path is not None and len(disks):
            blocked = blocked_pieces(self.path, disks, self.radius, self.margin)
            blocked = blocked[blocked >= self.ahead]
        return ScanResult(scan.stamp_ns, points, update, disks, blocked)
