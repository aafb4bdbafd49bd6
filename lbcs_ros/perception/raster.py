# SPDX-License-Identifier: Apache-2.0
"""The cells a ray crosses, in order (Amanatides and Woo's traversal), for the kernels of the
simulated lidar and of the obstacle layer.

Coordinates are in cells of a (rows, cols) grid: cell (j, i) is [i, i + 1) x [j, j + 1);
the ray is (u0, v0) + t (du, dv) with (du, dv) a unit vector, t in cells. Every cell the
ray passes through is visited, so a ray never slips between two cells meeting at a corner.
"""

from __future__ import annotations

import math

from lbcs_ros.core.jit import inline


@inline
def clip(u0: float, v0: float, du: float, dv: float, cols: int, rows: int, limit: float
         ) -> tuple[float, float]:
    """(enter, leave): the part t in [0, limit] of the ray inside [0, cols] x [0, rows];
    enter > leave when there is none."""
    enter, leave = 0.0, limit
    if du != 0.0:
        a, b = (0.0 - u0) / du, (cols - u0) / du
        enter, leave = max(enter, min(a, b)), min(leave, max(a, b))
    elif u0 < 0.0 or u0 >= cols:
        return 1.0, 0.0
    if dv != 0.0:
        a, b = (0.0 - v0) / dv, (rows - v0) / dv
        enter, leave = max(enter, min(a, b)), min(leave, max(a, b))
    elif v0 < 0.0 or v0 >= rows:
        return 1.0, 0.0
    return enter, leave


@inline
def first_cell(u0: float, v0: float, du: float, dv: float, enter: float, cols: int, rows: int
               ) -> tuple[int, int, float, float]:
    """The cell (i, j) the ray is in at t = enter, and the t of its next column and row
    boundaries (inf where the ray runs along them)."""
    ci = min(max(math.floor(u0 + enter * du), 0), cols - 1)
    cj = min(max(math.floor(v0 + enter * dv), 0), rows - 1)
    next_u = (ci + (1 if du > 0.0 else 0) - u0) / du if du != 0.0 else math.inf
    next_v = (cj + (1 if dv > 0.0 else 0) - v0) / dv if dv != 0.0 else math.inf
    return ci, cj, next_u, next_v


@inline
def step(ci: int, cj: int, next_u: float, next_v: float, du: float, dv: float
         ) -> tuple[float, int, int, float, float]:
    """Cross the nearer boundary: (its t, the new cell i, j, the next boundaries' t)."""
    if next_u < next_v:
        return next_u, ci + (1 if du > 0.0 else -1), cj, next_u + abs(1.0 / du), next_v
    return next_v, ci, cj + (1 if dv > 0.0 else -1), next_u, next_v + abs(1.0 / dv)
