# SPDX-License-Identifier: Apache-2.0
"""Hard worlds for the planner and the sampled loop (issue 18), seeded and reproducible.

Families, for the point mass (robot radius 0.5, a scenario speed limit of 1 m/s) and for the
car of example 9.4 with `car.steering: feasible` (protective radius r_v = 2.51):

- ``gap``: a box of overlapping disks around the world, one wall of overlapping disks across
  it with one gap of 2 r + delta, delta uniform in [-0.05, 0.6] (below the robot's diameter
  up to 0.6 above it); start and target on either side.
- ``hairpin``: two to four such walls, their gaps at alternating ends.
- ``facing``: the gap world with the start facing the wall at a clearance uniform in
  [0.05, 0.5] (heading straight at the nearest wall disk), the target 0.01-0.2 m from a disk.
- ``clutter``: 40-80 overlapping disks of radius 0.3-2.0 in 30 x 30 m, no box; the target
  0.01-0.2 m from a disk.

World i of a family is drawn from ``numpy.random.default_rng((seed, family, model, i))``.

`flood_fill` decides whether the robot's disk can get from the start to the target: on a
grid of `CELL` m, a cell whose centre has clearance > s (s = half its diagonal) is free in
every point, one with clearance < -s is blocked in every point (the clearance is
1-Lipschitz). Free cells 8-connected from the start's to the target's prove a free path (the
polyline through their centres lies in them; the start and the target join it by a straight
free segment, checked exactly). If the cells that are not blocked do not 8-connect the start
to the target, no free path exists (a free path runs through a chain of cells that share an
edge or a corner, none of them blocked). Neither proof holding (the narrowest passage within
s of the diameter) makes the world undecided: `draw` draws it again, and counts that.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from lbcs_ros.core.jit import jit

FAMILIES = ("gap", "hairpin", "facing", "clutter")
MODELS = ("point_mass", "car")
CELL = 0.02  # m; s = 0.0141: a bottleneck within 0.0141 m of the diameter is undecided
POINT_MASS_RADIUS = 0.5
POINT_MASS_V_MAX = 1.0
CAR = {"eta": 4.0, "l": 2.0, "clearance": [0.2, 0.2], "v_max": 1.0, "chi": 1.0,
       "phi_max": math.atan(2.0), "steering": "feasible"}
CAR_RADIUS = math.hypot(2 * 0.2 + 4.0, 2 * 0.2 + 2.0) / 2.0
DT = 0.1
_FAMILY_KEY = {name: i for i, name in enumerate(FAMILIES)}
_BOX_DISK = 1.0  # radius of the box's disks, 1.5 apart
TRAVERSABLE, UNTRAVERSABLE, UNDECIDED = "traversable", "untraversable", "undecided"


@dataclass(frozen=True)
class HardWorld:
    """One drawn world: its disks, start pose, target and what the flood fill proves."""

    name: str
    family: str
    model: str
    obstacles: np.ndarray  # (q, 3) [x, y, r]
    start: tuple[float, float, float]
    target: tuple[float, float]
    radius: float
    verdict: str
    gaps: tuple[float, ...]  # the gaps' width less the robot's diameter
    redraws: int = 0

    def mapping(self, mode: str = "sampled", t_final: float = 600.0) -> dict[str, Any]:
        """The scenario mapping: planned landmarks (8.2's and 9.4's gains), `mode`."""
        gamma, beta, lam = (0.05, 0.005, 0.1) if self.model == "point_mass" else (
            0.05, 0.001, 0.05)
        out: dict[str, Any] = {
            "name": self.name, "model": self.model, "rule": "planned",
            "start": [float(v) for v in self.start],
            "target": {"position": [float(v) for v in self.target], "radius": 0.5},
            "landmarks": [], "obstacles": self.obstacles.tolist(),
            "gains": {"alpha": [lam], "gamma": gamma, "beta": beta, "epsilon": 0.1},
            "integration": {"mode": mode, "dt": DT, "t_final": t_final},
            "planning": {"enabled": True},
        }
        if self.model == "car":
            out["car"] = dict(CAR)
        else:
            out["robot_radius"] = self.radius
            out["v_max"] = POINT_MASS_V_MAX
        return out


def robot_radius(model: str) -> float:
    return CAR_RADIUS if model == "car" else POINT_MASS_RADIUS


def clearance(obstacles: np.ndarray, radius: float, x: float, y: float) -> float:
    """Distance from the robot's disk at (x, y) to the nearest obstacle disk."""
    if not len(obstacles):
        return math.inf
    return float(np.min(np.hypot(obstacles[:, 0] - x, obstacles[:, 1] - y) - obstacles[:, 2])
                 - radius)


def box_disks(length: float) -> list[tuple[float, float, float]]:
    """Overlapping disks along the square [0, length]^2: nothing leaves it."""
    count = math.ceil(length / (1.5 * _BOX_DISK))
    out = []
    for i in range(count):
        u = i * length / count
        out += [(u, 0.0, _BOX_DISK), (length, u, _BOX_DISK), (length - u, length, _BOX_DISK),
                (0.0, length - u, _BOX_DISK)]
    return out


def wall_disks(x: float, length: float, rw: float, gap: float, where: float
          ) -> list[tuple[float, float, float]]:
    """Disks of radius rw along x = const across [0, length], 1.5 rw apart, with one gap of
    `gap` between two of them centred at y = where * length."""
    centre = where * length
    lo, hi = centre - 0.5 * gap - rw, centre + 0.5 * gap + rw  # the two disks beside the gap
    out = []
    y = lo
    while y > -rw:
        out.append((x, y, rw))
        y -= 1.5 * rw
    out.append((x, y, rw))
    y = hi
    while y < length + rw:
        out.append((x, y, rw))
        y += 1.5 * rw
    out.append((x, y, rw))
    return out


def _free_point(rng: np.random.Generator, obstacles: np.ndarray, radius: float,
                box: tuple[float, float, float, float], least: float) -> tuple[float, float]:
    for _ in range(10_000):
        x, y = float(rng.uniform(box[0], box[1])), float(rng.uniform(box[2], box[3]))
        if clearance(obstacles, radius, x, y) >= least:
            return x, y
    raise RuntimeError("no free point")


def _near_disk(rng: np.random.Generator, obstacles: np.ndarray, radius: float,
               box: tuple[float, float, float, float]) -> tuple[float, float]:
    """A point 0.01-0.2 m (clearance of the robot's disk) from some disk, in `box`."""
    for _ in range(10_000):
        k = int(rng.integers(len(obstacles)))
        gap = float(rng.uniform(0.01, 0.2))
        angle = float(rng.uniform(-math.pi, math.pi))
        ox, oy, r = obstacles[k]
        x, y = ox + (r + radius + gap) * math.cos(angle), oy + (r + radius + gap) * math.sin(angle)
        if box[0] <= x <= box[1] and box[2] <= y <= box[3] and 0.01 <= clearance(
                obstacles, radius, x, y) <= 0.2:
            return x, y
    raise RuntimeError("no point near a disk")


def _draw_once(rng: np.random.Generator, family: str, model: str
               ) -> tuple[np.ndarray, tuple[float, float, float], tuple[float, float],
                          tuple[float, ...]]:
    r = robot_radius(model)
    heading = float(rng.uniform(-math.pi, math.pi))
    if family == "clutter":
        count = int(rng.integers(40, 81))
        obs = np.column_stack([rng.uniform(0.0, 30.0, (count, 2)),
                               rng.uniform(0.3, 2.0, count)])
        box = (0.0, 30.0, 0.0, 30.0)
        sx, sy = _free_point(rng, obs, r, box, 0.3)
        for _ in range(1000):
            tx, ty = _near_disk(rng, obs, r, box)
            if math.hypot(tx - sx, ty - sy) > 10.0:
                break
        return obs, (sx, sy, heading), (tx, ty), ()
    walls = int(rng.integers(2, 5)) if family == "hairpin" else 1
    corridor_least = 2.0 * r + 1.0
    rws = rng.uniform(0.5, 1.0, walls)
    corridors = rng.uniform(corridor_least, corridor_least + 3.0, walls + 1)
    length = max(30.0, float(corridors.sum() + 2.0 * rws.sum() + 2.0 * _BOX_DISK))
    scale = (length - 2.0 * _BOX_DISK - 2.0 * rws.sum()) / corridors.sum()
    corridors *= scale
    disks = box_disks(length)
    gaps = tuple(float(d) for d in rng.uniform(-0.05, 0.6, walls))
    x = _BOX_DISK
    xs = []
    for i in range(walls):
        x += corridors[i] + rws[i]
        xs.append(x)
        # The gap lies wholly inside the box, 0.5-2 m off its inner edge (then the gap, not
        # the corner beside it, is the narrowest place).
        end = _BOX_DISK + 2.0 * r + 0.5 * gaps[i] + rws[i] + float(rng.uniform(0.5, 2.0))
        if family == "hairpin":
            centre = length - end if i % 2 == 0 else end
        else:
            centre = float(rng.uniform(end, length - end))
        disks += wall_disks(x, length, float(rws[i]), 2.0 * r + gaps[i], centre / length)
        x += rws[i]
    obs = np.asarray(disks, dtype=float)
    inner = _BOX_DISK + r + 0.3
    first = (inner, xs[0] - rws[0] - r - 0.3, inner, length - inner)
    last = (xs[-1] + rws[-1] + r + 0.3, length - inner, inner, length - inner)
    if family == "facing":
        # The start faces the nearest disk of the wall at 0.05-0.5 m, heading at its centre.
        ahead = float(rng.uniform(0.05, 0.5))
        for _ in range(1000):
            k = int(rng.integers(len(obs)))
            ox, oy, rk = obs[k]
            if abs(ox - xs[0]) > 1e-9 or not inner < oy < length - inner:
                continue
            sx, sy = ox - rk - r - ahead, oy
            if abs(clearance(obs, r, sx, sy) - ahead) < 1e-9:
                break
        else:
            raise RuntimeError("no start facing the wall")
        tx, ty = _near_disk(rng, obs, r, (xs[-1], length, 0.0, length))
        return obs, (sx, sy, 0.0), (tx, ty), gaps
    sx, sy = _free_point(rng, obs, r, first, 0.3)
    tx, ty = _free_point(rng, obs, r, last, 0.3)
    return obs, (sx, sy, heading), (tx, ty), gaps


def draw(family: str, model: str, index: int, seed: int = 18) -> HardWorld:
    """World `index` of a family and model (module doc), redrawn while undecided."""
    rng = np.random.default_rng((seed, _FAMILY_KEY[family], MODELS.index(model), index))
    r = robot_radius(model)
    for redraws in range(100):
        obs, start, target, gaps = _draw_once(rng, family, model)
        verdict = flood_fill(obs, r, start[:2], target)
        if verdict != UNDECIDED:
            return HardWorld(f"{family}_{model}_{index}", family, model, obs, start, target,
                             r, verdict, gaps, redraws)
    raise RuntimeError(f"{family} {model} {index}: undecided 100 times")


def worlds(per_family: int, seed: int = 18) -> list[HardWorld]:
    """`per_family` worlds of each family and model, in a fixed order."""
    return [draw(f, m, i, seed) for m in MODELS for f in FAMILIES for i in range(per_family)]


# --- the flood fill ------------------------------------------------------------------------


@jit
def _classify(obstacles: np.ndarray, radius: float, x0: float, y0: float, cell: float,
              nx: int, ny: int) -> np.ndarray:
    """0 free in every point, 1 neither proof, 2 blocked in every point, per cell."""
    s = 0.5 * math.sqrt(2.0) * cell
    out = np.zeros((nx, ny), dtype=np.uint8)
    for k in range(obstacles.shape[0]):
        ox, oy, reach = obstacles[k, 0], obstacles[k, 1], obstacles[k, 2] + radius
        i0 = max(0, int((ox - reach - s - x0) / cell) - 1)
        i1 = min(nx, int((ox + reach + s - x0) / cell) + 2)
        j0 = max(0, int((oy - reach - s - y0) / cell) - 1)
        j1 = min(ny, int((oy + reach + s - y0) / cell) + 2)
        for i in range(i0, i1):
            cx = x0 + (i + 0.5) * cell - ox
            for j in range(j0, j1):
                cy = y0 + (j + 0.5) * cell - oy
                c = math.sqrt(cx * cx + cy * cy) - reach
                if c < -s:
                    out[i, j] = 2
                elif c <= s and out[i, j] == 0:
                    out[i, j] = 1
    return out


@jit
def _reaches(cells: np.ndarray, worst: int, si: int, sj: int, ti: int, tj: int) -> bool:
    """Whether cells of class <= worst 8-connect (si, sj) to (ti, tj)."""
    nx, ny = cells.shape
    if cells[si, sj] > worst or cells[ti, tj] > worst:
        return False
    seen = np.zeros((nx, ny), dtype=np.bool_)
    queue = np.empty(nx * ny, dtype=np.int64)
    head, tail = 0, 1
    queue[0] = si * ny + sj
    seen[si, sj] = True
    while head < tail:
        c = queue[head]
        head += 1
        i, j = c // ny, c % ny
        if i == ti and j == tj:
            return True
        for di in range(-1, 2):
            for dj in range(-1, 2):
                a, b = i + di, j + dj
                if 0 <= a < nx and 0 <= b < ny and not seen[a, b] and cells[a, b] <= worst:
                    seen[a, b] = True
                    queue[tail] = a * ny + b
                    tail += 1
    return False


def segment_clear(obstacles: np.ndarray, radius: float, a: tuple[float, float],
                  b: tuple[float, float]) -> bool:
    """The robot's disk moved straight from a to b keeps off every obstacle (exact)."""
    ex, ey = b[0] - a[0], b[1] - a[1]
    cx, cy = obstacles[:, 0] - a[0], obstacles[:, 1] - a[1]
    length2 = ex * ex + ey * ey
    u = np.clip((cx * ex + cy * ey) / length2, 0.0, 1.0) if length2 > 0.0 else 0.0
    return bool(np.all(np.hypot(cx - u * ex, cy - u * ey) > obstacles[:, 2] + radius))


def _free_cell(cells: np.ndarray, obstacles: np.ndarray, radius: float, x0: float, y0: float,
               point: tuple[float, float]) -> tuple[int, int] | None:
    """A free cell near `point` joined to it by a free straight segment."""
    i, j = int((point[0] - x0) / CELL), int((point[1] - y0) / CELL)
    for ring in range(0, 12):
        for a in range(i - ring, i + ring + 1):
            for b in range(j - ring, j + ring + 1):
                if max(abs(a - i), abs(b - j)) != ring:
                    continue
                if 0 <= a < cells.shape[0] and 0 <= b < cells.shape[1] and cells[a, b] == 0:
                    centre = (x0 + (a + 0.5) * CELL, y0 + (b + 0.5) * CELL)
                    if segment_clear(obstacles, radius, point, centre):
                        return a, b
    return None


def flood_fill(obstacles: np.ndarray, radius: float, start: tuple[float, float],
               target: tuple[float, float]) -> str:
    """TRAVERSABLE, UNTRAVERSABLE or UNDECIDED for the robot's disk (module doc)."""
    reach = obstacles[:, 2] + radius
    pad = 3.0 * CELL
    x0 = min(float(np.min(obstacles[:, 0] - reach)), start[0], target[0]) - pad
    y0 = min(float(np.min(obstacles[:, 1] - reach)), start[1], target[1]) - pad
    x1 = max(float(np.max(obstacles[:, 0] + reach)), start[0], target[0]) + pad
    y1 = max(float(np.max(obstacles[:, 1] + reach)), start[1], target[1]) + pad
    # Beyond the inflated disks' bounding box all is free: a path leaving the grid can run
    # along its free border instead, so the grid decides for the whole plane.
    nx, ny = math.ceil((x1 - x0) / CELL), math.ceil((y1 - y0) / CELL)
    cells = _classify(obstacles, float(radius), x0, y0, CELL, nx, ny)
    s_cell = (int((start[0] - x0) / CELL), int((start[1] - y0) / CELL))
    t_cell = (int((target[0] - x0) / CELL), int((target[1] - y0) / CELL))
    if not _reaches(cells, 1, *s_cell, *t_cell):
        return UNTRAVERSABLE
    s_free = _free_cell(cells, obstacles, radius, x0, y0, start)
    t_free = _free_cell(cells, obstacles, radius, x0, y0, target)
    if s_free is not None and t_free is not None and _reaches(cells, 0, *s_free, *t_free):
        return TRAVERSABLE
    return UNDECIDED


# --- the motion between rows ---------------------------------------------------------------


def motion_clearance(obstacles: np.ndarray, radius: float, x: np.ndarray, y: np.ndarray,
                     theta: np.ndarray) -> np.ndarray:
    """Per step, the least clearance of the robot's disk over the motion from row k to k + 1.

    A command held over a step moves the point mass along the segment between the rows and
    the car's centre (41) under constant v, w along a circular arc that turns by the change
    of heading (its velocity keeps its angle to the heading): the arc from row k to row k + 1
    turning by theta[k + 1] - theta[k]. Exact for held commands (up to the plant's RK4,
    ~1e-10); for safe mode, whose steps are not held, the chord (the car's: the same arc).
    """
    ax, ay, bx, by = x[:-1, None], y[:-1, None], x[1:, None], y[1:, None]
    turn = np.asarray(theta[1:] - theta[:-1])[:, None]
    ox, oy, reach = obstacles[None, :, 0], obstacles[None, :, 1], obstacles[None, :, 2] + radius
    ex, ey = bx - ax, by - ay
    chord = np.hypot(ex, ey)
    length2 = np.maximum(chord * chord, 1e-300)
    u = np.clip(((ox - ax) * ex + (oy - ay) * ey) / length2, 0.0, 1.0)
    straight = np.hypot(ox - ax - u * ex, oy - ay - u * ey)
    # The arc: its circle has radius chord / (2 sin(|turn| / 2)), its centre on the chord's
    # normal on the side it turns to.
    half = 0.5 * np.abs(turn)
    curved = (half > 1e-9) & (chord > 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        rad = chord / (2.0 * np.sin(half))
        side = np.sign(turn)
        nx, ny = -ey / np.maximum(chord, 1e-300), ex / np.maximum(chord, 1e-300)
        offset = rad * np.cos(half)
        cx = 0.5 * (ax + bx) + side * nx * offset
        cy = 0.5 * (ay + by) + side * ny * offset
        start = np.arctan2(ay - cy, ax - cx)
        angle = np.mod(side * (np.arctan2(oy - cy, ox - cx) - start), 2.0 * np.pi)
        on_arc = angle <= 2.0 * half
        to_circle = np.abs(np.hypot(ox - cx, oy - cy) - rad)
        ends = np.minimum(np.hypot(ox - ax, oy - ay), np.hypot(ox - bx, oy - by))
        arc = np.where(on_arc, to_circle, ends)
    distance = np.where(curved, arc, straight)
    return np.min(distance - reach, axis=1) if len(obstacles) else np.full(len(x) - 1, np.inf)
