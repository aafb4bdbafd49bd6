# SPDX-License-Identifier: Apache-2.0
"""The blocked cells of a map as obstacle disks: what the potentials (24) and the planner take.

Why disks. The barrier W_k = 1/2 (|x - o_k|^2 - (r_ok + r_a)^2) of (24), its gradient in
(28)/(29), the safe integrator's step test and the planner's tangent graph are all written for
disks, and every guarantee of them (dL/dt <= 0, the planner's completeness) carries over
unchanged if the map is a set of disks. Segments and polygons with the minimum distance
technique would need a new barrier, a new gradient (p* jumps where the nearest piece changes)
and a planner for polygons; disks cost only a cover that is small and tight.

The cover. Blocked cells are grouped into rectangles of whole cells, each covered by its
circumscribed disk (centre the rectangle's centre, radius half its diagonal, plus 1e-9 m),
so every blocked cell lies inside the union of the disks (each cell is in a rectangle).

The bound. A disk may reach beyond the blocked cells by at most `excess`: for a rectangle of
h x w cells (a = min(h, w)) whose ring of m cells around it is blocked as well, the disk's
centre is at least (a / 2 + m) cells from any cell that is not blocked, so a point of the
disk at distance <= rho from the centre is within rho - a / 2 - m cells of a blocked cell
(along the ray from the centre, the last blocked point is at least a / 2 + m out). A
rectangle is taken only when rho - (a / 2 + m) <= excess / resolution. Outside the grid
counts as not blocked. So every point of every disk lies within `excess` of a blocked cell,
and a robot kept `c` clear of the disks is at least `c` clear of the cells (and not more than
`c + excess` where it touches a disk's inflated boundary).

Merge rule (greedy). Cells are visited row by row from the bottom; each blocked cell not yet
covered starts the largest-area rectangle (growing right, then up, through blocked cells,
covered or not) that meets the bound, with the largest ring m the cells allow. Deep inside a
large blocked region (the unknown space around a room) the ring is wide, so one disk covers a
large block; along a wall of width a, disks are about sqrt((a + 2e)^2 - a^2) long.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lbcs_ros.core.jit import jit
from lbcs_ros.core.potentials import FloatArray
from lbcs_ros.maps.grid import OccupancyMap

EXCESS_CELLS = 1.0
"""Default bound of the over-approximation, in cells (0.05 m at 0.05 m per cell): the planner's
cost grows with the square of the disk count (depot: 3,504 disks at half a cell, 2,265 at one)."""
MIN_EXCESS_CELLS = (math.sqrt(2.0) - 1.0) / 2.0
"""The least bound there is: one lone cell's circumscribed disk reaches this far beyond it."""
_GROW = 1e-9  # m added to each radius: the rectangle's corners are inside, not on, the circle


@dataclass(frozen=True)
class MapObstacles:
    """The disks (q, 3) [x, y, r] in the map frame covering `cells` blocked cells, each
    point of them within `excess` metres of a blocked cell."""

    disks: FloatArray
    excess: float
    cells: int
    rectangles: np.ndarray  # (q, 4) int: row, column, height, width (cells) of each disk


def cover_disks(grid: OccupancyMap, unknown_is_occupied: bool = True,
                excess: float | None = None, blocked: np.ndarray | None = None
                ) -> MapObstacles:
    """Disks whose union holds every blocked cell of `grid`, none reaching more than `excess`
    (default `EXCESS_CELLS` cells) beyond them (the module says how)."""
    res = grid.resolution
    excess = EXCESS_CELLS * res if excess is None else float(excess)
    if not (math.isfinite(excess) and excess >= MIN_EXCESS_CELLS * res):
        raise ValueError(f"excess must be >= {MIN_EXCESS_CELLS:.4f} cells "
                         f"({MIN_EXCESS_CELLS * res:.4g} m), got {excess}")
    mask = grid.blocked(unknown_is_occupied) if blocked is None else blocked
    rects = _rectangles(np.ascontiguousarray(mask, dtype=np.uint8), excess / res)
    rows, cols, h, w = (rects[:, k].astype(float) for k in range(4))
    centres = grid.to_world(np.column_stack(((cols + w / 2.0) * res, (rows + h / 2.0) * res)))
    radius = 0.5 * np.hypot(h, w) * res + _GROW
    disks = np.column_stack((centres, radius)).reshape(-1, 3)
    return MapObstacles(disks, excess, int(mask.sum()), rects)


@jit
def _full(table: np.ndarray, r0: int, c0: int, h: int, w: int) -> bool:
    """Whether the h x w block at (r0, c0) is inside the grid and all blocked (summed table)."""
    rows, cols = table.shape[0] - 1, table.shape[1] - 1
    if r0 < 0 or c0 < 0 or r0 + h > rows or c0 + w > cols:
        return False
    total = (table[r0 + h, c0 + w] - table[r0, c0 + w] - table[r0 + h, c0] + table[r0, c0])
    return total == h * w


@jit
def _rectangles(mask: np.ndarray, excess: float) -> np.ndarray:
    """Greedy rectangles (row, col, height, width) meeting the bound `excess` (cells)."""
    rows, cols = mask.shape
    table = np.zeros((rows + 1, cols + 1), dtype=np.int64)
    for i in range(rows):
        acc = 0
        for j in range(cols):
            acc += mask[i, j]
            table[i + 1, j + 1] = table[i, j + 1] + acc
    up = np.zeros((rows + 1, cols), dtype=np.int64)  # blocked run from (i, j) upwards
    for i in range(rows - 1, -1, -1):
        for j in range(cols):
            up[i, j] = up[i + 1, j] + 1 if mask[i, j] else 0
    covered = np.zeros((rows, cols), dtype=np.uint8)
    out = np.empty((1024, 4), dtype=np.int64)
    count = 0
    for i in range(rows):
        for j in range(cols):
            if mask[i, j] == 0 or covered[i, j]:
                continue
            best_area, best_h, best_w = 1, 1, 1
            hmax = up[i, j]
            w = 0
            while j + w < cols and mask[i, j + w]:
                w += 1
                hmax = min(hmax, up[i, j + w - 1])
                for h in range(hmax, 0, -1):
                    if h * w <= best_area:
                        break
                    a = min(h, w)
                    rho = 0.5 * math.sqrt(h * h + w * w)
                    need = rho - 0.5 * a - excess
                    m = 0 if need <= 0.0 else math.ceil(need - 1e-12)
                    if m == 0 or _full(table, i - m, j - m, h + 2 * m, w + 2 * m):
                        best_area, best_h, best_w = h * w, h, w
                        break
            if count == out.shape[0]:
                grown = np.empty((2 * out.shape[0], 4), dtype=np.int64)
                grown[:count] = out[:count]
                out = grown
            out[count, 0], out[count, 1], out[count, 2], out[count, 3] = i, j, best_h, best_w
            count += 1
            for a in range(i, i + best_h):
                for b in range(j, j + best_w):
                    covered[a, b] = 1
    return out[:count].copy()
