# SPDX-License-Identifier: Apache-2.0
"""The simulated lidar: beams from the laser against the obstacle disks (22) and a grid's
occupied cells, as REP 117 readings.

The laser sits at the mounting (x, y, yaw) on base_link of the robot's pose (x, y, yaw);
beam i leaves it at angle_min + i * angle_increment in the laser frame. The true range is
the distance to the first disk or blocked cell the beam meets (0 from inside one); the
reading is that range plus N(0, noise_std^2) (a seeded generator), then REP 117: below
range_min -inf, above range_max (or no return at all) +inf. The kernels are compiled with
`lbcs_ros.core.jit` (LBCS_JIT=0 runs them interpreted, the same numbers).

Grid: a (rows, cols) boolean array, True where a beam stops, row 0 at the bottom as in an
OccupancyGrid, `resolution` m per cell, `origin` (x, y, yaw) the pose of cell (0, 0)'s
lower-left corner. Cells outside the array stop nothing. The beam walks the cells it
crosses exactly (`raster`: Amanatides and Woo's traversal), so a beam never skips a corner
cell.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.core.jit import jit
from lbcs_ros.core.potentials import FloatArray
from lbcs_ros.perception.raster import clip, first_cell, step
from lbcs_ros.perception.transforms import Pose2D

TWO_PI = 2.0 * math.pi
# A laser at base_link's origin, looking along its x axis.
CENTRED = Pose2D(0.0, 0.0, 0.0)


@jit
def ray_disks(ox: float, oy: float, angles: FloatArray, disks: FloatArray,
              out: FloatArray) -> None:
    """out[i] = min(out[i], distance along the ray at angles[i] to the first disk [x, y, r]).

    The ray p = o + t u meets |p - c| = r at t = b - sqrt(b^2 - c2) with b = (c - o).u and
    c2 = |c - o|^2 - r^2; an origin inside a disk (c2 <= 0) gives 0.
    """
    for i in range(angles.shape[0]):
        ux, uy = math.cos(angles[i]), math.sin(angles[i])
        best = out[i]
        for k in range(disks.shape[0]):
            dx, dy = disks[k, 0] - ox, disks[k, 1] - oy
            c2 = dx * dx + dy * dy - disks[k, 2] * disks[k, 2]
            if c2 <= 0.0:
                best = 0.0
                break
            b = dx * ux + dy * uy
            disc = b * b - c2
            if b <= 0.0 or disc < 0.0:
                continue
            t = b - math.sqrt(disc)
            if t < best:
                best = t
        out[i] = best


@jit
def ray_grid(ox: float, oy: float, angles: FloatArray, blocked: np.ndarray, resolution: float,
             gx: float, gy: float, gyaw: float, max_range: float, out: FloatArray) -> None:
    """out[i] = min(out[i], distance along the ray at angles[i] to the first blocked cell
    within max_range), walking the cells the ray crosses (Amanatides-Woo)."""
    rows, cols = blocked.shape[0], blocked.shape[1]
    c, s = math.cos(gyaw), math.sin(gyaw)
    # the origin in cell units of the grid's own frame
    u0 = (c * (ox - gx) + s * (oy - gy)) / resolution
    v0 = (-s * (ox - gx) + c * (oy - gy)) / resolution
    reach = max_range / resolution
    for i in range(angles.shape[0]):
        du, dv = math.cos(angles[i] - gyaw), math.sin(angles[i] - gyaw)
        limit = min(reach, out[i] / resolution)
        enter, leave = clip(u0, v0, du, dv, cols, rows, limit)
        if enter > leave:
            continue
        ci, cj, next_u, next_v = first_cell(u0, v0, du, dv, enter, cols, rows)
        t = enter
        while t <= leave:
            if blocked[cj, ci]:
                out[i] = t * resolution
                break
            t, ci, cj, next_u, next_v = step(ci, cj, next_u, next_v, du, dv)
            if ci < 0 or ci >= cols or cj < 0 or cj >= rows:
                break


@dataclass(frozen=True)
class Grid:
    """Cells a beam stops at: `blocked` (rows, cols) bool, row 0 at the bottom."""

    blocked: np.ndarray
    resolution: float
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        blocked = np.ascontiguousarray(self.blocked, dtype=np.bool_)
        if blocked.ndim != 2:
            raise ScenarioError("grid", f"must be a 2-D array, got shape {blocked.shape}")
        if not (math.isfinite(self.resolution) and self.resolution > 0.0):
            raise ScenarioError("grid.resolution", f"must be > 0, got {self.resolution!r}")
        if len(self.origin) != 3 or not all(math.isfinite(v) for v in self.origin):
            raise ScenarioError("grid.origin", f"must be finite [x, y, yaw], got "
                                f"{list(self.origin)}")
        object.__setattr__(self, "blocked", blocked)

    @classmethod
    def from_occupancy(cls, data: np.ndarray, resolution: float,
                       origin: tuple[float, float, float], occupied: int = 65,
                       unknown_blocks: bool = False) -> Grid:
        """From OccupancyGrid values (-1 unknown, 0..100): cells >= `occupied` stop beams
        (map_server's occupied_thresh 0.65), unknown ones if `unknown_blocks`."""
        values = np.asarray(data)
        blocked = values >= occupied
        if unknown_blocks:
            blocked |= values < 0
        return cls(blocked, float(resolution), origin)


@dataclass(frozen=True)
class Lidar:
    """A planar laser: `beams` over `field_of_view` (centred on the laser's x axis), ranges
    in [range_min, range_max], Gaussian range noise of `noise_std`, mounted at `mounting`
    (x, y, yaw on base_link). A full circle (2 pi) has no beam twice: angle_increment is
    fov / beams there, fov / (beams - 1) otherwise."""

    beams: int = 360
    field_of_view: float = TWO_PI
    range_min: float = 0.12
    range_max: float = 12.0
    noise_std: float = 0.0
    mounting: Pose2D = CENTRED

    def __post_init__(self) -> None:
        if isinstance(self.beams, bool) or not isinstance(self.beams, int) or self.beams < 1:
            raise ScenarioError("lidar.beams", f"must be an integer >= 1, got {self.beams!r}")
        if not 0.0 < self.field_of_view <= TWO_PI:
            raise ScenarioError("lidar.field_of_view", f"must be in (0, 2 pi], got "
                                f"{self.field_of_view!r}")
        if not (math.isfinite(self.range_min) and self.range_min >= 0.0):
            raise ScenarioError("lidar.range_min", f"must be >= 0, got {self.range_min!r}")
        if not (math.isfinite(self.range_max) and self.range_max > self.range_min):
            raise ScenarioError("lidar.range_max", f"must be finite and > range_min, got "
                                f"{self.range_max!r}")
        if not (math.isfinite(self.noise_std) and self.noise_std >= 0.0):
            raise ScenarioError("lidar.noise_std", f"must be >= 0, got {self.noise_std!r}")

    @property
    def angle_increment(self) -> float:
        if self.beams == 1:
            return 0.0
        full = self.field_of_view >= TWO_PI - 1e-12
        return self.field_of_view / (self.beams if full else self.beams - 1)

    @property
    def angle_min(self) -> float:
        return -0.5 * self.field_of_view if self.beams > 1 else 0.0

    @property
    def angle_max(self) -> float:
        return self.angle_min + self.angle_increment * (self.beams - 1)

    def beam_angles(self) -> FloatArray:
        """Each beam's angle in the laser frame."""
        return self.angle_min + self.angle_increment * np.arange(self.beams)

    def swept_ranges(self, poses: FloatArray, disks: FloatArray, grid: Grid | None = None,
                     moving: FloatArray | None = None) -> FloatArray:
        """`true_ranges` with beam i taken from the robot's pose poses[i] ((beams, 3) of
        x, y, yaw): a laser that turns while the robot moves (the simulator's). `moving`
        ((beams, m, 3)): disks that beam i sees too, where they are at its time."""
        poses = np.asarray(poses, dtype=np.float64)
        if poses.shape != (self.beams, 3):
            raise ScenarioError("poses", f"must be ({self.beams}, 3), got {poses.shape}")
        obs = disk_array(disks)
        out = np.full(self.beams, math.inf)
        relative = self.beam_angles()
        for i in range(self.beams):
            laser = Pose2D(*poses[i]).compose(self.mounting)
            angle = np.array([laser.yaw + relative[i]])
            # a view: the kernels write the range into out
            self._cast(laser, angle, obs, grid, out[i:i + 1])
            if moving is not None:
                ray_disks(laser.x, laser.y, angle, moving[i], out[i:i + 1])
        return out

    def _cast(self, laser: Pose2D, angles: FloatArray, obs: FloatArray, grid: Grid | None,
              out: FloatArray) -> None:
        ray_disks(laser.x, laser.y, angles, obs, out)
        if grid is not None:
            gx, gy, gyaw = grid.origin
            ray_grid(laser.x, laser.y, angles, grid.blocked, grid.resolution, float(gx),
                     float(gy), float(gyaw), self.range_max, out)

    def true_ranges(self, pose: Pose2D, disks: FloatArray, grid: Grid | None = None
                    ) -> FloatArray:
        """Distance to the first obstacle along each beam, inf if none within range_max
        (disks beyond it are reported; the caller's REP 117 step turns them into +inf)."""
        laser = pose.compose(self.mounting)
        angles = laser.yaw + self.beam_angles()
        out = np.full(self.beams, math.inf)
        self._cast(laser, angles, disk_array(disks), grid, out)
        return out

    def scan(self, pose: Pose2D, disks: FloatArray, grid: Grid | None = None,
             rng: np.random.Generator | None = None) -> FloatArray:
        """The REP 117 readings of one scan (`rng` draws the noise; None: no noise)."""
        return rep117(self.true_ranges(pose, disks, grid), self.range_min, self.range_max,
                      self.noise_std, rng)


def disk_array(disks: FloatArray) -> FloatArray:
    """`disks` as a contiguous (q, 3) array of [x, y, r]; a bad one is refused by index."""
    obs = np.ascontiguousarray(disks, dtype=np.float64)
    if obs.size == 0:
        obs = obs.reshape(0, 3)
    if obs.ndim != 2 or obs.shape[1] != 3:
        raise ScenarioError("obstacles", f"must be a (q, 3) array of [x, y, r], got shape "
                            f"{obs.shape}")
    if not (np.isfinite(obs).all() and (obs[:, 2] > 0.0).all()):
        k = int(np.flatnonzero(~(np.isfinite(obs).all(axis=1) & (obs[:, 2] > 0.0)))[0])
        raise ScenarioError(f"obstacles[{k}]", f"must be finite with radius > 0, got "
                            f"{obs[k].tolist()}")
    return obs


def rep117(distance: FloatArray, range_min: float, range_max: float, noise_std: float = 0.0,
           rng: np.random.Generator | None = None) -> FloatArray:
    """Readings from true distances: noise added to the returns, then -inf below range_min
    and +inf beyond range_max or for no return (REP 117)."""
    d = np.array(distance, dtype=np.float64)
    hit = np.isfinite(d)
    if noise_std > 0.0 and rng is not None:
        d[hit] += rng.normal(0.0, noise_std, int(hit.sum()))
    d[~hit | (d > range_max)] = math.inf
    d[d < range_min] = -math.inf
    return d
