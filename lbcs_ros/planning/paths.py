# SPDX-License-Identifier: Apache-2.0
"""Shortest collision-free paths for a disk among disks: the tangent (visibility) graph.

The paper leaves the landmarks to the user: its local minima "were avoided through the
selection of specific initial conditions" by hand (Limitations, Section 10), and its future
work is "a hybrid methodology combining LbCS with a heuristic method, flushing off the
drawbacks of LbCS" (Section 11). This module is the planning half of that hybrid: it finds
the path that the landmarks are then placed along.

The robot is a disk of radius `radius` kept `margin` further from every obstacle disk, so
the robot's centre must stay outside every inflated disk of radius R_k = r_k + radius +
margin (`clearance_radii`). The free space F = {p : |p - c_k| >= R_k for all k} is closed
and unbounded: scenarios have no walls (`lbcs_ros.scenario.random_worlds` draws obstacles
in an `area`, but nothing bounds the robot to it), so nothing else constrains the path.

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

Guarantee: complete and optimal for disks in the plane. Every path in the graph lies in F
(a segment may graze a disk by 1e-10 m of rounding), and the shortest path of F is one of
them, so the planner returns it (its length exact up to rounding). If the graph has no
path from start to target, none exists in F, and the `Unreachable` names the ring of
overlapping disks that encloses the start or the target (one connected union of the disks
separates them then, by Janiszewski's theorem).

Where the start or the target lies within `margin` of an obstacle (a robot that stalled
against it), that obstacle's margin is reduced to what the point has (less 1e-9 m, so that
the point is never on a circle, nor on the corner where two such circles cross), so it can
plan away from there; within `radius` (the robot's disk overlaps the obstacle by more than
1e-9 m) there is no plan.

Cost. q disks give O(q^2) tangent segments. Overlapping disks are found by a sweep in x;
a circle covered all round by the others holds no tangent point (it still blocks); a pair
whose tangent points would all lie on covered arcs is skipped before its tangents are
computed (they lie within asin((R_i + R_j) / d) of the two directions perpendicular to the
line of centres); the tangents and the segment tests (against the disks within reach in x
and y) are compiled. bench/bench_planning.py measures random disks (15 to 1,000);
bench/bench_maps.py the disks of a map (depot: 2,265 disks, about 0.33 s of CPU, 12x less
than before these steps, the same paths).
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.core.jit import jit
from lbcs_ros.core.potentials import FloatArray
from lbcs_ros.io.checks import Checks

TWO_PI = 2.0 * math.pi
# A segment may graze an inflated disk by this much (rounding of the tangent points).
GRAZE = 1e-10
# Pieces shorter than this are left out of a path (a segment's direction would be rounding).
_TOUCH = 1e-9
# A start or target within the margin of an obstacle keeps this much clearance (m) from
# the circle of the reduced margin (and may touch the obstacle by this much).
_OFF = 1e-9
# An enclosing ring of more disks than this is named by its first ones and its size.
_NAMED = 20
# Circles whose covered arcs add up to within this of 2 pi hold no tangent point.
_FULL = 1e-12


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
    it, less 1e-9 m, where that is less than `margin`.
    """
    s, t, obs, radius, margin = validated_inputs(start, target, obstacles, radius, margin)
    return _inflated(s, t, obs, radius, margin)


def plan_path(start: Sequence[float], target: Sequence[float], obstacles: FloatArray,
              radius: float, margin: float = 0.0, explain: bool = True
              ) -> PlannedPath | Unreachable:
    """The shortest path from start to target keeping the disk clear, or why there is none.

    `obstacles` is (q, 3) rows [x, y, r]. Raises ScenarioError on malformed input. With
    `explain` false an Unreachable's reason is empty (naming the ring costs more searches).
    """
    s, t, obs, radius, margin = validated_inputs(start, target, obstacles, radius, margin)
    for name, point in (("start", s), ("target", t)):
        clear = np.hypot(*(obs[:, :2] - point).T) - obs[:, 2] - radius
        if clear.size and clear.min() < -_OFF:  # touching, to rounding, is allowed
            k = int(np.argmin(clear))
            return Unreachable(f"the {name} is within obstacles[{k}] "
                               f"(clearance {clear[k]:.3g} for a disk of radius {radius:g})")
    inflated = _inflated(s, t, obs, radius, margin)
    none = np.full(1, -1)
    if _segments_free(s[None], t[None], none, none, obs[:, :2], inflated)[0]:
        return PlannedPath(np.vstack((s, t)), (), math.dist(s, t))
    circles = _active_circles(obs[:, :2], inflated)
    found = _search(s, t, obs[circles, :2], inflated[circles])
    if found is None:
        return Unreachable(_enclosure(s, t, obs[:, :2], inflated, circles, radius, margin)
                           if explain else "")
    return _path(s, t, found, obs[circles, :2], inflated[circles], circles)


# --- input ------------------------------------------------------------------------------


def validated_inputs(start: Sequence[float], target: Sequence[float], obstacles: FloatArray,
                     radius: float, margin: float
                     ) -> tuple[FloatArray, FloatArray, FloatArray, float, float]:
    """The planner's inputs checked, each bad one a `ScenarioError` naming its field:
    start and target as points, obstacles as a (q, 3) float array, radius and margin."""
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
    return s, t, obs, nonnegative(radius, "radius"), nonnegative(margin, "margin")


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


_number = Checks(ScenarioError).number


def nonnegative(value: float, field: str) -> float:
    """`value` as a float >= 0, or a `ScenarioError` naming `field`."""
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
    # The start or the target inside the margin band: R_k is its distance (its margin) less
    # _OFF, so the point lies just outside that circle, never on it: a point on two circles
    # would be a corner of the free space that rounding puts on either side.
    limit = np.minimum(np.hypot(*(centres - s).T), np.hypot(*(centres - t).T))
    return np.where(limit >= reach - _OFF, np.minimum(reach + margin, limit - _OFF), reach)


# --- the tangent graph ------------------------------------------------------------------


def _active_circles(centres: FloatArray, R: FloatArray) -> np.ndarray:
    """Indices of the inflated disks not contained in another one (the same free space)."""
    i, j, d = _overlaps(centres, R)
    a = np.concatenate((i, j))  # both orders: a inside b?
    b = np.concatenate((j, i))
    d = np.concatenate((d, d))
    inside = (d + R[a] <= R[b]) & ((R[b] > R[a]) | (b < a))
    out = np.ones(len(R), dtype=bool)
    out[a[inside]] = False
    return np.flatnonzero(out)


def _overlaps(centres: FloatArray, R: FloatArray) -> tuple[np.ndarray, np.ndarray, FloatArray]:
    """The pairs i < j of disks that overlap (|c_i - c_j| < R_i + R_j) and their distance,
    in row-major order (by i, then j)."""
    if len(R) < 2:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0)
    order = np.argsort(centres[:, 0], kind="stable")
    i, j, d = _overlaps_kernel(np.ascontiguousarray(centres[order]), R[order], float(R.max()))
    i, j = order[i], order[j]
    i, j = np.minimum(i, j), np.maximum(i, j)
    rows = np.lexsort((j, i))
    return i[rows], j[rows], d[rows]


@jit
def _overlaps_kernel(centres: FloatArray, R: FloatArray, r_max: float
                     ) -> tuple[np.ndarray, np.ndarray, FloatArray]:
    """`_overlaps` of disks sorted by x: each is compared with the next ones within
    its radius plus the largest one in x."""
    n = len(R)
    size = 1024
    oi = np.empty(size, dtype=np.int64)
    oj = np.empty(size, dtype=np.int64)
    od = np.empty(size)
    count = 0
    for a in range(n):
        reach = R[a] + r_max
        for b in range(a + 1, n):
            dx = centres[b, 0] - centres[a, 0]
            if dx >= reach:
                break
            d = math.hypot(dx, centres[b, 1] - centres[a, 1])
            if d < R[a] + R[b]:
                if count == size:
                    size *= 2
                    oi, oj, od = _grown(oi, size), _grown(oj, size), _grown(od, size)
                oi[count], oj[count], od[count] = a, b, d
                count += 1
    return oi[:count], oj[:count], od[:count]


@dataclass(frozen=True)
class _Covered:
    """The arcs of the circles that other inflated disks cover, merged, per circle.

    Angles on circle k are taken relative to ref[k], which starts one of its covered
    arcs (so none wraps past 2 pi); interval m covers (lo[m], hi[m]) of circle[m], stored
    as keys 8 k + angle so that one sorted array serves all circles.
    """

    ref: FloatArray
    circle: np.ndarray
    lo: FloatArray
    hi: FloatArray

    @classmethod
    def of(cls, centres: FloatArray, R: FloatArray) -> _Covered:
        q = len(R)
        i, j, d = _overlaps(centres, R)
        k = np.concatenate((i, j))
        j = np.concatenate((j, i))
        dk = np.concatenate((d, d))
        rows = np.lexsort((j, k))  # by circle, as the merge below needs
        k, j, dk = k[rows], j[rows], dk[rows]
        crossing = dk > np.abs(R[k] - R[j])  # not one inside the other
        k, j, dk = k[crossing], j[crossing], dk[crossing]
        half = np.arccos(np.clip((dk**2 + R[k] ** 2 - R[j] ** 2) / (2.0 * dk * R[k]), -1.0,
                                 1.0))
        mid = np.arctan2(centres[j, 1] - centres[k, 1], centres[j, 0] - centres[k, 0])
        lo = np.mod(mid - half, TWO_PI)
        ref = np.zeros(q)
        first = np.flatnonzero(np.concatenate(([True], k[1:] != k[:-1]))) if k.size else k
        ref[k[first]] = lo[first]
        lo = np.mod(lo - ref[k], TWO_PI)
        lo[first] = 0.0
        hi = lo + 2.0 * half
        wrap = hi > TWO_PI
        k = np.concatenate((k, k[wrap]))
        lo = np.concatenate((lo, np.zeros(int(wrap.sum()))))
        hi = np.concatenate((np.minimum(hi, TWO_PI), hi[wrap] - TWO_PI))
        key_lo, key_hi = 8.0 * k + lo, 8.0 * k + hi
        order = np.argsort(key_lo, kind="stable")
        key_lo, key_hi, k = key_lo[order], np.maximum.accumulate(key_hi[order]), k[order]
        start = np.concatenate(([True], key_lo[1:] > key_hi[:-1])) if k.size else k
        end = np.concatenate((start[1:], [True])) if k.size else k
        return cls(ref, k[start], key_lo[start], key_hi[end])

    def gap(self, circle: np.ndarray, angle: FloatArray) -> tuple[np.ndarray, FloatArray]:
        """The free arc of its circle each point is on (-1: covered), and its relative angle."""
        rel = np.mod(angle - self.ref[circle], TWO_PI)
        # A point where a covered arc begins ends the free arc before it (a start or target
        # on two circles, where their margins were reduced): angle 0 is 2 pi on a circle
        # with covered arcs, and "left" puts a point at lo[m] before interval m.
        rel[(rel == 0.0) & ~self.free_circles(len(self.ref))[circle]] = TWO_PI
        key = 8.0 * circle + rel
        m = np.searchsorted(self.lo, key, side="left") - 1
        mc = np.maximum(m, 0)
        covered = (m >= 0) & (self.circle[mc] == circle) & (key > self.lo[mc]) & (
            key < self.hi[mc]) if len(self.lo) else np.zeros(len(circle), dtype=bool)
        return np.where(covered, -1, m + 1), rel

    def full_circles(self, q: int) -> np.ndarray:
        """Whether each circle is covered all round (to _FULL radians): no tangent point."""
        total = np.zeros(q)
        np.add.at(total, self.circle, self.hi - self.lo)
        return total >= TWO_PI - _FULL

    def free_circles(self, q: int) -> np.ndarray:
        """Whether each circle is covered nowhere (its arcs close on themselves)."""
        free = np.ones(q, dtype=bool)
        free[self.circle] = False
        return free


@jit
def _is_covered(c: int, angle: float, ref: FloatArray, lo: FloatArray, hi: FloatArray,
                circle: np.ndarray, free_circle: np.ndarray) -> bool:
    """Whether the point at `angle` on circle c lies in a covered arc (`_Covered.gap` < 0)."""
    rel = (angle - ref[c]) % TWO_PI
    if rel == 0.0 and not free_circle[c]:
        rel = TWO_PI
    key = 8.0 * c + rel
    m = np.searchsorted(lo, key) - 1
    return m >= 0 and circle[m] == c and lo[m] < key < hi[m]


@jit
def _arc_covered(c: int, start: float, width: float, ref: FloatArray, lo: FloatArray,
                 hi: FloatArray, first: np.ndarray) -> bool:
    """Whether the arc of circle c from angle `start` over `width` (< 2 pi) is covered
    (its intervals are first[c]:first[c + 1] of lo, hi)."""
    if first[c] == first[c + 1]:
        return False
    rel = (start - ref[c]) % TWO_PI
    end = rel + width
    base = 8.0 * c
    if end <= TWO_PI:
        return _keys_covered(base + rel, base + end, c, lo, hi, first)
    return (_keys_covered(base + rel, base + TWO_PI, c, lo, hi, first)
            and _keys_covered(base, base + end - TWO_PI, c, lo, hi, first))


@jit
def _keys_covered(k0: float, k1: float, c: int, lo: FloatArray, hi: FloatArray,
                  first: np.ndarray) -> bool:
    for m in range(first[c], first[c + 1]):
        if lo[m] <= k0 and k1 <= hi[m]:
            return True
    return False


@jit
def _free_tangents(cx: FloatArray, rx: FloatArray, ends: np.ndarray, q: int, ref: FloatArray,
                   lo: FloatArray, hi: FloatArray, circle: np.ndarray,
                   free_circle: np.ndarray, first: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, FloatArray, FloatArray, np.ndarray]:
    """Every tangent segment between two of the circles `ends` whose two tangent points are
    not covered by another disk: circles i, j, end angles and kind (0, 1 outer +-, 2, 3
    inner +-), pairs i < j in order.

    Circles with R = 0 are the start and the target: their outer tangents are the tangents
    from a point (the inner ones coincide with them), and between two points the direct
    segment.
    """
    size = 1024
    ci = np.empty(size, dtype=np.int64)
    cj = np.empty(size, dtype=np.int64)
    ai = np.empty(size)
    aj = np.empty(size)
    kind = np.empty(size, dtype=np.int64)
    count = 0
    n = len(ends)
    for u in range(n):
        i = ends[u]
        for v in range(u + 1, n):
            j = ends[v]
            dx, dy = cx[j, 0] - cx[i, 0], cx[j, 1] - cx[i, 1]
            d = math.hypot(dx, dy)
            phi = math.atan2(dy, dx)
            points = rx[i] == 0.0 and rx[j] == 0.0
            # Every tangent point of the pair is within delta of phi +- pi/2 (the outer
            # ones by asin(|R_i - R_j| / d), the inner ones by asin((R_i + R_j) / d)): on a
            # map most circles have only short free arcs, and no tangent when those two
            # arcs are covered on either circle.
            spread = (rx[i] + rx[j]) / d if d > 0.0 else 2.0
            if spread < 0.5:  # asin(x) <= x pi / 3 there
                delta = spread * (math.pi / 3.0) + 1e-9
                a1, a2 = phi + 0.5 * math.pi - delta, phi - 0.5 * math.pi - delta
                if i < q and _arc_covered(i, a1, 2.0 * delta, ref, lo, hi, first) and (
                        _arc_covered(i, a2, 2.0 * delta, ref, lo, hi, first)):
                    continue
                if j < q and _arc_covered(j, a1, 2.0 * delta, ref, lo, hi, first) and (
                        _arc_covered(j, a2, 2.0 * delta, ref, lo, hi, first)):
                    continue
            for k in range(4):
                if k < 2:
                    if not (d >= abs(rx[i] - rx[j]) and d > 0.0) or (k == 1 and points):
                        continue
                    beta = math.acos(min(max((rx[i] - rx[j]) / d, -1.0), 1.0))
                    theta = phi + beta if k == 0 else phi - beta
                    theta_j = theta
                else:
                    if not (d > rx[i] + rx[j] and rx[i] > 0.0 and rx[j] > 0.0):
                        continue
                    beta = math.acos(min(max((rx[i] + rx[j]) / d, -1.0), 1.0))
                    theta = phi + beta if k == 2 else phi - beta
                    theta_j = theta + math.pi
                if i < q and _is_covered(i, theta, ref, lo, hi, circle, free_circle):
                    continue
                if j < q and _is_covered(j, theta_j, ref, lo, hi, circle, free_circle):
                    continue
                if count == size:
                    size *= 2
                    ci, cj = _grown(ci, size), _grown(cj, size)
                    ai, aj = _grown(ai, size), _grown(aj, size)
                    kind = _grown(kind, size)
                ci[count], cj[count], ai[count], aj[count], kind[count] = i, j, theta, theta_j, k
                count += 1
    return ci[:count], cj[:count], ai[:count], aj[:count], kind[:count]


@jit
def _grown(a: np.ndarray, size: int) -> np.ndarray:
    out = np.empty(size, dtype=a.dtype)
    out[:len(a)] = a
    return out


def _segments_free(a: FloatArray, b: FloatArray, own_a: np.ndarray, own_b: np.ndarray,
                   centres: FloatArray, R: FloatArray) -> np.ndarray:
    """Whether each segment a[m] -> b[m] enters no inflated disk but its own circles'."""
    if len(R) == 0 or len(a) == 0:
        return np.ones(len(a), dtype=bool)
    order = np.argsort(centres[:, 0], kind="stable")
    return _segments_free_kernel(np.ascontiguousarray(a, dtype=float),
                                 np.ascontiguousarray(b, dtype=float),
                                 own_a.astype(np.int64), own_b.astype(np.int64),
                                 np.ascontiguousarray(centres[order]), R[order],
                                 order.astype(np.int64), float(R.max()))


@jit
def _segments_free_kernel(a: FloatArray, b: FloatArray, own_a: np.ndarray, own_b: np.ndarray,
                          centres: FloatArray, R: FloatArray, index: np.ndarray,
                          r_max: float) -> np.ndarray:
    """`_segments_free` with the disks sorted by x (index: their numbers): a segment is
    tested against the disks whose centre is within r_max of its x and y range only."""
    n = len(a)
    free = np.ones(n, dtype=np.bool_)
    xs = centres[:, 0]
    for m in range(n):
        ax, ay, bx, by = a[m, 0], a[m, 1], b[m, 0], b[m, 1]
        abx, aby = bx - ax, by - ay
        length2 = max(abx * abx + aby * aby, 1e-300)
        k0 = np.searchsorted(xs, min(ax, bx) - r_max)
        k1 = np.searchsorted(xs, max(ax, bx) + r_max, side="right")
        y0, y1 = min(ay, by) - r_max, max(ay, by) + r_max
        for kk in range(k0, k1):
            cy = centres[kk, 1]
            if cy < y0 or cy > y1:
                continue
            k = index[kk]
            if k == own_a[m] or k == own_b[m]:
                continue
            acx, acy = centres[kk, 0] - ax, cy - ay
            tau = min(max((acx * abx + acy * aby) / length2, 0.0), 1.0)
            dx, dy = acx - tau * abx, acy - tau * aby
            if dx * dx + dy * dy < (R[kk] - GRAZE) ** 2:
                free[m] = False
                break
    return free


@dataclass(frozen=True)
class _Graph:
    points: FloatArray     # (N, 2) nodes: 0 start, 1 target, then tangent points
    circle: np.ndarray     # (N,) circle of each node (-1: start, target)
    angle: FloatArray      # (N,) angle of each node on its circle, in [0, 2 pi)
    edges: np.ndarray      # (E, 2) node pairs, both directions listed
    weight: FloatArray     # (E,)
    arc: np.ndarray        # (E,) circle of an arc edge, -1 for a segment
    ccw: np.ndarray        # (E,) an arc edge turns counter-clockwise from edges[:, 0]


def _graph(s: FloatArray, t: FloatArray, centres: FloatArray, R: FloatArray) -> _Graph:
    """The tangent graph: node 0 the start, node 1 the target, then tangent points."""
    q = len(R)
    # The start and the target are circles q and q + 1 of radius 0.
    cx = np.vstack((centres, s, t))
    rx = np.concatenate((R, [0.0, 0.0]))
    covered = _Covered.of(centres, R)
    # Only circles with a free arc hold tangent points (on a map most are covered all
    # round by their neighbours); every disk still blocks segments.
    ends = np.concatenate((np.flatnonzero(~covered.full_circles(q)), [q, q + 1]))
    first = np.searchsorted(covered.circle, np.arange(q + 1))  # intervals of each circle
    ci, cj, ai, aj, kind = _free_tangents(cx, rx, ends, q, covered.ref, covered.lo,
                                          covered.hi, covered.circle, covered.free_circles(q),
                                          first)
    order = np.argsort(kind, kind="stable")  # outer tangents first, as the graph lists them
    ci, cj, ai, aj = ci[order], cj[order], ai[order], aj[order]
    pa = cx[ci] + rx[ci, None] * np.column_stack((np.cos(ai), np.sin(ai)))
    pb = cx[cj] + rx[cj, None] * np.column_stack((np.cos(aj), np.sin(aj)))
    free = _segments_free(pa, pb, ci, cj, centres, R)
    ci, cj, ai, aj, pa, pb = ci[free], cj[free], ai[free], aj[free], pa[free], pb[free]
    # Nodes: the ends of the free segments (the start and the target once each).
    n_seg = len(ci)
    circle = np.concatenate(([-1, -1], ci, cj))
    angle = np.mod(np.concatenate(([0.0, 0.0], ai, aj)), TWO_PI)
    points = np.vstack((s, t, pa, pb))
    ends = 2 + np.arange(2 * n_seg)
    node = np.where(circle[2:] == q, 0, np.where(circle[2:] == q + 1, 1, ends))
    seg_u, seg_v = node[:n_seg], node[n_seg:]
    seg_w = np.hypot(*(pb - pa).T)
    circle[2:][circle[2:] >= q] = -1
    # Arcs: consecutive tangent points in the same free arc of a circle.
    on = ends[circle[2:] >= 0]
    gap, rel = covered.gap(circle[on], angle[on])
    order = np.lexsort((rel, circle[on]))
    on, gap, rel, c = on[order], gap[order], rel[order], circle[on][order]
    same = (c[1:] == c[:-1]) & (gap[1:] == gap[:-1])
    arc_u, arc_v = on[:-1][same], on[1:][same]
    arc_w = R[c[:-1][same]] * (rel[1:] - rel[:-1])[same]
    arc_c = c[:-1][same]
    # A circle no other disk covers closes on itself: from its last point to its first.
    if on.size:
        first = np.flatnonzero(np.concatenate(([True], c[1:] != c[:-1])))
        last = np.concatenate((first[1:] - 1, [len(c) - 1]))
        wrap = covered.free_circles(q)[c[first]] & (last > first)
        first, last = first[wrap], last[wrap]
        arc_u = np.concatenate((arc_u, on[last]))
        arc_v = np.concatenate((arc_v, on[first]))
        arc_w = np.concatenate((arc_w, R[c[first]] * (TWO_PI - rel[last] + rel[first])))
        arc_c = np.concatenate((arc_c, c[first]))
    u = np.concatenate((seg_u, arc_u, seg_v, arc_v))
    v = np.concatenate((seg_v, arc_v, seg_u, arc_u))
    n_arc = len(arc_u)
    kind = np.concatenate((np.full(n_seg, -1), arc_c))
    ccw = np.concatenate((np.zeros(n_seg, dtype=bool), np.ones(n_arc, dtype=bool)))
    return _Graph(points, circle, angle, np.column_stack((u, v)), np.concatenate(
        (seg_w, arc_w, seg_w, arc_w)), np.concatenate((kind, kind)), np.concatenate(
        (ccw, ~ccw)))


def _search(s: FloatArray, t: FloatArray, centres: FloatArray, R: FloatArray
            ) -> tuple[_Graph, list[int]] | None:
    """A* from node 0 to node 1 of the tangent graph: the graph and the edge sequence."""
    graph = _graph(s, t, centres, R)
    n = len(graph.points)
    order = np.argsort(graph.edges[:, 0], kind="stable")
    heads = graph.edges[order, 1].tolist()
    edge_ids = order.tolist()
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
                via[nxt] = edge_ids[e]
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
            # A tangent point on top of the point it comes from makes no piece.
            if math.dist(vertices[-1], end) > _TOUCH:
                vertices.append(end)
            continue
        direction = 1 if graph.ccw[e] else -1
        sweep = float(np.mod(direction * (graph.angle[b] - graph.angle[a]), TWO_PI))
        if sweep * R[k] <= _TOUCH:
            continue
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
    parent = list(range(len(r)))

    def root(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    pairs_i, pairs_j, _ = _overlaps(c, r)
    for a, b in zip(pairs_i.tolist(), pairs_j.tolist(), strict=True):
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
        numbers = [str(int(circles[k])) for k in sorted(ring)]
        # A map's walls are rings of hundreds of disks: one line names the first ones.
        names = ", ".join(numbers) if len(numbers) <= _NAMED else (
            f"{', '.join(numbers[:_NAMED])}, ... ({len(numbers)} disks)")
        which = "target" if _search(t, far, c[ring], r[ring]) is None else "start"
        return f"the {which} is enclosed: no way between obstacles {names} for {disk}"
    return f"no way from the start to the target between the obstacles for {disk}"
