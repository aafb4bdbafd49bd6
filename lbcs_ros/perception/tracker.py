# SPDX-License-Identifier: Apache-2.0
"""Moving obstacles tracked from scan to scan: clusters of returns -> disks (22) -> tracks
with a velocity estimate (docs/scans.md, "Tracking moving obstacles").

Clusters. The scan's HIT returns in odom (`scan.ScanPoints`; NO_RETURN, TOO_CLOSE and
INVALID beams, so every NaN and inf reading, are never a point, and never reach the
filter), less those on static cells when the caller gives them (`StaticCells`: the map's
occupied cells, grown by a margin, so walls are not tracks). In beam order, a return joins
the previous kept one when the gap between the two points is at most
``gap + gap_per_rad * min(range_i, range_j) * angle(i, j)`` (a fixed gap plus a multiple of
the spacing of neighbouring beams at that range, so a far disk is not cut into single
beams), and no beam between them saw free space (+inf) or a static cell; beams that say
nothing (NaN, -inf, out of range) between them are stepped over. Over a full circle the
last cluster joins the first by the same rule. Clusters of fewer than `min_points`
returns, or of a covering radius above `max_radius` (unmapped walls: the obstacle layer's
business), are dropped.

Disks. A lidar sees only the near side of a round obstacle, so the centroid of its points
lies between the centre and the robot (by pi r / 4, about 0.8 r, for a disk seen from afar:
the returns are spread evenly across it, at depth sqrt(r^2 - y^2) in front of the centre);
`find_clusters` corrects for it. From the laser's position o, the points' bearings span
[lo, hi]: the disk's half angle is about h = (hi - lo) / 2 + da / 2 (half a beam each side,
where the tangent lies between the last beam that hit and the first that missed), its
centre is on the bearing (lo + hi) / 2 at the distance D with r = D sin h, and each point
(range rho, bearing offset d from the centre's) gives D = rho cos d + sqrt(r^2 -
rho^2 sin^2 d) (the circle's range profile solved for D); D is their mean, a few fixed-point
rounds from D = min rho / (1 - sin h). A known radius replaces D sin h. The disk's radius
is then the largest of that r and the distance of every point from the centre, plus
`margin`: it covers every point of the cluster. A disk partly hidden (by a nearer one, or
cut by the edge of a partial field of view) spans fewer beams: its radius comes out smaller
and its centre moves toward the part seen; a track keeps the largest radius of its recent
hits.

Tracks. One constant-velocity Kalman filter per track, state s = [x, y, vx, vy], a scan
every dt:

    F = [[1, 0, dt, 0], [0, 1, 0, dt], [0, 0, 1, 0], [0, 0, 0, 1]]
    Q = q [[dt^3/3 I, dt^2/2 I], [dt^2/2 I, dt I]]   (white acceleration, q m^2/s^3)
    H = [[1, 0, 0, 0], [0, 1, 0, 0]],  R = sigma^2 I  (the fitted centre, sigma m)
    born at the centre with P0 = diag(sigma^2, sigma^2, v0^2, v0^2), velocity 0.

Association is gated nearest neighbour: for track i and disk j, nu = z_j - H s_i,
S_i = H P_i H^T + R, d2 = nu^T S_i^-1 nu; pairs with d2 <= `gate` (chi-square, 2 degrees
of freedom: 9.21 holds 99 % of true pairs) are taken smallest d2 first, each track and
disk once (greedy global nearest neighbour). Kalman update in Joseph form. A track is
confirmed after `confirm_hits` hits; a tentative one dies at its first miss, a confirmed
one after `max_misses` misses in a row or when unseen for `max_age` s. Ids count up from 0
and are never reused. A track's radius is the largest fitted radius of its last
`radius_window` hits (a disk's size does not change; a partial view makes it smaller).

The partial view in the filter. The fitted centre lies one radius beyond the near side, so
a radius misjudged by dr puts the centre dr off along the line of sight: a disk coming out
from behind another is fitted small, then larger scan by scan, and its centre runs away
from the laser as it grows, read as a velocity that is not there (escape_8_2 world 912 at
v_max 10: 3 m/s away from a robot the disk then met, its covariance 0.24 m/s). So before a
track takes a disk, both centres are put at the larger of the two radii along the line of
sight (laser -> disk): the track's moved out by what its radius was short, the disk's by
what its fit was short, each only when short by more than 3 sigma (the noise's own
spread would ratchet the track outward). The radius's growth never enters the velocity.

`Tracker.update` returns the confirmed tracks (`Tracks`): ids, disks (k, 5) rows
[x, y, r, vx, vy] for the core, and the covariance (k, 4, 4) of [x, y, vx, vy].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.core.jit import jit
from lbcs_ros.core.potentials import FloatArray
from lbcs_ros.perception.obstacle_layer import dilated
from lbcs_ros.perception.scan import HIT, NO_RETURN, LaserScan, ScanPoints

# chi-square, 2 degrees of freedom, 99 %: the gate a true pair passes 99 times in 100
CHI2_2DOF_99 = 9.210340371976184
# a disk's half angle seen from outside it is below pi / 2; far below, in any real scan
_MAX_SIN_HALF = 0.95
_FIT_ROUNDS = 4
# what a beam says to the clustering: a return to cluster, nothing, or a gap
KEEP, SKIP, BREAK = 0, 1, 2


def _positive(where: str, value: float, allow_zero: bool = False,
              allow_inf: bool = False) -> float:
    v = float(value)
    ok = (v >= 0.0 if allow_zero else v > 0.0) and (math.isfinite(v) or (allow_inf and v > 0))
    if isinstance(value, bool) or not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise ScenarioError(where, f"must be {bound}{' (inf allowed)' if allow_inf else ''}"
                            f", got {value!r}")
    return v


def _count(where: str, value: int, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < least:
        raise ScenarioError(where, f"must be an integer >= {least}, got {value!r}")
    return value


@dataclass(frozen=True)
class ClusterRules:
    """How returns become disks (the module's rule): join within `gap` m plus
    `gap_per_rad` times the beams' spacing at the nearer range; at least `min_points`
    returns; a covering radius at most `max_radius` m; `margin` m added to it;
    `known_radius` (m, 0: estimate it) for obstacles of one known size."""

    gap: float = 0.1
    gap_per_rad: float = 2.0
    min_points: int = 3
    max_radius: float = 1.5
    margin: float = 0.05
    known_radius: float = 0.0

    def __post_init__(self) -> None:
        _positive("tracker.gap", self.gap)
        _positive("tracker.gap_per_rad", self.gap_per_rad, allow_zero=True)
        _count("tracker.min_points", self.min_points, 1)
        _positive("tracker.max_radius", self.max_radius, allow_inf=True)
        _positive("tracker.margin", self.margin, allow_zero=True)
        _positive("tracker.known_radius", self.known_radius, allow_zero=True)


@dataclass(frozen=True)
class TrackRules:
    """The filter and the track's life (the module's matrices): `accel_noise` q
    (m^2/s^3), `measurement_std` sigma (m), `initial_speed_std` v0 (m/s), `gate` (chi-square
    2 dof), `confirm_hits`, `max_misses`, `max_age` (s), `radius_window` (hits)."""

    accel_noise: float = 0.1
    measurement_std: float = 0.05
    initial_speed_std: float = 1.5
    gate: float = CHI2_2DOF_99
    confirm_hits: int = 3
    max_misses: int = 5
    max_age: float = 1.0
    radius_window: int = 10

    def __post_init__(self) -> None:
        _positive("tracker.accel_noise", self.accel_noise)
        _positive("tracker.measurement_std", self.measurement_std)
        _positive("tracker.initial_speed_std", self.initial_speed_std)
        _positive("tracker.gate", self.gate)
        _count("tracker.confirm_hits", self.confirm_hits, 1)
        _count("tracker.max_misses", self.max_misses, 0)
        _positive("tracker.max_age", self.max_age, allow_inf=True)
        _count("tracker.radius_window", self.radius_window, 1)


@dataclass(frozen=True)
class StaticCells:
    """Cells whose returns are not tracked: `blocked` (rows, cols), row 0 at the bottom,
    `origin` (x, y) the lower-left corner of cell (0, 0), axis-aligned (the map's occupied
    cells, or a static layer's marked ones), grown by `margin` cells (8-neighbourhood): a
    return from a wall lands in its cell or, by the range's noise, just in front of it."""

    blocked: np.ndarray
    resolution: float
    origin: tuple[float, float] = (0.0, 0.0)
    margin: int = 1
    grown: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        cells = np.asarray(self.blocked, dtype=bool)
        if cells.ndim != 2:
            raise ScenarioError("tracker.static", f"must be a 2-D array, got shape "
                                f"{cells.shape}")
        _positive("tracker.static.resolution", self.resolution)
        _count("tracker.static.margin", self.margin, 0)
        object.__setattr__(self, "grown", np.ascontiguousarray(dilated(cells, self.margin)))



@jit
def _label(ends: FloatArray, ranges: FloatArray, use: np.ndarray, increment: float,
           wraps: bool, gap: float, gap_per_rad: float, labels: np.ndarray) -> int:
    """labels[i]: beam i's cluster (0, 1, ...) or -1 (not kept); returns the count. The
    module's gap rule between consecutive kept beams (use KEEP), across beams that say
    nothing (use SKIP) but not across one that saw free space or a static cell (BREAK);
    over a full circle the last cluster joins the first by the same rule."""
    n = use.shape[0]
    count, prev, first = 0, -1, -1
    broken, broken_first = False, False
    for i in range(n):
        if use[i] != KEEP:
            labels[i] = -1
            if use[i] == BREAK:
                broken = True
                if prev < 0:
                    broken_first = True
            continue
        if prev < 0:
            first = i
        elif broken:
            count += 1
        else:
            dx, dy = ends[i, 0] - ends[prev, 0], ends[i, 1] - ends[prev, 1]
            limit = gap + gap_per_rad * min(ranges[i], ranges[prev]) * (i - prev) * increment
            if dx * dx + dy * dy > limit * limit:
                count += 1
        labels[i] = count
        prev = i
        broken = False
    if prev < 0:
        return 0
    count += 1
    if wraps and count > 1 and not (broken or broken_first):
        dx, dy = ends[first, 0] - ends[prev, 0], ends[first, 1] - ends[prev, 1]
        limit = gap + gap_per_rad * min(ranges[first], ranges[prev]) \
            * (first + n - prev) * increment
        if dx * dx + dy * dy <= limit * limit:
            last = count - 1
            for i in range(n):
                if labels[i] == last:
                    labels[i] = 0
            count -= 1
    return count


@jit
def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


@jit
def _fit(origins: FloatArray, ends: FloatArray, order: np.ndarray, starts: np.ndarray,
         increment: float, known_radius: float, margin: float, out: FloatArray) -> None:
    """out[c] = [x, y, r_cover, r_fit] of cluster c, its beams order[starts[c]:starts[c+1]]
    (the module's partial-view correction)."""
    for c in range(starts.shape[0] - 1):
        a, b = starts[c], starts[c + 1]
        m = b - a
        ox, oy = 0.0, 0.0
        for k in range(a, b):
            ox += origins[order[k], 0]
            oy += origins[order[k], 1]
        ox, oy = ox / m, oy / m
        p0 = order[a]
        ref = math.atan2(ends[p0, 1] - oy, ends[p0, 0] - ox)
        lo, hi, near = 0.0, 0.0, math.inf
        for k in range(a, b):
            i = order[k]
            d = _wrap(math.atan2(ends[i, 1] - oy, ends[i, 0] - ox) - ref)
            lo, hi = min(lo, d), max(hi, d)
            near = min(near, math.hypot(ends[i, 0] - ox, ends[i, 1] - oy))
        mid = 0.5 * (lo + hi)
        sin_h = min(math.sin(0.5 * (hi - lo) + 0.5 * increment), _MAX_SIN_HALF)
        if known_radius > 0.0:
            r = known_radius
            dist = near + r
        else:
            dist = near / (1.0 - sin_h)
            r = dist * sin_h
        for _ in range(_FIT_ROUNDS):
            total = 0.0
            for k in range(a, b):
                i = order[k]
                rho = math.hypot(ends[i, 0] - ox, ends[i, 1] - oy)
                d = _wrap(math.atan2(ends[i, 1] - oy, ends[i, 0] - ox) - ref) - mid
                across = rho * math.sin(d)
                total += rho * math.cos(d) + math.sqrt(max(0.0, r * r - across * across))
            dist = total / m
            if known_radius <= 0.0:
                r = dist * sin_h
        cx = ox + dist * math.cos(ref + mid)
        cy = oy + dist * math.sin(ref + mid)
        cover = r
        for k in range(a, b):
            i = order[k]
            cover = max(cover, math.hypot(ends[i, 0] - cx, ends[i, 1] - cy))
        out[c, 0], out[c, 1], out[c, 2], out[c, 3] = cx, cy, cover + margin, r


@dataclass(frozen=True)
class Clusters:
    """One scan's clusters: `disks` (m, 3) [x, y, r] covering each (kept ones), `labels`
    per beam (the kept cluster's row in `disks`, -1 otherwise), `fitted` (m,) the radius
    of the partial-view fit before covering."""

    disks: FloatArray
    labels: np.ndarray
    fitted: FloatArray
    objects: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    """per beam: in a cluster of covering radius at most `max_radius`, kept or too small
    (a thing, not a wall: `runtime.sensing` keeps a moving one out of the obstacle layer)"""


@jit
def _clusters(origins: FloatArray, ends: FloatArray, ranges: FloatArray, kind: np.ndarray,
              grown: np.ndarray, resolution: float, gx: float, gy: float, increment: float,
              wraps: bool, gap: float, gap_per_rad: float, known_radius: float, margin: float,
              labels: np.ndarray, fits: FloatArray, sizes: np.ndarray) -> int:
    """The whole clustering of one scan (the module's rules): which beams count, their
    labels, and each cluster's fit into fits[c] and its size into sizes[c]; returns the
    count. `grown` the static cells (an empty array: none)."""
    n = kind.shape[0]
    use = np.empty(n, dtype=np.int8)
    rows, cols = grown.shape[0], grown.shape[1]
    for i in range(n):
        if kind[i] == HIT:
            use[i] = KEEP
            if rows > 0:
                ci = math.floor((ends[i, 0] - gx) / resolution)
                cj = math.floor((ends[i, 1] - gy) / resolution)
                if 0 <= ci < cols and 0 <= cj < rows and grown[cj, ci]:
                    use[i] = BREAK
        elif kind[i] == NO_RETURN:
            use[i] = BREAK
        else:
            use[i] = SKIP
    count = _label(ends, ranges, use, increment, wraps, gap, gap_per_rad, labels)
    for c in range(count):
        sizes[c] = 0
    for i in range(n):
        if labels[i] >= 0:
            sizes[labels[i]] += 1
    starts = np.zeros(count + 1, dtype=np.int64)
    for c in range(count):
        starts[c + 1] = starts[c] + sizes[c]
    order = np.empty(starts[count], dtype=np.int64)
    fill = starts[:count].copy()
    for i in range(n):
        if labels[i] >= 0:
            order[fill[labels[i]]] = i
            fill[labels[i]] += 1
    _fit(origins, ends, order, starts, increment, known_radius, margin, fits)
    return count


_NO_STATIC = np.zeros((0, 0), dtype=np.bool_)


def find_clusters(points: ScanPoints, angle_increment: float, full_circle: bool,
                  rules: ClusterRules = ClusterRules(), static: StaticCells | None = None
                  ) -> Clusters:
    """The scan's returns, less the static cells', as clusters and their disks (22) (the
    module's rules); `full_circle`: the last beam neighbours the first."""
    n = len(points.kind)
    labels = np.empty(n, dtype=np.int64)
    fits = np.empty((n, 4))
    sizes = np.empty(n, dtype=np.int64)
    grown, origin, res = _NO_STATIC, (0.0, 0.0), 1.0
    if static is not None:
        grown, origin, res = static.grown, static.origin, static.resolution
    count = _clusters(np.ascontiguousarray(points.origins), np.ascontiguousarray(points.ends),
                      np.ascontiguousarray(points.ranges), np.ascontiguousarray(points.kind),
                      grown, float(res), float(origin[0]), float(origin[1]),
                      abs(float(angle_increment)), bool(full_circle), rules.gap,
                      rules.gap_per_rad, rules.known_radius, rules.margin, labels, fits, sizes)
    fits, sizes = fits[:count], sizes[:count]
    small = fits[:, 2] <= rules.max_radius
    good = (sizes >= rules.min_points) & small
    row = np.full(count + 1, -1, dtype=np.int64)
    row[:count][good] = np.arange(int(good.sum()))
    objects = np.zeros(count + 1, dtype=bool)
    objects[:count] = small
    return Clusters(fits[good, :3], row[labels], fits[good, 3], objects[labels])


@jit
def _predict(x: FloatArray, p: FloatArray, dt: float, q: float) -> None:
    """s = F s, P = F P F^T + Q (the module's F and Q), in place."""
    x[0] += dt * x[2]
    x[1] += dt * x[3]
    for a in range(2):  # rows: F P
        for b in range(4):
            p[a, b] += dt * p[a + 2, b]
    for a in range(4):  # columns: (F P) F^T
        for b in range(2):
            p[a, b] += dt * p[a, b + 2]
    for a in range(2):
        p[a, a] += q * dt ** 3 / 3.0
        p[a, a + 2] += q * dt ** 2 / 2.0
        p[a + 2, a] += q * dt ** 2 / 2.0
        p[a + 2, a + 2] += q * dt


@jit
def _correct(x: FloatArray, p: FloatArray, zx: float, zy: float, sigma2: float) -> None:
    """Kalman update with the centre (zx, zy), H = [I 0], R = sigma2 I; Joseph form."""
    s00, s01, s11 = p[0, 0] + sigma2, p[0, 1], p[1, 1] + sigma2
    det = s00 * s11 - s01 * p[1, 0]
    i00, i01, i10, i11 = s11 / det, -s01 / det, -p[1, 0] / det, s00 / det
    k = np.empty((4, 2))
    for a in range(4):
        k[a, 0] = p[a, 0] * i00 + p[a, 1] * i10
        k[a, 1] = p[a, 0] * i01 + p[a, 1] * i11
    nx, ny = zx - x[0], zy - x[1]
    for a in range(4):
        x[a] += k[a, 0] * nx + k[a, 1] * ny
    m = np.eye(4)  # I - K H
    for a in range(4):
        m[a, 0] -= k[a, 0]
        m[a, 1] -= k[a, 1]
    mp = m @ p
    out = mp @ m.T
    for a in range(4):
        for b in range(4):
            p[a, b] = out[a, b] + sigma2 * (k[a, 0] * k[b, 0] + k[a, 1] * k[b, 1])


@jit
def _filter_step(state: FloatArray, cov: FloatArray, z: FloatArray, dt: float, q: float,
                 sigma2: float, gate: float, disk_of: np.ndarray, radius: FloatArray,
                 view: FloatArray) -> None:
    """Every track predicted by dt, associated (the module's gate, smallest d2 first, each
    track and disk once) and corrected; disk_of[i] the disk track i took, -1 if none.
    `radius` (k,) each track's radius, `view` (m, 2) the unit direction laser -> disk j
    (zeros: none): the pair's centres are put at the larger radius first (module doc)."""
    k, m = state.shape[0], z.shape[0]
    for i in range(k):
        disk_of[i] = -1
        if dt > 0.0:
            _predict(state[i], cov[i], dt, q)
    d2 = np.full(k * m, np.inf)
    for i in range(k):
        a, b, d = cov[i, 0, 0] + sigma2, cov[i, 0, 1], cov[i, 1, 1] + sigma2
        det = a * d - b * cov[i, 1, 0]
        for j in range(m):
            nx, ny = z[j, 0] - state[i, 0], z[j, 1] - state[i, 1]
            e = (d * nx * nx - (b + cov[i, 1, 0]) * nx * ny + a * ny * ny) / det
            if e <= gate:
                d2[i * m + j] = e
    taken = np.zeros(m, dtype=np.bool_)
    for flat in np.argsort(d2, kind="mergesort"):
        if not d2[flat] <= gate:
            break
        i, j = flat // m, flat % m
        if disk_of[i] < 0 and not taken[j]:
            disk_of[i] = j
            taken[j] = True
            # shorter by more than the noise's 3 sigma: a partial view, not the noise
            short = 3.0 * math.sqrt(sigma2)
            fit_short_by = radius[i] - z[j, 2] if radius[i] - z[j, 2] > short else 0.0
            track_short_by = z[j, 2] - radius[i] if z[j, 2] - radius[i] > short else 0.0
            state[i, 0] += track_short_by * view[j, 0]
            state[i, 1] += track_short_by * view[j, 1]
            _correct(state[i], cov[i], z[j, 0] + fit_short_by * view[j, 0],
                     z[j, 1] + fit_short_by * view[j, 1], sigma2)


@dataclass(frozen=True)
class Tracks:
    """The confirmed tracks of one scan: `ids` (k,), `disks` (k, 5) [x, y, r, vx, vy],
    `covariance` (k, 4, 4) of [x, y, vx, vy], `misses` (k,) scans since the last hit."""

    ids: np.ndarray
    disks: FloatArray
    covariance: FloatArray
    misses: np.ndarray

    def __len__(self) -> int:
        return len(self.ids)


class Tracker:
    """Tracks over scans (the module's filter, gate, birth and death)."""

    def __init__(self, rules: TrackRules = TrackRules(),
                 clustering: ClusterRules = ClusterRules()) -> None:
        self.rules = rules
        self.clustering = clustering
        self.time: float | None = None
        self.next_id = 0
        self.ids = np.zeros(0, dtype=np.int64)
        self.state = np.zeros((0, 4))
        self.cov = np.zeros((0, 4, 4))
        self.hits = np.zeros(0, dtype=np.int64)
        self.misses = np.zeros(0, dtype=np.int64)
        self.seen = np.zeros(0)
        self.radii = np.zeros((0, rules.radius_window))
        self.clusters: Clusters | None = None  # the last scan's (`scan`)
        self.assigned = np.zeros(0, dtype=np.int64)  # per disk of the last update: its track

    def scan(self, scan: LaserScan, points: ScanPoints, static: StaticCells | None = None
             ) -> Tracks:
        """One scan: its clusters (`find_clusters`), then `update` at the scan's middle
        beam time."""
        n = len(scan.ranges)
        full = n * abs(scan.angle_increment) >= 2.0 * math.pi - 1e-9
        clusters = find_clusters(points, scan.angle_increment, full, self.clustering, static)
        self.clusters = clusters
        t = scan.stamp_ns * 1e-9 + scan.time_increment * 0.5 * max(0, n - 1)
        hit = points.kind == HIT
        origin = points.origins[hit].mean(axis=0) if hit.any() else None
        return self.update(t, clusters.disks, origin)

    def update(self, t: float, measured: FloatArray,
               origin: FloatArray | tuple[float, float] | None = None) -> Tracks:
        """One scan at time `t` (s) with its disks (m, 3) [x, y, r]: predict, associate,
        correct, kill, give birth; the confirmed tracks after it. `origin`: the laser's
        position (odom), for the partial view's radius (module doc); None: not used."""
        z = np.ascontiguousarray(measured, dtype=np.float64).reshape(-1, 3)
        if not np.isfinite(z).all():
            raise ScenarioError("tracker.disks", "must be finite")
        if not math.isfinite(t):
            raise ScenarioError("tracker.time", f"must be finite, got {t!r}")
        if self.time is not None and t < self.time:
            raise ScenarioError("tracker.time", f"went back from {self.time:.9f} to "
                                f"{t:.9f} s")
        rules = self.rules
        sigma2 = rules.measurement_std ** 2
        disk_of = np.empty(len(self.ids), dtype=np.int64)
        view = np.zeros((len(z), 2))
        if origin is not None and len(z):
            view = z[:, :2] - np.asarray(origin, dtype=np.float64)[None, :]
            norm = np.hypot(view[:, 0], view[:, 1])
            view = np.divide(view, norm[:, None], out=np.zeros_like(view),
                             where=norm[:, None] > 0.0)
        _filter_step(self.state, self.cov, z, 0.0 if self.time is None else t - self.time,
                     rules.accel_noise, sigma2, rules.gate, disk_of, self.radii.max(axis=1)
                     if len(self.ids) else np.zeros(0), view)
        self.time = t
        track = np.flatnonzero(disk_of >= 0)
        disk = disk_of[track]
        updated = self.ids[track]  # a track that took a disk is alive after it
        self.hits[track] += 1
        self.misses[track] = 0
        self.seen[track] = t
        self.radii[track] = np.column_stack((self.radii[track, 1:], z[disk, 2]))
        missed = disk_of < 0
        self.misses[missed] += 1
        confirmed = self.hits >= rules.confirm_hits
        dead = missed & ~confirmed
        dead |= confirmed & ((self.misses > rules.max_misses) | (t - self.seen > rules.max_age))
        if dead.any():
            self._keep(~dead)
        born = np.ones(len(z), dtype=bool)
        born[disk] = False
        assigned = np.empty(len(z), dtype=np.int64)
        assigned[disk] = updated
        assigned[born] = np.arange(self.next_id, self.next_id + int(born.sum()))
        self.assigned = assigned
        self._birth(z[born], t, sigma2)
        return self.confirmed()

    def _keep(self, alive: np.ndarray) -> None:
        for name in ("ids", "state", "cov", "hits", "misses", "seen", "radii"):
            setattr(self, name, getattr(self, name)[alive])

    def _birth(self, z: FloatArray, t: float, sigma2: float) -> None:
        n = len(z)
        if not n:
            return
        v2 = self.rules.initial_speed_std ** 2
        self.ids = np.concatenate((self.ids, np.arange(self.next_id, self.next_id + n)))
        self.next_id += n
        self.state = np.vstack((self.state, np.column_stack((z[:, :2], np.zeros((n, 2))))))
        self.cov = np.concatenate((self.cov, np.tile(np.diag([sigma2, sigma2, v2, v2]),
                                                     (n, 1, 1))))
        self.hits = np.concatenate((self.hits, np.ones(n, dtype=np.int64)))
        self.misses = np.concatenate((self.misses, np.zeros(n, dtype=np.int64)))
        self.seen = np.concatenate((self.seen, np.full(n, t)))
        self.radii = np.vstack((self.radii, np.tile(z[:, 2:3], (1, self.rules.radius_window))))

    def still(self, speed: float, hits: int = 10) -> np.ndarray:
        """Ids of the tracks of at least `hits` hits (at least confirmed) whose estimated
        speed |v| is below `speed` (m/s). The estimate's spread does not enter: with white
        acceleration q its standard deviation settles near 0.16 m/s at the defaults, so no
        track would ever be surely still; `hits` lets the estimate settle from its birth at
        v = 0 (a young track is slow because it is young)."""
        ok = self.hits >= max(hits, self.rules.confirm_hits)
        return self.ids[ok & (np.hypot(self.state[:, 2], self.state[:, 3]) < speed)]

    def confirmed(self, tentative: bool = False) -> Tracks:
        """The confirmed tracks now (`Tracks`); with `tentative` every track (one born this
        scan at velocity 0 with its initial covariance)."""
        ok = self.hits >= (1 if tentative else self.rules.confirm_hits)
        disks = np.column_stack((self.state[ok, :2], self.radii[ok].max(axis=1),
                                 self.state[ok, 2:]))
        return Tracks(self.ids[ok], disks.reshape(-1, 5), self.cov[ok], self.misses[ok])
