"""Shortest collision-free paths for a disk among disks: the tangent (visibility) graph.

The paper leaves the landmarks to the user: its local minima "were avoided through the
selection of specific initial conditions" by hand (Limitations, Section 10), and its future
work is "a hybrid methodology combining LbCS with a heuristic method, flushing off the
drawbacks of LbCS" (Section 11). This module is the planning half of that hybrid: it finds
the path that the landmarks are then placed along.

The robot is a disk of radius `radius` kept `margin` further from every obstacle disk, so
the robot's centre must stay outside every inflated disk of radius R_k = r_k + radius +
margin (`clearance_radii`). The free space F = {p : |p - c_k| >= R_k for all k} is closed
and unbounded: scenarios have no walls (`lbcs_ros.core.scenario` draws obstacles in an
`area`, but nothing bounds the robot to it), so nothing else constrains the path.

Method. A shortest path in F between two points is made of straight segments tangent to the
inflated circles (or ending at the start or the target) and arcs of those circles; it only
bends at tangent points, never at a corner where two circles cross (the free wedge there is
narrower than pi, so bending in it can be cut short). The graph therefore has as nodes the
start, the target and the tangent points of
- the direct segment start-target,
- the two tangents from the start (and from the target) to each circle,
- the four bitangents of each pair of circles (two outer; two inner when disjoint),
keeping a tangent point only where no other inflated disk covers it and a segment only
where it enters no inflated disk; and as edges those segments plus the ARCS of each circle
between consecutive tangent points, where the arc between them is not covered by another
inflated disk (overlapping disks split a circle into free arcs). A* with the straight-line
heuristic (consistent, since an arc is longer than its chord) finds the shortest path.

Guarantee: complete and optimal for disks in the plane. Every path in the graph lies in F,
and the shortest path of F is one of them, so the planner returns it (length exact up to
rounding); if the graph has no path from start to target, none exists in F, and the
`Unreachable` names the ring of overlapping disks that encloses the start or the target
(a connected union of disks that separates them exists then, by Janiszewski's theorem).

Where the start or the target lies within `margin` of an obstacle (a robot that stalled
against it), that obstacle's margin is reduced to what the point has, so it can plan away
from there; within `radius` (the robot's disk overlaps the obstacle) there is no plan.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.core.potentials import FloatArray

TWO_PI = 2.0 * math.pi
# A segment may graze an inflated disk by this much (rounding of the tangent points).
_GRAZE = 1e-10
# Segment-disk tests are done in blocks of about this many pairs (memory bound).
_BLOCK = 1 << 20


@dataclass(frozen=True)
class Arc:
    """The piece vertices[index] -> vertices[index + 1] of a path, along a circle.

    The arc starts at angle `start_angle` around `centre` and turns by `sweep` >= 0 radians,
    counter-clockwise for `direction` = +1 and clockwise for -1, on the inflated circle of
    obstacles[`obstacle`].
    """

    index: int
    obstacle: int
    centre: tuple[float, float]
    radius: float
    direction: int
    start_angle: float
    sweep: float

    @property
    def length(self) -> float:
        return self.radius * self.sweep

    def points(self, fractions: FloatArray) -> FloatArray:
        """Points at these fractions (0 = start, 1 = end) of the arc, shape (k, 2)."""
        angle = self.start_angle + self.direction * self.sweep * fractions
        return np.column_stack((self.centre[0] + self.radius * np.cos(angle),
                                self.centre[1] + self.radius * np.sin(angle)))


@dataclass(frozen=True)
class PlannedPath:
    """A shortest collision-free path: vertices, the arcs among its pieces, its length.

    Piece i goes from vertices[i] to vertices[i + 1]: along `arcs` where one has index i,
    straight otherwise. Segments and arcs meet tangentially.
    """

    vertices: FloatArray  # (m, 2): start, tangent points..., target
    arcs: tuple[Arc, ...]
    length: float

    def piece_lengths(self) -> FloatArray:
        """Length of each of the m - 1 pieces."""
        lengths = np.hypot(*np.diff(self.vertices, axis=0).T)
        for arc in self.arcs:
            lengths[arc.index] = arc.length
        return lengths

    def sample(self, spacing: float) -> FloatArray:
        """(k, 2) points every `spacing` of arc length, without the start, the target last."""
        spacing = _positive(spacing, "spacing")
        if len(self.vertices) < 2 or self.length <= 0.0:
            return self.vertices[-1:].copy()
        count = max(1, math.ceil(self.length / spacing - 1e-9))
        distance = np.minimum(spacing * np.arange(1, count + 1), self.length)
        distance[-1] = self.length
        lengths = self.piece_lengths()
        ends = np.cumsum(lengths)
        piece = np.minimum(np.searchsorted(ends, distance, side="left"), len(lengths) - 1)
        begin = ends[piece] - lengths[piece]
        fraction = np.divide(distance - begin, lengths[piece], out=np.ones_like(distance),
                             where=lengths[piece] > 0.0)
        a, b = self.vertices[piece], self.vertices[piece + 1]
        out = a + np.clip(fraction, 0.0, 1.0)[:, None] * (b - a)
        for arc in self.arcs:
            on = piece == arc.index
            if on.any():
                out[on] = arc.points(np.clip(fraction[on], 0.0, 1.0))
        out[-1] = self.vertices[-1]
        return out

    def polyline(self, max_chord: float = 0.1) -> FloatArray:
        """(m', 2) start..target, arcs cut into chords of arc length <= max_chord."""
        max_chord = _positive(max_chord, "max_chord")
        arcs = {arc.index: arc for arc in self.arcs}
        parts = [self.vertices[:1]]
        for i in range(len(self.vertices) - 1):
            arc = arcs.get(i)
            if arc is None:
                parts.append(self.vertices[i + 1:i + 2])
                continue
            n = max(1, math.ceil(arc.length / max_chord))
            points = arc.points(np.arange(1, n + 1) / n)
            points[-1] = self.vertices[i + 1]
            parts.append(points)
        return np.concatenate(parts)


@dataclass(frozen=True)
class Unreachable:
    """No collision-free path exists; `reason` says why in one line."""

    reason: str


def clearance_radii(start: Sequence[float], target: Sequence[float], obstacles: FloatArray,
                    radius: float, margin: float = 0.0) -> FloatArray:
    """The inflated radius R_k = r_k + radius + effective margin that `plan_path` uses.

    The margin of obstacle k is reduced to the clearance the start or the target has from
    it, where that is less (never below 0).
    """
    s, t, obs, radius, margin = _validated(start, target, obstacles, radius, margin)
    return _inflated(s, t, obs, radius, margin)


def plan_path(start: Sequence[float], target: Sequence[float], obstacles: FloatArray,
              radius: float, margin: float = 0.0) -> PlannedPath | Unreachable:
    """The shortest path from start to target keeping the disk clear, or why there is none.

    `obstacles` is (q, 3) rows [x, y, r]. Raises ScenarioError on malformed input.
    """
    s, t, obs, radius, margin = _validated(start, target, obstacles, radius, margin)
    for name, point in (("start", s), ("target", t)):
        clear = np.hypot(*(obs[:, :2] - point).T) - obs[:, 2] - radius
        if clear.size and clear.min() < 0.0:
            k = int(np.argmin(clear))
            return Unreachable(f"the {name} is within obstacles[{k}] "
                               f"(clearance {clear[k]:.3g} for a disk of radius {radius:g})")
    inflated = _inflated(s, t, obs, radius, margin)
    circles = _active_circles(obs[:, :2], inflated)
    found = _search(s, t, obs[circles, :2], inflated[circles])
    if found is None:
        return Unreachable(_enclosure(s, t, obs[:, :2], inflated, circles, radius, margin))
    return _path(s, t, found, obs[circles, :2], inflated[circles], circles)


# --- input ------------------------------------------------------------------------------


def _validated(start: Sequence[float], target: Sequence[float], obstacles: FloatArray,
               radius: float, margin: float
               ) -> tuple[FloatArray, FloatArray, FloatArray, float, float]:
    s, t = _point(start, "start"), _point(target, "target")
    try:
        obs = np.asarray(obstacles, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ScenarioError("obstacles", f"must be a (q, 3) array of [x, y, r]: {exc}") from None
    if obs.size == 0:
        obs = obs.reshape(0, 3)
    if obs.ndim != 2 or obs.shape[1] != 3:
        raise ScenarioError("obstacles", f"must be a (q, 3) array of [x, y, r], got shape "
                            f"{obs.shape}")
    for k, row in enumerate(obs):
        if not np.isfinite(row).all():
            raise ScenarioError(f"obstacles[{k}]", f"must be finite, got {row.tolist()}")
        if row[2] <= 0.0:
            raise ScenarioError(f"obstacles[{k}]", f"radius must be > 0, got {row[2]:g}")
    return s, t, obs, _nonnegative(radius, "radius"), _nonnegative(margin, "margin")


def _point(value: Sequence[float], field: str) -> FloatArray:
    try:
        p = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError(field, f"must be [x, y], got {value!r}") from None
    if p.shape != (2,):
        raise ScenarioError(field, f"must be [x, y], got shape {p.shape}")
    if not np.isfinite(p).all():
        raise ScenarioError(field, f"must be finite, got {p.tolist()}")
    return p


def _number(value: float, field: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.number):
        raise ScenarioError(field, f"must be a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise ScenarioError(field, f"must be finite, got {x}")
    return x


def _nonnegative(value: float, field: str) -> float:
    x = _number(value, field)
    if x < 0.0:
        raise ScenarioError(field, f"must be >= 0, got {x:g}")
    return x


def _positive(value: float, field: str) -> float:
    x = _number(value, field)
    if x <= 0.0:
        raise ScenarioError(field, f"must be > 0, got {x:g}")
    return x


def _inflated(s: FloatArray, t: FloatArray, obs: FloatArray, radius: float,
              margin: float) -> FloatArray:
    centres = obs[:, :2]
    reach = obs[:, 2] + radius
    # The start or the target inside the margin band: R_k is its distance (its margin).
    limit = np.minimum(np.hypot(*(centres - s).T), np.hypot(*(centres - t).T))
    return np.maximum(reach, np.minimum(reach + margin, limit))


# --- the tangent graph ------------------------------------------------------------------


def _active_circles(centres: FloatArray, R: FloatArray) -> FloatArray:
    """Indices of the inflated disks not contained in another one (the same free space)."""
    d = np.hypot(*(centres[:, None, :] - centres[None, :, :]).transpose(2, 0, 1))
    q = len(R)
    index = np.arange(q)
    inside = (d + R[:, None] <= R[None, :]) & ((R[None, :] > R[:, None])
                                               | (index[None, :] < index[:, None]))
    inside[index, index] = False
    return np.flatnonzero(~inside.any(axis=1))


@dataclass(frozen=True)
class _Graph:
    points: FloatArray     # (N, 2) nodes: 0 start, 1 target, then tangent points
    circle: np.ndarray     # (N,) circle of each node (-1: start, target)
    angle: FloatArray      # (N,) angle of each node on its circle, in [0, 2 pi)
    edges: np.ndarray      # (E, 2) node pairs, both directions listed
    weight: FloatArray     # (E,)
    arc: np.ndarray        # (E,) circle of an arc edge, -1 for a segment
    ccw: np.ndarray        # (E,) an arc edge turns counter-clockwise from edges[:, 0]


def _covered_intervals(centres: FloatArray, R: FloatArray) -> list[FloatArray]:
    """Per circle, the merged angular intervals (lo, hi) covered by other disks.

    Angles are measured from a reference that starts a covered interval (so none wraps);
    the reference is stored as the first row's lo, intervals are relative to it.
    """
    q = len(R)
    diff = centres[None, :, :] - centres[:, None, :]
    d = np.hypot(diff[..., 0], diff[..., 1])
    cross = (d < R[:, None] + R[None, :]) & (d > np.abs(R[:, None] - R[None, :]))
    np.fill_diagonal(cross, False)
    out: list[FloatArray] = []
    for k in range(q):
        js = np.flatnonzero(cross[k])
        if js.size == 0:
            out.append(np.zeros((0, 2)))
            continue
        dk = d[k, js]
        half = np.arccos(np.clip((dk**2 + R[k] ** 2 - R[js] ** 2) / (2.0 * dk * R[k]), -1, 1))
        mid = np.arctan2(diff[k, js, 1], diff[k, js, 0])
        lo = np.mod(mid - half, TWO_PI)
        ref = lo[0]
        lo = np.mod(lo - ref, TWO_PI)
        lo[0] = 0.0
        hi = lo + 2.0 * half
        wrap = hi > TWO_PI
        lo = np.concatenate((lo, np.zeros(int(wrap.sum()))))
        hi = np.concatenate((np.minimum(hi, TWO_PI), hi[wrap] - TWO_PI))
        order = np.argsort(lo, kind="stable")
        lo, hi = lo[order], np.maximum.accumulate(hi[order])
        start = np.concatenate(([True], lo[1:] > hi[:-1]))
        groups = np.cumsum(start) - 1
        merged_hi = np.zeros(int(groups[-1]) + 1)
        np.maximum.at(merged_hi, groups, hi)
        merged = np.column_stack((lo[start], merged_hi))
        out.append(np.vstack(([ref, ref], merged)))
    return out


def _free_gap(angles: FloatArray, intervals: FloatArray) -> np.ndarray:
    """Which free gap of its circle each angle lies in, -1 where covered."""
    if len(intervals) == 0:
        return np.zeros(len(angles), dtype=int)
    ref, merged = intervals[0, 0], intervals[1:]
    rel = np.mod(angles - ref, TWO_PI)
    gap = np.searchsorted(merged[:, 0], rel, side="right") - 1
    covered = (gap >= 0) & (rel < merged[np.maximum(gap, 0), 1]) & (rel > merged[
        np.maximum(gap, 0), 0])
    # An angle exactly at an interval's start is on the edge: free.
    return np.where(covered, -1, gap)


def _tangents_from_point(p: FloatArray, centres: FloatArray, R: FloatArray
                         ) -> tuple[FloatArray, FloatArray]:
    """Angles (q, 2) of the two tangent points from p on each circle, and the circles."""
    v = p - centres
    d = np.hypot(v[:, 0], v[:, 1])
    phi = np.arctan2(v[:, 1], v[:, 0])
    alpha = np.arccos(np.clip(R / np.maximum(d, 1e-300), -1.0, 1.0))
    return np.column_stack((phi + alpha, phi - alpha)), np.arange(len(R))


def _bitangents(centres: FloatArray, R: FloatArray
                ) -> tuple[np.ndarray, np.ndarray, FloatArray, FloatArray]:
    """Every bitangent of every pair: circles i, j and the angles of its two tangent points."""
    q = len(R)
    i, j = np.triu_indices(q, 1)
    v = centres[j] - centres[i]
    d = np.hypot(v[:, 0], v[:, 1])
    phi = np.arctan2(v[:, 1], v[:, 0])
    pairs_i, pairs_j, ai, aj = [], [], [], []
    outer = d > np.abs(R[i] - R[j])
    beta = np.arccos(np.clip((R[i] - R[j])[outer] / d[outer], -1.0, 1.0))
    for sign in (1.0, -1.0):
        theta = phi[outer] + sign * beta
        pairs_i.append(i[outer])
        pairs_j.append(j[outer])
        ai.append(theta)
        aj.append(theta)
    inner = d > R[i] + R[j]
    beta = np.arccos(np.clip((R[i] + R[j])[inner] / d[inner], -1.0, 1.0))
    for sign in (1.0, -1.0):
        theta = phi[inner] + sign * beta
        pairs_i.append(i[inner])
        pairs_j.append(j[inner])
        ai.append(theta)
        aj.append(theta + math.pi)
    return (np.concatenate(pairs_i), np.concatenate(pairs_j), np.concatenate(ai),
            np.concatenate(aj))


def _segments_free(a: FloatArray, b: FloatArray, own_a: np.ndarray, own_b: np.ndarray,
                   centres: FloatArray, R: FloatArray) -> np.ndarray:
    """Whether each segment a[m] -> b[m] enters no inflated disk but its own circles'."""
    n, q = len(a), len(R)
    free = np.ones(n, dtype=bool)
    if q == 0 or n == 0:
        return free
    block = max(1, _BLOCK // q)
    for lo in range(0, n, block):
        sl = slice(lo, lo + block)
        ab = b[sl] - a[sl]
        ac = centres[None, :, :] - a[sl, None, :]
        length2 = np.maximum((ab**2).sum(axis=1), 1e-300)
        tau = np.clip((ac * ab[:, None, :]).sum(axis=2) / length2[:, None], 0.0, 1.0)
        closest = ac - tau[..., None] * ab[:, None, :]
        dist2 = (closest**2).sum(axis=2)
        hit = dist2 < (R[None, :] - _GRAZE) ** 2
        rows = np.arange(hit.shape[0])
        for own in (own_a[sl], own_b[sl]):
            mine = own >= 0
            hit[rows[mine], own[mine]] = False
        free[sl] = ~hit.any(axis=1)
    return free


def _graph(s: FloatArray, t: FloatArray, centres: FloatArray, R: FloatArray) -> _Graph:
    q = len(R)
    ts, cs = _tangents_from_point(s, centres, R)
    tt, ct = _tangents_from_point(t, centres, R)
    bi, bj, ai, aj = _bitangents(centres, R)
    # Nodes: start, target, start tangents, target tangents, bitangent ends (i then j).
    circle = np.concatenate(([-1, -1], np.repeat(cs, 2), np.repeat(ct, 2), bi, bj))
    angle = np.mod(np.concatenate(([0.0, 0.0], ts.ravel(), tt.ravel(), ai, aj)), TWO_PI)
    points = np.empty((len(circle), 2))
    points[:2] = s, t
    c = circle[2:]
    points[2:] = centres[c] + R[c, None] * np.column_stack((np.cos(angle[2:]),
                                                             np.sin(angle[2:])))
    n_s, n_b = 2 * q, len(bi)
    first_s, first_t, first_b = 2, 2 + n_s, 2 + 2 * n_s
    seg_a = np.concatenate(([0], np.zeros(n_s, dtype=int), np.ones(n_s, dtype=int),
                            first_b + np.arange(n_b)))
    seg_b = np.concatenate(([1], first_s + np.arange(n_s), first_t + np.arange(n_s),
                            first_b + n_b + np.arange(n_b)))
    intervals = _covered_intervals(centres, R)
    gap = np.zeros(len(circle), dtype=int)
    for k in range(q):
        on = np.flatnonzero(circle == k)
        gap[on] = _free_gap(angle[on], intervals[k])
    ok = gap[seg_a] >= 0
    ok &= gap[seg_b] >= 0
    cand = np.flatnonzero(ok)
    free = _segments_free(points[seg_a[cand]], points[seg_b[cand]], circle[seg_a[cand]],
                          circle[seg_b[cand]], centres, R)
    cand = cand[free]
    seg_a, seg_b = seg_a[cand], seg_b[cand]
    seg_w = np.hypot(*(points[seg_b] - points[seg_a]).T)
    # Arcs between consecutive used tangent points of a free gap of each circle.
    used = np.zeros(len(circle), dtype=bool)
    used[seg_a] = used[seg_b] = True
    arc_a, arc_b, arc_w, arc_c = [], [], [], []
    for k in range(q):
        on = np.flatnonzero(used & (circle == k))
        if on.size < 2:
            continue
        iv = intervals[k]
        ref = iv[0, 0] if len(iv) else 0.0
        rel = np.mod(angle[on] - ref, TWO_PI)
        order = np.argsort(rel, kind="stable")
        on, rel, g = on[order], rel[order], gap[on[order]]
        same = g[1:] == g[:-1]
        arc_a.append(on[:-1][same])
        arc_b.append(on[1:][same])
        arc_w.append(R[k] * (rel[1:] - rel[:-1])[same])
        arc_c.append(np.full(int(same.sum()), k))
        if len(iv) == 0 and on.size > 2:  # a free circle closes on itself
            arc_a.append(on[-1:])
            arc_b.append(on[:1])
            arc_w.append(np.array([R[k] * (TWO_PI - rel[-1] + rel[0])]))
            arc_c.append(np.array([k]))
        elif len(iv) == 0:  # two points: the short way (both ways are free)
            sweep = rel[1] - rel[0]
            if sweep > math.pi:
                arc_a[-1], arc_b[-1] = on[1:], on[:1]
                arc_w[-1] = np.array([R[k] * (TWO_PI - sweep)])
    arcs_a = np.concatenate([*arc_a, np.zeros(0, dtype=int)])
    arcs_b = np.concatenate([*arc_b, np.zeros(0, dtype=int)])
    arcs_w = np.concatenate([*arc_w, np.zeros(0)])
    arcs_c = np.concatenate([*arc_c, np.zeros(0, dtype=int)])
    u = np.concatenate((seg_a, arcs_a))
    v = np.concatenate((seg_b, arcs_b))
    w = np.concatenate((seg_w, arcs_w))
    kind = np.concatenate((np.full(len(seg_a), -1), arcs_c))
    ccw = np.concatenate((np.zeros(len(seg_a), dtype=bool), np.ones(len(arcs_a), dtype=bool)))
    return _Graph(points, circle, angle, np.column_stack((np.concatenate((u, v)),
                                                          np.concatenate((v, u)))),
                  np.concatenate((w, w)), np.concatenate((kind, kind)),
                  np.concatenate((ccw, ~ccw)))


def _search(s: FloatArray, t: FloatArray, centres: FloatArray, R: FloatArray
            ) -> tuple[_Graph, list[int]] | None:
    """A* from node 0 to node 1 of the tangent graph: the graph and the edge sequence."""
    graph = _graph(s, t, centres, R)
    n = len(graph.points)
    order = np.argsort(graph.edges[:, 0], kind="stable")
    heads = graph.edges[order, 1].tolist()
    weights = graph.weight[order].tolist()
    indptr = np.searchsorted(graph.edges[order, 0], np.arange(n + 1)).tolist()
    h = np.hypot(*(graph.points - t).T).tolist()
    best = [math.inf] * n
    via = [-1] * n
    best[0] = 0.0
    heap = [(h[0], 0.0, 0)]
    done = [False] * n
    while heap:
        _, g, node = heapq.heappop(heap)
        if done[node]:
            continue
        done[node] = True
        if node == 1:
            break
        for e in range(indptr[node], indptr[node + 1]):
            nxt = heads[e]
            cost = g + weights[e]
            if cost < best[nxt]:
                best[nxt] = cost
                via[nxt] = int(order[e])
                heapq.heappush(heap, (cost + h[nxt], cost, nxt))
    if not done[1]:
        return None
    edges = []
    node = 1
    while node != 0:
        e = via[node]
        edges.append(e)
        node = int(graph.edges[e, 0])
    return graph, edges[::-1]


# --- results ----------------------------------------------------------------------------


def _path(s: FloatArray, t: FloatArray, found: tuple[_Graph, list[int]], centres: FloatArray,
          R: FloatArray, circles: np.ndarray) -> PlannedPath:
    graph, edges = found
    vertices = [s]
    arcs: list[Arc] = []
    for e in edges:
        a, b = graph.edges[e]
        k = int(graph.arc[e])
        end = graph.points[b]
        if k < 0:
            if math.dist(vertices[-1], end) > 0.0:
                vertices.append(end)
            continue
        direction = 1 if graph.ccw[e] else -1
        sweep = float(np.mod(direction * (graph.angle[b] - graph.angle[a]), TWO_PI))
        last = arcs[-1] if arcs else None
        if last is not None and last.index == len(vertices) - 2 and last.obstacle == int(
                circles[k]) and last.direction == direction:
            arcs[-1] = Arc(last.index, last.obstacle, last.centre, last.radius, direction,
                           last.start_angle, last.sweep + sweep)
            vertices[-1] = end
            continue
        arcs.append(Arc(len(vertices) - 1, int(circles[k]),
                        (float(centres[k, 0]), float(centres[k, 1])), float(R[k]), direction,
                        float(graph.angle[a]), sweep))
        vertices.append(end)
    vertices[-1] = t
    v = np.array(vertices, dtype=float).reshape(-1, 2)
    path = PlannedPath(v, tuple(arcs), 0.0)
    return PlannedPath(v, tuple(arcs), float(path.piece_lengths().sum()))


def _enclosure(s: FloatArray, t: FloatArray, centres: FloatArray, R: FloatArray,
               circles: np.ndarray, radius: float, margin: float) -> str:
    """The reason there is no path: the ring of overlapping disks around start or target."""
    disk = f"a disk of radius {radius:g}" + (f" (margin {margin:g})" if margin > 0 else "")
    c, r = centres[circles], R[circles]
    d = np.hypot(*(c[:, None, :] - c[None, :, :]).transpose(2, 0, 1))
    parent = list(range(len(r)))

    def root(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for a, b in zip(*np.nonzero(np.triu(d < r[:, None] + r[None, :], 1)), strict=True):
        parent[root(int(a))] = root(int(b))
    groups: dict[int, list[int]] = {}
    for a in range(len(r)):
        groups.setdefault(root(a), []).append(a)
    far = c.max(axis=0) + r.max() + 1.0
    rings = sorted((g for g in groups.values() if len(g) >= 3),
                   key=lambda g: float(np.min(np.hypot(*(c[g] - t).T) - r[g])))
    for ring in rings:
        if _search(s, t, c[ring], r[ring]) is not None:
            continue
        names = ", ".join(str(int(circles[k])) for k in sorted(ring))
        which = "target" if _search(t, far, c[ring], r[ring]) is None else "start"
        return f"the {which} is enclosed: no way between obstacles {names} for {disk}"
    return f"no way from the start to the target between the obstacles for {disk}"
