# SPDX-License-Identifier: Apache-2.0
"""Which pieces of a planned path new obstacle disks block, exactly (segments and arcs).

A piece is blocked when a disk [x, y, r] comes closer to it than r + radius + margin, the
clearance `paths.plan_path` planned it with (less the planner's own graze of 1e-10 m, so a
path is never blocked by the disks it was planned among). Distances are exact: point to
segment, and point to arc (to the circle where the point's angle lies within the arc's
sweep, to the nearer end otherwise).
"""

from __future__ import annotations

import numpy as np

from lbcs_ros.core.potentials import FloatArray
from lbcs_ros.planning.paths import GRAZE, PlannedPath, nonnegative, validated_inputs

TWO_PI = 2.0 * np.pi


def piece_distances(path: PlannedPath, points: FloatArray) -> FloatArray:
    """(m - 1, k): distance from each of the k points to each piece of the path."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    a, b = path.vertices[:-1], path.vertices[1:]
    ab = b - a
    length2 = np.einsum("ij,ij->i", ab, ab)
    rel = p[None, :, :] - a[:, None, :]
    t = np.divide(np.einsum("ijk,ik->ij", rel, ab), length2[:, None],
                  out=np.zeros((len(a), len(p))), where=length2[:, None] > 0.0)
    closest = a[:, None, :] + np.clip(t, 0.0, 1.0)[:, :, None] * ab[:, None, :]
    out = np.hypot(*(p[None, :, :] - closest).transpose(2, 0, 1))
    for arc in path.arcs:
        c = np.asarray(arc.centre)
        dx, dy = p[:, 0] - c[0], p[:, 1] - c[1]
        turn = np.mod(arc.direction * (np.arctan2(dy, dx) - arc.start_angle), TWO_PI)
        to_circle = np.abs(np.hypot(dx, dy) - arc.radius)
        ends = np.minimum(np.hypot(*(p - path.vertices[arc.index]).T),
                          np.hypot(*(p - path.vertices[arc.index + 1]).T))
        out[arc.index] = np.where(turn <= arc.sweep, to_circle, ends)
    return out


def blocked_pieces(path: PlannedPath, disks: FloatArray, radius: float,
                   margin: float = 0.0) -> np.ndarray:
    """Indices of the pieces (vertices[i] -> vertices[i + 1]) that some disk blocks."""
    radius, margin = nonnegative(radius, "radius"), nonnegative(margin, "margin")
    obs = np.asarray(disks, dtype=float)
    if not (obs.ndim == 2 and obs.shape[1] == 3 and np.isfinite(obs).all()
            and (obs[:, 2] > 0.0).all()):
        # the planner's checks, for their one-line message (row by row: only when bad)
        obs = validated_inputs(path.vertices[0], path.vertices[-1], disks, radius, margin)[2]
    if obs.size == 0 or len(path.vertices) < 2:
        return np.zeros(0, dtype=np.int64)
    d = piece_distances(path, obs[:, :2])
    return np.flatnonzero((d < obs[None, :, 2] + radius + margin - GRAZE).any(axis=1))
