# SPDX-License-Identifier: Apache-2.0
"""Which cells a robot's disk connects on the map's own cells, and how close a motion came.

The flood fill is the check the planner answers to: it works on the cells, not the disks.
Let c(i, j) be the distance from cell (i, j)'s centre to the nearest blocked cell's centre
(exact, scipy's Euclidean distance transform) and r the robot's radius. `Reach` labels the
8-connected components of the cells with c >= r - resolution / sqrt(2) (a free ring around
the map stands for the unbounded plane outside it, as for the planner). That set is a
superset of where the robot can be: a point p whose disk of radius r clears every blocked
cell lies in a cell whose centre is within resolution / sqrt(2) of p, and each blocked centre
is at least as far from p as its cell is, so c >= r - resolution / sqrt(2) there; a motion
through the plane passes from a cell to one of its 8 neighbours. So two cells in different
components are not connected by any collision-free motion, and a planner that is complete
and keeps the robot off the cells (the disks of `cover_disks` hold them) must call such a
pair unreachable. The converse is the measured part: how many of the pairs the flood fill
connects the planner reaches (the disks reach up to `excess` beyond the cells, and the set
above is generous by up to resolution / sqrt(2) + resolution / 2).

`cell_clearance` checks a run on the cells: the least distance from the robot's centre,
over each straight motion between two recorded states, to any blocked cell (as a square).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lbcs_ros.core.jit import jit
from lbcs_ros.core.potentials import FloatArray
from lbcs_ros.maps.grid import OccupancyMap


@dataclass(frozen=True)
class Reach:
    """The flood fill of a map for a disk of radius `radius` (see the module)."""

    grid: OccupancyMap
    radius: float
    clearance: FloatArray  # (H + 2p, W + 2p): centre-to-blocked-centre distance, m
    labels: np.ndarray     # (H + 2p, W + 2p): component of each cell, 0 = not in the set
    pad: int               # free cells added on each side

    @classmethod
    def of(cls, grid: OccupancyMap, radius: float, blocked: np.ndarray | None = None,
           unknown_is_occupied: bool = True) -> Reach:
        from scipy import ndimage  # here: a scenario without a map never pays for it

        mask = grid.blocked(unknown_is_occupied) if blocked is None else blocked
        res = grid.resolution
        pad = math.ceil(radius / res) + 2
        padded = np.pad(mask, pad, constant_values=False)
        if padded.any():
            clearance = ndimage.distance_transform_edt(~padded) * res
        else:
            clearance = np.full(padded.shape, np.inf)
        inside = (clearance >= radius - res / math.sqrt(2.0)) & ~padded
        labels, _ = ndimage.label(inside, structure=np.ones((3, 3), dtype=bool))
        return cls(grid, float(radius), clearance, labels, pad)

    def cells(self, points: FloatArray) -> tuple[np.ndarray, np.ndarray]:
        """Padded (row, column) of the cells holding map-frame points (clipped to the pad)."""
        g = self.grid.to_grid(np.asarray(points, dtype=float).reshape(-1, 2))
        res = self.grid.resolution
        rows = np.clip(np.floor(g[:, 1] / res).astype(np.int64) + self.pad, 0,
                       self.labels.shape[0] - 1)
        cols = np.clip(np.floor(g[:, 0] / res).astype(np.int64) + self.pad, 0,
                       self.labels.shape[1] - 1)
        return rows, cols

    def component(self, points: FloatArray) -> np.ndarray:
        """The component of each point's cell (0: not where the robot can be)."""
        rows, cols = self.cells(points)
        return self.labels[rows, cols]

    def connected(self, a: FloatArray, b: FloatArray) -> np.ndarray:
        """Whether the flood fill connects each a[k] with b[k]."""
        ca, cb = self.component(a), self.component(b)
        return (ca > 0) & (ca == cb)

    def free_centres(self, clearance: float) -> FloatArray:
        """(k, 2) map-frame centres of the map's cells whose centre is at least `clearance`
        from every blocked cell (square), for drawing starts and goals."""
        p = self.pad
        c = self.clearance[p:-p, p:-p]
        # A blocked square is at least its centre's distance less half a diagonal away.
        rows, cols = np.nonzero(c - self.grid.resolution / math.sqrt(2.0) >= clearance)
        return self.grid.cell_centres(rows, cols)


def cell_clearance(grid: OccupancyMap, path: FloatArray, radius: float,
                     blocked: np.ndarray | None = None, unknown_is_occupied: bool = True
                     ) -> tuple[float, int]:
    """The least distance from the segments path[k] -> path[k + 1] to a blocked cell, and k.

    Exact for distances up to `radius` (cells farther than that from a segment are not
    looked at; a larger distance is reported as `radius` or more). A negative answer never
    occurs: 0 means the centre touched or entered a cell.
    """
    mask = grid.blocked(unknown_is_occupied) if blocked is None else blocked
    g = grid.to_grid(np.asarray(path, dtype=float).reshape(-1, 2)) / grid.resolution
    if len(g) == 1:
        g = np.vstack((g, g))
    best, k = _segments_clearance(np.ascontiguousarray(mask, dtype=np.uint8), g,
                                  float(radius) / grid.resolution)
    return best * grid.resolution, int(k)


@jit
def _point_box(px: float, py: float, bx: float, by: float) -> float:
    """Distance from a point to the unit cell with lower-left corner (bx, by)."""
    dx = max(bx - px, 0.0, px - bx - 1.0)
    dy = max(by - py, 0.0, py - by - 1.0)
    return math.sqrt(dx * dx + dy * dy)


@jit
def _point_segment(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    ux, uy = bx - ax, by - ay
    length2 = ux * ux + uy * uy
    t = 0.0 if length2 == 0.0 else min(1.0, max(0.0, ((px - ax) * ux + (py - ay) * uy)
                                                 / length2))
    dx, dy = px - ax - t * ux, py - ay - t * uy
    return math.sqrt(dx * dx + dy * dy)


@jit
def _slab(d: float, a: float, lo: float, t0: float, t1: float) -> tuple[float, float]:
    """The part [t0, t1] of a + t d (t in [0, 1]) inside [lo, lo + 1]; t0 > t1: none."""
    if d == 0.0:
        return (t0, t1) if lo <= a <= lo + 1.0 else (1.0, 0.0)
    u, v = (lo - a) / d, (lo + 1.0 - a) / d
    if u > v:
        u, v = v, u
    return max(t0, u), min(t1, v)


@jit
def _crosses(ax: float, ay: float, bx: float, by: float, x0: float, y0: float) -> bool:
    """Whether the segment meets the unit cell at (x0, y0) (slab clipping)."""
    t0, t1 = _slab(bx - ax, ax, x0, 0.0, 1.0)
    if t0 > t1:
        return False
    t0, t1 = _slab(by - ay, ay, y0, t0, t1)
    return t0 <= t1


@jit
def _segments_clearance(mask: np.ndarray, g: np.ndarray, reach: float) -> tuple[float, int]:
    rows, cols = mask.shape
    best, worst = math.inf, 0
    for k in range(len(g) - 1):
        ax, ay, bx, by = g[k, 0], g[k, 1], g[k + 1, 0], g[k + 1, 1]
        c0 = max(math.floor(min(ax, bx) - reach) - 1, 0)
        c1 = min(math.floor(max(ax, bx) + reach) + 1, cols - 1)
        r0 = max(math.floor(min(ay, by) - reach) - 1, 0)
        r1 = min(math.floor(max(ay, by) + reach) + 1, rows - 1)
        for i in range(r0, r1 + 1):
            for j in range(c0, c1 + 1):
                if not mask[i, j]:
                    continue
                if _crosses(ax, ay, bx, by, float(j), float(i)):
                    d = 0.0
                else:  # disjoint convex sets: the distance is from a vertex of one
                    d = min(_point_box(ax, ay, j, i), _point_box(bx, by, j, i),
                            _point_segment(j, i, ax, ay, bx, by),
                            _point_segment(j + 1.0, i, ax, ay, bx, by),
                            _point_segment(j, i + 1.0, ax, ay, bx, by),
                            _point_segment(j + 1.0, i + 1.0, ax, ay, bx, by))
                if d < best:
                    best, worst = d, k
    return best, worst


def draw_pairs(reach: Reach, count: int, clearance: float, rng: np.random.Generator,
               min_distance: float = 1.0) -> tuple[FloatArray, FloatArray]:
    """`count` random (start, goal) pairs of cell centres at least `clearance` from every
    blocked cell and `min_distance` apart, uniformly over those cells (the flood fill does
    not choose: connected and separated pairs alike)."""
    centres = reach.free_centres(clearance)
    if len(centres) < 2:
        raise ValueError(f"no two cells of the map are {clearance:g} m clear of blocked cells")
    starts, goals = [], []
    for _ in range(1000 * count):
        if len(starts) == count:
            break
        a, b = centres[rng.integers(len(centres), size=2)]
        if math.dist(a, b) >= min_distance:
            starts.append(a)
            goals.append(b)
    if len(starts) < count:
        raise ValueError(f"found only {len(starts)} of {count} pairs {min_distance:g} m apart")
    return np.array(starts), np.array(goals)
