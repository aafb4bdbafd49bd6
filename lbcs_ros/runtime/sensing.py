# SPDX-License-Identifier: Apache-2.0
"""Scan -> obstacles -> replan, without ROS: what the robot knows of its world (docs/scans.md).

`Sensing` holds the known disks (the scenario's obstacles, the map's disks among them) and
a `ScanWatch` (its obstacle layer, the odometry, the plan check). Fed odometry and scans, it
says which disks the robot knows now (known + the layer's), whether the plan ahead is
blocked, and makes a new plan (`planning.landmarks.plan_landmarks`) from the robot's pose
with every disk known now. It counts the scans and the replans. The controller node and
`lbcs simulate` (`runtime.scanned_run`) call the same object.

The disks the layer finds take `Gains.beta_found` in (25); a world's `field()` is
`world().field()`.

With `tracking` (on by default when the scenario has moving obstacles) every scan also goes
through the tracker (`perception.tracker`, docs/scans.md "Tracking moving obstacles"): the
layer's known and found cells are its `StaticCells` (walls are not tracked), and the beams
of the things it tracks are kept out of the layer. Without `remember` (the detector node:
the layer's cells are cleared by later beams) those of the confirmed tracks at least
`STILL_SPEED` fast: a still unknown disk is marked at its first scan, as without tracking,
and a passer-by only in the 2 scans before its track is confirmed, cleared by the beams
that later pass where it was. With `remember` (`lbcs simulate`: a cell found stays found)
the beams of every thing clustered (a cluster of covering radius up to `THING_RADIUS`)
unless its track is slower than `STILL_SPEED` after `STILL_HITS` hits: a passer-by is never
a wall, not even before its track is confirmed; a still unknown disk is marked once its
track has those hits, and then its returns are static cells: its track ends. A disk that
truly moves slower than that is a wall (offline it leaves its cells behind).
`SensedScan.tracks` are the confirmed tracks, [x, y, r, vx, vy] in odom at `tracks_time`;
`moving_obstacles` turns every track, tentative ones too, into the constant-velocity
obstacles of (24).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.core.motion import MovingObstacle, motion_data, place_obstacles
from lbcs_ros.core.potentials import FloatArray
from lbcs_ros.perception.lidar import Grid
from lbcs_ros.perception.obstacle_layer import ObstacleLayer
from lbcs_ros.perception.scan import LaserScan, Mounting, ScanPoints
from lbcs_ros.perception.tracker import ClusterRules, StaticCells, Tracker, Tracks
from lbcs_ros.perception.transforms import Pose2D
from lbcs_ros.planning.blocked import piece_distances
from lbcs_ros.planning.landmarks import LandmarkPlan, plan_landmarks
from lbcs_ros.planning.paths import PlannedPath
from lbcs_ros.runtime.scans import ScanResult, ScanWatch
from lbcs_ros.scenario.model import Scenario

# A plan is blocked when a new disk takes more than this share of the margin it was planned
# with (it still keeps the rest): a plan that passes a half-seen obstacle at its margin is
# not replanned for every cell more of that obstacle the next scans show.
BLOCKING_SHARE = 0.5

# Layer cells per robot radius by default: fine against the robot, few disks for (24).
CELLS_PER_RADIUS = 10.0
# At most this many cells a side (about 4 million in all): a wider world gets coarser cells,
# not a grid that outgrows the memory (a world the paper allows may span 30,000 km).
MAX_LAYER_SIDE = 2048

# A track is still (its cells go to the layer) when its estimated speed is below this
# (m/s: a disk this slow moves less than 5 cm in a second) after STILL_HITS hits.
STILL_SPEED = 0.05
STILL_HITS = 10

# The tracker's clusters up to this covering radius (m) are things: two or three disks
# side by side moving together are one cluster, and not a wall (`ClusterRules.max_radius`).
THING_RADIUS = 3.0

# A track's disk in (24) is its radius grown by this many standard deviations of its
# position, plus as many of its velocity times the time it is predicted over.
TRACK_SIGMAS = 3.0


def default_resolution(scenario: Scenario) -> float:
    """The layer's cell size (m) when none is given: r_a / CELLS_PER_RADIUS, at least 0.05."""
    return max(0.05, scenario.robot_radius / CELLS_PER_RADIUS)


def world_layer(scenario: Scenario, resolution: float | None = None,
                known_margin: int | None = None) -> ObstacleLayer:
    """An obstacle layer covering what the lidar can see of the scenario's world.

    With a map: aligned with the map's grid (its occupied cells known). Without: a square
    of its own around start, target and every disk, grown by the lidar's range, with cells
    coarser than `resolution` where the square would be more than MAX_LAYER_SIDE cells wide.
    `known_margin` (cells) defaults to 1 with a map or a noisy lidar, else 0."""
    if scenario.world_map is not None:
        grid = scenario.world_map.grid()
        known = grid.blocked(scenario.world_map.unknown_is_occupied)
        return ObstacleLayer(known.shape, grid.resolution, grid.origin[:2], known=known,
                             known_margin=1 if known_margin is None else known_margin)
    res = default_resolution(scenario) if resolution is None else float(resolution)
    reach = scenario.lidar.range_max if scenario.lidar is not None else 0.0
    disks = np.vstack((scenario.obstacles, scenario.unknown_obstacles)).reshape(-1, 3)
    xs = [scenario.start[0], scenario.target[0], *(disks[:, 0] - disks[:, 2]),
          *(disks[:, 0] + disks[:, 2])]
    ys = [scenario.start[1], scenario.target[1], *(disks[:, 1] - disks[:, 2]),
          *(disks[:, 1] + disks[:, 2])]
    half = 0.5 * max(max(xs) - min(xs), max(ys) - min(ys)) + reach + res
    if 2.0 * half > MAX_LAYER_SIDE * res:
        res = 2.0 * half / MAX_LAYER_SIDE
        half += res
    own = ObstacleLayer.around((0.5 * (max(xs) + min(xs)), 0.5 * (max(ys) + min(ys))), half,
                               res)
    # The cells the known disks meet are known: a return from a known disk is not new.
    # Without noise a return lies on the disk, in such a cell, so no margin is needed.
    noisy = scenario.lidar is not None and scenario.lidar.noise_std > 0.0
    margin = int(noisy) if known_margin is None else known_margin
    return ObstacleLayer(own.marked.shape, res, own.origin,
                         known=disk_cells(scenario.obstacles, own), known_margin=margin)


def disk_cells(disks: FloatArray, layer: ObstacleLayer) -> np.ndarray:
    """(rows, cols) bool: the cells of `layer`'s grid that some disk [x, y, r] meets."""
    rows, cols = layer.marked.shape
    res = layer.resolution
    out = np.zeros((rows, cols), dtype=bool)
    for x, y, r in np.asarray(disks, dtype=float).reshape(-1, 3):
        j0 = max(0, math.floor((y - r - layer.origin[1]) / res))
        i0 = max(0, math.floor((x - r - layer.origin[0]) / res))
        i1 = min(cols - 1, math.floor((x + r - layer.origin[0]) / res))
        j1 = min(rows - 1, math.floor((y + r - layer.origin[1]) / res))
        if i0 > i1 or j0 > j1:
            continue
        cx = layer.origin[0] + (np.arange(i0, i1 + 1) + 0.5) * res
        cy = layer.origin[1] + (np.arange(j0, j1 + 1) + 0.5) * res
        # the nearest point of each cell to the centre
        nx = np.clip(x, cx - 0.5 * res, cx + 0.5 * res)
        ny = np.clip(y, cy - 0.5 * res, cy + 0.5 * res)
        out[j0:j1 + 1, i0:i1 + 1] |= ((ny[:, None] - y) ** 2 + (nx[None, :] - x) ** 2) <= r * r
    return out


class TrueWorld:
    """What the simulated lidar sees: the obstacles, the unknown obstacles and the map's
    own cells (not their disks); one noise generator per run (`LidarSettings.rng`)."""

    def __init__(self, scenario: Scenario) -> None:
        if scenario.lidar is None:
            raise ScenarioError("lidar", "needed to simulate a scan")
        self.lidar = scenario.lidar
        self.sensor = scenario.lidar.sensor()
        self.grid: Grid | None = None
        if scenario.world_map is not None:  # the map's cells stop beams, not their cover
            grid = scenario.world_map.grid()
            self.grid = Grid(grid.blocked(scenario.world_map.unknown_is_occupied),
                             grid.resolution, grid.origin)
        self.disks = np.vstack((scenario.listed_obstacles.reshape(-1, 3),
                                scenario.unknown_obstacles)).reshape(-1, 3)
        moving = scenario.moving_obstacles
        self.motion = motion_data(len(self.disks), moving)
        if moving:
            self.disks = np.vstack((self.disks, [[*m.start(), m.radius] for m in moving]))
        self.rng = scenario.lidar.rng()

    def scan(self, pose: Pose2D, stamp_ns: int) -> LaserScan:
        """One simulated scan at `pose`, all beams at `stamp_ns` (time_increment 0: the
        simulated laser is instantaneous, so the moving obstacles are where they are then,
        and the scan's time is the time of every beam)."""
        s = self.sensor
        if self.motion.count.shape[0]:
            place_obstacles(self.disks, self.motion, stamp_ns * 1e-9)
        ranges = s.scan(pose, self.disks, self.grid, self.rng if s.noise_std > 0.0 else None)
        return LaserScan(s.angle_min, s.angle_increment, 0.0, s.range_min, s.range_max,
                         ranges, int(stamp_ns))


@dataclass
class SensedScan:
    """One processed scan: the watch's result, whether the plan ahead is blocked, and the
    confirmed tracks after it ((k, 5) [x, y, r, vx, vy] in odom at `tracks_time` s; none
    without tracking)."""

    result: ScanResult
    blocked: bool
    tracks: FloatArray = dataclasses.field(default_factory=lambda: np.zeros((0, 5)))
    tracks_time: float = math.nan


def moving_obstacles(tracks: Tracks, t: float, horizon: float,
                     sigmas: float = TRACK_SIGMAS) -> tuple[MovingObstacle, ...]:
    """The tracks (at time `t`) as constant-velocity obstacles (`core.motion`, centres at
    time 0 = o(t) - v t): each radius grown by `sigmas` standard deviations of the centre
    (the largest axis of its covariance) and of the velocity times `horizon` (s, how long
    the prediction is used): the estimate's own uncertainty, not a guarantee."""
    out = []
    for disk, cov in zip(tracks.disks, tracks.covariance, strict=True):
        x, y, r, vx, vy = (float(v) for v in disk)
        pos = math.sqrt(max(0.0, float(np.linalg.eigvalsh(cov[:2, :2])[-1])))
        vel = math.sqrt(max(0.0, float(np.linalg.eigvalsh(cov[2:, 2:])[-1])))
        out.append(MovingObstacle(radius=r + sigmas * (pos + vel * horizon),
                                  position=(x - vx * t, y - vy * t), velocity=(vx, vy)))
    return tuple(out)


class Sensing:
    """The robot's knowledge of its world, scan by scan (module doc).

    `scenario` gives the known disks, gains, radius and target; `layer` defaults to
    `world_layer(scenario)`; `mounting` to the scenario's lidar's (else centred).
    """

    def __init__(self, scenario: Scenario, layer: ObstacleLayer | None = None,
                 mounting: Pose2D | None = None, remember: bool = False,
                 tracking: bool | None = None) -> None:
        if scenario.moving_obstacles:  # the true ones: the robot knows only its tracks
            scenario = scenario.without_moving()
            tracking = True if tracking is None else tracking
        self.scenario = scenario
        # remember: a cell once marked stays known (a static world: `lbcs simulate`), else
        # the layer's cells as they are now (cleared by later beams, as Nav2's layer)
        self.remember = remember
        self.known = np.asarray(scenario.obstacles, dtype=float).reshape(-1, 3)
        if mounting is None:
            lidar = scenario.lidar
            mounting = Pose2D(*lidar.mounting) if lidar is not None else Pose2D(0.0, 0.0, 0.0)
        layer = world_layer(scenario) if layer is None else layer
        clear = scenario.lidar.range_max if scenario.lidar is not None else None
        self.watch = ScanWatch(layer, Mounting.of(mounting), scenario.robot_radius,
                               clear_range=clear)
        plan = scenario.landmark_plan
        self.plan: LandmarkPlan | None = plan
        if plan is not None:
            self.watch.set_path(plan.path)
            self.watch.margin = BLOCKING_SHARE * plan.margin
        self.scans = 0
        self.replans = 0
        self.found: FloatArray = np.zeros((0, 3))  # the layer's disks, after the last scan
        if remember:
            self.watch.remembered = np.zeros(layer.marked.shape, dtype=bool)
        self._world: Scenario | None = scenario
        self.tracker: Tracker | None = (
            Tracker(clustering=ClusterRules(max_radius=THING_RADIUS)) if tracking else None)
        self.tracks = Tracks(np.zeros(0, dtype=np.int64), np.zeros((0, 5)),
                             np.zeros((0, 4, 4)), np.zeros(0, dtype=np.int64))
        self.tracks_time = math.nan
        self._static: tuple[FloatArray, StaticCells] | None = None
        if self.tracker is not None:
            self.watch.hold_out = self._track

    @property
    def layer(self) -> ObstacleLayer:
        return self.watch.layer

    @property
    def path(self) -> PlannedPath | None:
        return self.plan.path if self.plan is not None else None

    def disks(self) -> FloatArray:
        """(a) Every disk the robot knows now: the known ones, then the layer's."""
        return np.vstack((self.known, self.found))

    def world(self) -> Scenario:
        """The scenario with every disk known now as its obstacles (beta_found for the
        layer's): what the potentials (24), the guard and the planner take."""
        if self._world is None:
            s = self.scenario
            beta = (*s.gains.beta, *(s.gains.beta_found,) * len(self.found))
            self._world = dataclasses.replace(
                s, obstacles=self.disks(), gains=dataclasses.replace(s.gains, beta=beta),
                landmark_plan=self.plan)
        return self._world

    def add_odometry(self, stamp_ns: int, pose: Pose2D) -> list[SensedScan]:
        """An odometry pose; the scans it completes, processed (`ScanWatch.add_odometry`)."""
        return [self._sensed(r) for r in self.watch.add_odometry(stamp_ns, pose)]

    def add_scan(self, scan: LaserScan) -> SensedScan | None:
        """A scan: processed now if odometry covers it, else later (by `add_odometry`)."""
        result = self.watch.add_scan(scan)
        return None if result is None else self._sensed(result)

    def _static_cells(self) -> StaticCells:
        """The layer's known cells and those found (remembered ones too), for the tracker;
        made again when the found disks change."""
        if self._static is None or self._static[0] is not self.found:
            layer = self.layer
            found = self.watch.remembered if self.watch.remembered is not None \
                else layer.marked
            # no margin of its own: a return in a static cell marks nothing new in the layer
            # (known, or found already); one beside it would, and a passer-by's next returns
            # would then be beside that one: a trail of walls
            self._static = (self.found, StaticCells(layer.near_known | found,
                                                    layer.resolution, layer.origin, margin=0))
        return self._static[1]

    def _track(self, scan: LaserScan, points: ScanPoints) -> np.ndarray:
        """`ScanWatch.hold_out`: the tracker's scan; the beams that must not mark the layer
        (every thing clustered but those of surely still tracks: module doc)."""
        tracker = self.tracker
        assert tracker is not None
        self.tracks = tracker.scan(scan, points, self._static_cells())
        self.tracks_time = float(tracker.time) if tracker.time is not None else math.nan
        clusters = tracker.clusters
        assert clusters is not None
        if self.watch.remembered is None:  # a cell marked is cleared by the beams later
            moving = np.setdiff1d(self.tracks.ids, tracker.still(STILL_SPEED, 0))
            return np.isin(clusters.labels, np.flatnonzero(np.isin(tracker.assigned, moving)))
        held = clusters.objects.copy()
        settled = np.flatnonzero(np.isin(tracker.assigned, tracker.still(STILL_SPEED, STILL_HITS)))
        if settled.size:
            held &= ~np.isin(clusters.labels, settled)
        return held

    def moving_obstacles(self, horizon: float) -> tuple[MovingObstacle, ...]:
        """Every track now, tentative ones too, as moving obstacles used for `horizon` s
        (`moving_obstacles`). A tentative track is a thing seen once or twice: it may be a
        disk that just came out from behind another, near the robot; held out of (24)
        until confirmed (3 scans), it is not avoided for those scans. Born at velocity 0
        with the initial velocity spread, its disk is grown by that spread's 3 sigma."""
        tracker = self.tracker
        if tracker is None or not len(tracker.ids):
            return ()
        return moving_obstacles(tracker.confirmed(tentative=True), self.tracks_time, horizon)

    def moving_world(self, horizon: float) -> Scenario:
        """`world()` with the tracks as its moving obstacles (`moving_obstacles`, beta_found
        each): the last rows of its field, `core.motion.motion_data` from len(obstacles)."""
        world = self.world()
        moving = self.moving_obstacles(horizon)
        if not moving:
            return world
        gains = world.gains
        return dataclasses.replace(world, moving_obstacles=moving, gains=dataclasses.replace(
            gains, beta=(*gains.beta, *(gains.beta_found,) * len(moving))))

    def _sensed(self, result: ScanResult) -> SensedScan:
        self.scans += 1
        remembered = self.watch.remembered
        if remembered is not None:
            if len(result.added_disks):
                self.found = self.layer.disks(np.argwhere(remembered))
                self._world = None
        elif len(result.update.added) or len(result.update.removed):
            self.found = self.layer.disks()
            self._world = None
        return SensedScan(result, bool(result.replan), self.tracks.disks,  # (b)
                          self.tracks_time)

    def relearn(self) -> None:
        """The layer's known cells changed (`ObstacleLayer.know`): the disks found again."""
        remembered = self.watch.remembered
        if remembered is not None:
            remembered &= ~self.layer.near_known
            self.found = self.layer.disks(np.argwhere(remembered))
        else:
            self.found = self.layer.disks()
        self._world = None
        self._static = None

    def progress(self, x: float, y: float) -> None:
        """The robot is at (x, y): the pieces of the plan before the one nearest it are
        passed, and no longer checked."""
        path = self.path
        if path is not None and len(path.vertices) > 1:
            d = piece_distances(path, np.array([[x, y]]))[:, 0]
            self.watch.ahead = max(self.watch.ahead, int(np.argmin(d)))

    def recheck(self, seen: SensedScan) -> SensedScan:
        """`seen` with its blocked pieces from `watch.ahead` on only (after `progress`)."""
        blocked = seen.result.blocked[seen.result.blocked >= self.watch.ahead]
        result = dataclasses.replace(seen.result, blocked=blocked)
        return dataclasses.replace(seen, result=result, blocked=bool(result.replan))

    def replan(self, x: float, y: float, attempt: int = 0) -> LandmarkPlan | str:
        """(c) A plan from (x, y) to the target among every disk known now, or why there is
        none; a plan is kept (the check goes on against it) and counted."""
        plan = plan_landmarks(self.world(), (float(x), float(y)), self.scenario.target,
                              attempt)
        if isinstance(plan, LandmarkPlan):
            self.replans += 1
            self.plan = plan
            self.watch.set_path(plan.path)
            self.watch.margin = BLOCKING_SHARE * plan.margin
            self._world = None
        return plan

    def clearance(self, x: float, y: float) -> float:
        """The robot's gap to the nearest known disk at (x, y) (inf with none)."""
        d = self.disks()
        if not len(d):
            return math.inf
        return float((np.hypot(d[:, 0] - x, d[:, 1] - y) - d[:, 2]).min()
                     - self.scenario.robot_radius)
