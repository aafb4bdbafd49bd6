# SPDX-License-Identifier: Apache-2.0
"""The detector's scans, without ROS: `runtime.sensing.Sensing` (the offline loop's own
scan -> obstacles -> plan check) fed the node's odometry and scans; a scan that shows the
plan ahead blocked plans the goal in force again at once (`GoalPlanner.again`), among every
disk the scans found, and the new plan comes into force with the next odom.

The layer is `sensing.world_layer` of the scenario (aligned with the file's map when it has
one; else a square around start, target and the disks, grown by the laser's range). The
disks it finds are in odom, so they go with every plan on lbcs/obstacles as they are. The
cells of the map's covering disks that the plan in force was made among (the file's, or a
map from the `map` topic, in odom with the map -> odom of that plan) are known to the layer:
a scan of the map's walls finds nothing new. With a real laser (no `lidar` in the scenario:
its noise unknown) a return within one cell of a known cell is not new either.

Every scan also goes through the tracker (`Sensing`, tracking on): `tracks` after each scan
are the confirmed tracks, (k, 5) [x, y, r, vx, vy] in odom at `tracks_time` (s, the
scan's middle beam), published on lbcs/tracks; `on_tracks` is called with each.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from lbcs_ros.core.potentials import FloatArray
from lbcs_ros.perception.scan import LaserScan, Mounting
from lbcs_ros.perception.transforms import Pose2D
from lbcs_ros.runtime.goals import GoalPlanner, Plan, Verdict
from lbcs_ros.runtime.map_frame import NO_DISKS
from lbcs_ros.runtime.sensing import (
    BLOCKING_SHARE,
    SensedScan,
    Sensing,
    disk_cells,
    world_layer,
)
from lbcs_ros.scenario.lidar import LidarSettings


class DetectorScans:
    """Odometry and scans into `Sensing`; what to say when a scan made the detector plan."""

    def __init__(self, planner: GoalPlanner,
                 on_tracks: Callable[[int, FloatArray], None] | None = None) -> None:
        self.planner = planner
        self.on_tracks = on_tracks  # (stamp ns of the tracks' time, disks) after each scan
        self.sensing: Sensing | None = None  # made by the first scan (its range)
        self.last: tuple[int, Pose2D] | None = None  # odometry before the first scan
        self._known = NO_DISKS.tobytes()  # the map disks the layer knows (their bytes)

    def start(self, scan: LaserScan, mounting: Mounting) -> Sensing:
        """The sensing of the plan in force, its layer reaching the first scan's range."""
        scenario = self.planner.current.scenario
        real = scenario.lidar is None
        if real:  # a real laser: the layer reaches as far as it sees
            scenario = dataclasses.replace(scenario, lidar=LidarSettings(
                range_max=scan.range_max, range_min=scan.range_min))
        sensing = Sensing(scenario, world_layer(scenario, known_margin=1 if real else None),
                          tracking=True)
        sensing.watch.mounting = mounting
        if self.last is not None:
            sensing.add_odometry(*self.last)
        self.sensing = sensing
        self._know(self.planner.current.map_disks)
        return sensing

    def follow(self, plan: Plan) -> None:
        """The plan in force now: the scans check it from its first piece."""
        landmark_plan = plan.scenario.landmark_plan
        if self.sensing is None or landmark_plan is None:
            return
        self._know(plan.map_disks)
        self.sensing.plan = landmark_plan
        self.sensing.watch.set_path(landmark_plan.path)
        self.sensing.watch.margin = BLOCKING_SHARE * landmark_plan.margin

    def _know(self, map_disks: FloatArray) -> None:
        """The map's disks (odom) of the plan in force are the layer's known cells; what
        was found on them is no longer new."""
        assert self.sensing is not None
        key = np.ascontiguousarray(map_disks, dtype=float).tobytes()
        if key == self._known:
            return  # the same map, not moved: nothing to do
        self._known = key
        layer = self.sensing.layer
        layer.know(disk_cells(map_disks, layer))
        self.sensing.relearn()
        self.planner.sensed = self.sensing.found

    def odom(self, stamp_ns: int, pose: tuple[float, float, float]) -> list[Verdict]:
        x, y, yaw = (float(v) for v in pose[:3])
        if self.sensing is None:
            self.last = (stamp_ns, Pose2D(x, y, yaw))
            return []
        seen = self.sensing.add_odometry(stamp_ns, Pose2D(x, y, yaw))
        self.sensing.progress(x, y)
        return [v for s in seen for v in self._took(s, stamp_ns)]

    def scan(self, scan: LaserScan, mounting: Mounting) -> list[Verdict]:
        sensing = self.sensing or self.start(scan, mounting)
        sensing.watch.mounting = mounting
        seen = sensing.add_scan(scan)
        return [] if seen is None else self._took(seen, scan.stamp_ns)

    def _took(self, seen: SensedScan, stamp_ns: int) -> list[Verdict]:
        assert self.sensing is not None
        if self.on_tracks is not None and math.isfinite(seen.tracks_time):
            self.on_tracks(round(seen.tracks_time * 1e9), seen.tracks)
        sensed = self.sensing.recheck(seen)
        self.planner.sensed = self.sensing.found
        if not sensed.blocked:
            return []
        verdict = self.planner.again(f"the scan of t = {stamp_ns * 1e-9:.3f} s blocks the "
                                     f"plan: {len(self.sensing.found)} disks found")
        return [] if verdict is None else [verdict]
