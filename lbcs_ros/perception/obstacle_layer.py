# SPDX-License-Identifier: Apache-2.0
"""The obstacle layer: cells a scan hits are marked, cells its beams pass through cleared,
and the marked cells turned into obstacle disks (22) for the potentials and the planner.

Rules, in the spirit of Nav2's costmap obstacle layer (docs/scans.md):
- one update per scan: first every usable beam clears the cells it passes through (a return
  up to, not including, the cell it hit; a +inf reading out to `clear_range`, default the
  scan's range_max), then every return within `mark_range` marks the cell it is in. So a
  cell seen by one beam and crossed by another in the same scan stays marked; a later scan
  whose beams cross it clears it.
- -inf, NaN and out-of-range readings neither mark nor clear (REP 117, `scan.classify`).
- cells outside the layer's grid are not kept (the ray is clipped to the grid).
- a return marks the cell just beyond its point along the beam (by INTO = 1e-6 m): the
  point is on the surface of what it hit, so on a cell's edge it is the blocked cell's.
- the grid is axis-aligned: one of its own, or aligned with the map's (same resolution and
  origin: then `known`, the map's occupied cells and those within `known_margin` cells
  of them, are left out of what is new).

The marked cells become disks through a `Cover`: cells in, disks out. `cell_disks` covers
each cell by the disk through its corners (centre the cell's centre, radius res / sqrt 2):
every point of a marked cell lies in the obstacle set, and no point of the set is farther
than (sqrt 2 - 1) / 2 res (about 0.21 res) from a marked cell.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.core.jit import inline, jit
from lbcs_ros.core.potentials import FloatArray
from lbcs_ros.perception.raster import clip, first_cell, step
from lbcs_ros.perception.scan import HIT, NO_RETURN, ScanPoints

# How far the cover's disks reach beyond the cells, in cells (cell_disks).
CELL_DISK_EXCESS = (math.sqrt(2.0) - 1.0) / 2.0

# A return lies on the surface of what it hit: this far (m) on along the beam is inside it.
INTO = 1e-6

Cover = Callable[[np.ndarray, float, tuple[float, float]], FloatArray]


@inline
def _set(cells: np.ndarray, j: int, i: int, value: bool, changed: np.ndarray, n: int) -> int:
    """cells[j, i] = value; a change is recorded (flat index) in changed[n]."""
    if cells[j, i] != value:
        cells[j, i] = value
        changed[n] = j * cells.shape[1] + i
        return n + 1
    return n


@jit
def _trace(cells: np.ndarray, u0: float, v0: float, u1: float, v1: float, value: bool,
           include_end: bool, changed: np.ndarray, n: int) -> int:
    """Set every cell the segment (u0, v0) -> (u1, v1) (cell units) passes through to
    `value`, the cell of its end only if `include_end`; clipped to the grid. Returns the
    number of changes recorded in `changed`."""
    rows, cols = cells.shape[0], cells.shape[1]
    du, dv = u1 - u0, v1 - v0
    length = math.sqrt(du * du + dv * dv)
    end_i, end_j = math.floor(u1), math.floor(v1)
    if length == 0.0:
        if include_end and 0 <= end_i < cols and 0 <= end_j < rows:
            n = _set(cells, end_j, end_i, value, changed, n)
        return n
    du, dv = du / length, dv / length
    enter, leave = clip(u0, v0, du, dv, cols, rows, length)
    if enter > leave:
        return n
    ci, cj, next_u, next_v = first_cell(u0, v0, du, dv, enter, cols, rows)
    t = enter
    while t <= leave:
        if ci == end_i and cj == end_j:
            if include_end:
                n = _set(cells, cj, ci, value, changed, n)
            return n
        n = _set(cells, cj, ci, value, changed, n)
        t, ci, cj, next_u, next_v = step(ci, cj, next_u, next_v, du, dv)
        if ci < 0 or ci >= cols or cj < 0 or cj >= rows:
            return n
    return n


@inline
def _end_cell_point(origins: FloatArray, ends: FloatArray, ranges: FloatArray,
                    kind: np.ndarray, i: int, resolution: float, gx: float, gy: float
                    ) -> tuple[float, float]:
    """Beam i's end in cell units; a return moved INTO m on along the beam, into what it
    hit (a return on a cell's edge is in the blocked cell, not the free one before it)."""
    ex, ey = ends[i, 0], ends[i, 1]
    r = ranges[i]
    if kind[i] == HIT and r > 0.0:
        ex += INTO * (ex - origins[i, 0]) / r
        ey += INTO * (ey - origins[i, 1]) / r
    return (ex - gx) / resolution, (ey - gy) / resolution


@jit
def _update(cells: np.ndarray, origins: FloatArray, ends: FloatArray, ranges: FloatArray,
            kind: np.ndarray, resolution: float, gx: float, gy: float, mark_range: float,
            clear_range: float, changed: np.ndarray, unmarked: np.ndarray) -> int:
    """Clear along every HIT and NO_RETURN beam, then mark the HITs within mark_range but
    those `unmarked` (an empty array: none); the flat index of every cell that changed, in
    order, into `changed`; returns how many."""
    n = 0
    for i in range(kind.shape[0]):
        if kind[i] != HIT and kind[i] != NO_RETURN:
            continue
        u0, v0 = (origins[i, 0] - gx) / resolution, (origins[i, 1] - gy) / resolution
        u1, v1 = _end_cell_point(origins, ends, ranges, kind, i, resolution, gx, gy)
        r = ranges[i]
        if r > clear_range:  # cleared out to clear_range only
            f = clear_range / r
            u1, v1 = u0 + f * (u1 - u0), v0 + f * (v1 - v0)
            n = _trace(cells, u0, v0, u1, v1, False, True, changed, n)
        else:
            n = _trace(cells, u0, v0, u1, v1, False, kind[i] != HIT, changed, n)
    rows, cols = cells.shape[0], cells.shape[1]
    held = unmarked.shape[0] > 0
    for i in range(kind.shape[0]):
        if kind[i] != HIT or ranges[i] > mark_range or (held and unmarked[i]):
            continue
        u1, v1 = _end_cell_point(origins, ends, ranges, kind, i, resolution, gx, gy)
        ci, cj = math.floor(u1), math.floor(v1)
        if 0 <= ci < cols and 0 <= cj < rows:
            n = _set(cells, cj, ci, True, changed, n)
    return n


_NONE_HELD = np.zeros(0, dtype=np.bool_)


def cell_disks(cells: np.ndarray, resolution: float, origin: tuple[float, float]
               ) -> FloatArray:
    """One disk per cell [row, col]: its centre, radius resolution / sqrt 2 (the cover with
    excess CELL_DISK_EXCESS * resolution); (k, 3) rows [x, y, r]."""
    c = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    x = origin[0] + (c[:, 1] + 0.5) * resolution
    y = origin[1] + (c[:, 0] + 0.5) * resolution
    return np.column_stack((x, y, np.full(len(c), resolution / math.sqrt(2.0))))


@dataclass(frozen=True)
class LayerUpdate:
    """What one scan changed: `added` cells [row, col] newly marked (not on the map),
    `removed` cells cleared that were marked before."""

    added: np.ndarray
    removed: np.ndarray


def dilated(cells: np.ndarray, k: int) -> np.ndarray:
    """`cells` grown by k cells in the 8-neighbourhood (a (2k + 1)-square)."""
    out = np.asarray(cells, dtype=bool).copy()
    for axis in (0, 1):
        grown = out.copy()
        n = out.shape[axis]
        for d in range(1, min(k, n - 1) + 1):
            ahead = [slice(None)] * 2
            behind = [slice(None)] * 2
            ahead[axis], behind[axis] = slice(d, None), slice(None, -d)
            grown[tuple(ahead)] |= out[tuple(behind)]
            grown[tuple(behind)] |= out[tuple(ahead)]
        out = grown
    return out


class ObstacleLayer:
    """Marked cells of an axis-aligned grid (rows, cols), row 0 at the bottom, `origin` the
    lower-left corner of cell (0, 0).

    `known`: the map's occupied cells (same grid). A marked cell within `known_margin`
    cells of one (8-neighbourhood) is the map's obstacle seen, not a new one: a return from
    a wall lands in the wall's cell or, by the range's noise, just in front of it. Every
    point of a cell left out so lies within sqrt 2 * known_margin * resolution of a known
    cell: a plan with at least that margin around the map's obstacles stays clear of it.
    `know` adds cells known later (a map that came on a topic) to those it was made with.
    """

    def __init__(self, shape: tuple[int, int], resolution: float,
                 origin: tuple[float, float] = (0.0, 0.0), known: np.ndarray | None = None,
                 cover: Cover = cell_disks, known_margin: int = 1) -> None:
        rows, cols = (int(n) for n in shape)
        if rows < 1 or cols < 1:
            raise ScenarioError("obstacle_layer.shape", f"must be >= 1 x 1, got {shape}")
        if not (math.isfinite(resolution) and resolution > 0.0):
            raise ScenarioError("obstacle_layer.resolution", f"must be > 0, got {resolution!r}")
        self.resolution = float(resolution)
        self.origin = (float(origin[0]), float(origin[1]))
        self.marked = np.zeros((rows, cols), dtype=np.bool_)
        self.known = np.zeros_like(self.marked) if known is None else np.asarray(known, bool)
        if self.known.shape != self.marked.shape:
            raise ScenarioError("obstacle_layer.known", f"must have the layer's shape "
                                f"{self.marked.shape}, got {self.known.shape}")
        if isinstance(known_margin, bool) or not isinstance(known_margin, int) \
                or known_margin < 0:
            raise ScenarioError("obstacle_layer.known_margin", f"must be an integer >= 0 "
                                f"(cells), got {known_margin!r}")
        self.known_margin = known_margin
        self.made_known = self.known  # known when made; `know` adds to these
        self.near_known = dilated(self.known, known_margin)
        self.cover = cover

    def know(self, cells: np.ndarray) -> None:
        """(rows, cols) bool: cells known beyond those the layer was made with (a map's
        covering disks); they replace those of the call before (a new or moved map)."""
        cells = np.asarray(cells, dtype=bool)
        if cells.shape != self.marked.shape:
            raise ScenarioError("obstacle_layer.known", f"must have the layer's shape "
                                f"{self.marked.shape}, got {cells.shape}")
        self.known = self.made_known | cells
        self.near_known = dilated(self.known, self.known_margin)

    @classmethod
    def around(cls, centre: tuple[float, float], half_width: float, resolution: float
               ) -> ObstacleLayer:
        """A grid of its own: the square of side 2 half_width centred on `centre`."""
        n = max(1, math.ceil(2.0 * half_width / resolution))
        return cls((n, n), resolution, (centre[0] - 0.5 * n * resolution,
                                        centre[1] - 0.5 * n * resolution))

    def update(self, points: ScanPoints, mark_range: float = math.inf,
               clear_range: float = math.inf, unmarked: np.ndarray | None = None
               ) -> LayerUpdate:
        """One scan: clear, then mark (the module's rules); `unmarked` (bool per beam): HITs
        that clear their beam but mark nothing (a moving obstacle's, `runtime.sensing`)."""
        held = _NONE_HELD if unmarked is None else np.ascontiguousarray(unmarked, dtype=bool)
        # each change flips a cell: at most every marked cell cleared, every return marked
        changed = np.empty(np.count_nonzero(self.marked) + len(points.kind), dtype=np.int64)
        n = _update(self.marked, np.ascontiguousarray(points.origins),
                    np.ascontiguousarray(points.ends), np.ascontiguousarray(points.ranges),
                    np.ascontiguousarray(points.kind), self.resolution, self.origin[0],
                    self.origin[1], float(mark_range), float(clear_range), changed, held)
        cell, flips = np.unique(changed[:n], return_counts=True)
        now = self.marked.ravel()[cell]
        before = now ^ (flips % 2 == 1)
        cols = self.marked.shape[1]
        rc = np.column_stack((cell // cols, cell % cols))
        added = rc[now & ~before & ~self.near_known.ravel()[cell]]
        return LayerUpdate(added, rc[before & ~now])

    def cells(self) -> np.ndarray:
        """The marked cells not on the map (nor within known_margin of it), [row, col]."""
        return np.argwhere(self.marked & ~self.near_known)

    def disks(self, cells: np.ndarray | None = None) -> FloatArray:
        """The cover of `cells` (default: all of `cells()`), (k, 3) [x, y, r]."""
        return self.cover(self.cells() if cells is None else cells, self.resolution,
                          self.origin)
