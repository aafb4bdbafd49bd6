# SPDX-License-Identifier: Apache-2.0
"""The planner of lbcs_ros.planning.paths against independent grid checks of the free space.

The grids here share nothing with the planner but `clearance_radii` (the free space both
are asked about): a flood fill decides reachability, a Dijkstra on the 8-connected grid
gives a path length the exact planner must not exceed.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.io.files import read_yaml
from lbcs_ros.planning.paths import (
    PlannedPath,
    Unreachable,
    clearance_radii,
    plan_path,
)
from lbcs_ros.scenario import parse_scenario
from lbcs_ros.sweep.worlds import world_mapping, world_seeds

ROOT = Path(__file__).resolve().parents[2]
CAR_RADIUS = 2.51  # the protective disk of the paper's car (Section 9)
H = 0.05  # grid spacing of the checks (m)

World = tuple[np.ndarray, np.ndarray, np.ndarray, float, float]  # start, target, obs, r, m


# --- worlds -----------------------------------------------------------------------------


def paper_worlds(count: int, first: int = 0) -> Iterator[World]:
    """Worlds first.. of config/sweeps/paper_9_4.yaml, drawn by the sweep's own code."""
    spec = read_yaml(ROOT / "config" / "sweeps" / "paper_9_4.yaml")
    base = read_yaml(ROOT / "config" / "scenarios" / "example_9_4.yaml")
    for i in range(first, first + count):
        mapping, _ = world_mapping(base, spec["vary"], world_seeds(spec["worlds"]["seed"], i))
        sc = parse_scenario(mapping)
        yield np.array(sc.start[:2]), np.array(sc.target), sc.obstacles, sc.robot_radius, 0.0


def crowded_world(rng: np.random.Generator) -> World:
    """Paper-like disks, more of them and no gap kept: some worlds have no way through."""
    s, t = np.array([3.0, 2.0]), np.array([25.0, 25.0])
    radius = float(rng.uniform(0.5, CAR_RADIUS))
    margin = float(rng.choice([0.0, 0.3]))
    disks: list[tuple[float, float, float]] = []
    count = int(rng.integers(15, 45))
    while len(disks) < count:
        x, y = rng.uniform(0.0, 30.0, 2)
        r = float(rng.uniform(0.5, 1.5))
        # the start and target keep 0.3 m, so their grid cells are decided
        if min(math.dist((x, y), s), math.dist((x, y), t)) > r + radius + margin + 0.3:
            disks.append((float(x), float(y), r))
    return s, t, np.array(disks), radius, margin


def ring_world(rng: np.random.Generator, around: str) -> World:
    """A ring of disks around the target (or the start), closed or not, among others."""
    centre = rng.uniform(8.0, 22.0, 2)
    radius = float(rng.uniform(0.8, 1.5))
    count = int(rng.integers(8, 16))
    ring_r = float(rng.uniform(4.0, 7.0))
    spacing = 2.0 * ring_r * math.sin(math.pi / count)
    # edge gap between neighbours around the size of the robot's diameter
    r_obs = 0.5 * (spacing - 2.0 * radius * float(rng.uniform(0.6, 1.4)))
    r_obs = max(r_obs, 0.3)
    phase = rng.uniform(0.0, 2.0 * math.pi)
    ring = [(centre[0] + ring_r * math.cos(phase + 2 * math.pi * k / count),
             centre[1] + ring_r * math.sin(phase + 2 * math.pi * k / count), r_obs)
            for k in range(count)]
    inner = centre + rng.uniform(-0.5, 0.5, 2)
    outer = np.array([centre[0] - 14.0, centre[1] + 15.0])
    s, t = (outer, inner) if around == "target" else (inner, outer)
    others: list[tuple[float, float, float]] = []
    while len(others) < 6:
        x, y = rng.uniform(-8.0, 38.0, 2)
        r = float(rng.uniform(0.5, 1.5))
        if (math.dist((x, y), centre) > ring_r + r + 2 * radius + 1.0
                and min(math.dist((x, y), s), math.dist((x, y), t)) > r + radius + 0.3):
            others.append((float(x), float(y), r))
    return s, t, np.array(ring + others), radius, 0.0


# --- independent grid checks ------------------------------------------------------------


def distance_grid(s, t, obstacles, inflated, h=H):
    """Signed clearance of the grid cell centres from the inflated disks (inf: far)."""
    lo = np.minimum(np.minimum(s, t), (obstacles[:, :2] - inflated[:, None]).min(0)) - 5 * h
    hi = np.maximum(np.maximum(s, t), (obstacles[:, :2] + inflated[:, None]).max(0)) + 5 * h
    xs = np.arange(lo[0], hi[0] + h, h)
    ys = np.arange(lo[1], hi[1] + h, h)
    dist = np.full((len(xs), len(ys)), np.inf)
    for (x, y, _), r in zip(obstacles, inflated, strict=True):
        i0, i1 = max(0, int((x - r - lo[0]) / h) - 3), int((x + r - lo[0]) / h) + 4
        j0, j1 = max(0, int((y - r - lo[1]) / h) - 3), int((y + r - lo[1]) / h) + 4
        sub = np.hypot(xs[i0:i1, None] - x, ys[None, j0:j1] - y) - r
        np.minimum(dist[i0:i1, j0:j1], sub, out=dist[i0:i1, j0:j1])

    def cell(p):
        return round((p[0] - lo[0]) / h), round((p[1] - lo[1]) / h)

    return xs, ys, dist, cell


def flood_fill_reachable(world: World, h: float = H) -> tuple[bool, bool]:
    """Reachability by flood fill of the free cells, with the disks grown and shrunk by h.

    Grown: an 8-connected chain of cells at clearance >= h is a real path (every point of
    a step is within h / sqrt(2) of a cell centre), so True means reachable. Shrunk: a real
    path visits cells at clearance >= -h / sqrt(2), so False means unreachable. Where the
    two differ, a passage is within the grid's resolution of the disk's width.
    """
    s, t, obstacles, radius, margin = world
    inflated = clearance_radii(s, t, obstacles, radius, margin)
    _, _, dist, cell = distance_grid(s, t, obstacles, inflated, h)
    verdicts = []
    for threshold in (h, -h):
        labels, _ = ndimage.label(dist >= threshold, structure=np.ones((3, 3)))
        a, b = labels[cell(s)], labels[cell(t)]
        verdicts.append(bool(a and a == b))
    return verdicts[0], verdicts[1]


def grid_path_length(world: World, h: float = H) -> float:
    """Shortest 8-connected path over cell centres outside every inflated disk (Dijkstra)."""
    s, t, obstacles, radius, margin = world
    inflated = clearance_radii(s, t, obstacles, radius, margin)
    xs, ys, dist, cell = distance_grid(s, t, obstacles, inflated, h)
    free = dist >= 0.0
    nx, ny = free.shape
    index = np.arange(nx * ny).reshape(nx, ny)
    rows, cols, weights = [], [], []
    for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
        a = (slice(0, nx - di), slice(max(0, -dj), ny - max(0, dj)))
        b = (slice(di, nx), slice(max(0, dj), ny - max(0, -dj)))
        both = free[a] & free[b]
        rows.append(index[a][both])
        cols.append(index[b][both])
        weights.append(np.full(int(both.sum()), h * math.hypot(di, dj)))
    graph = coo_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
                       shape=(nx * ny, nx * ny)).tocsr()
    cs, ct = cell(s), cell(t)
    d = dijkstra(graph, directed=False, indices=int(index[cs]))[index[ct]]
    return float(d + math.dist(s, (xs[cs[0]], ys[cs[1]])) + math.dist(t, (xs[ct[0]], ys[ct[1]])))


def verdict_worlds() -> list[World]:
    """The 200 worlds of the reachability check."""
    rng = np.random.default_rng(9)
    worlds = list(paper_worlds(60))
    worlds += [crowded_world(rng) for _ in range(80)]
    worlds += [ring_world(rng, "target") for _ in range(35)]
    worlds += [ring_world(rng, "start") for _ in range(25)]
    return worlds


# --- properties of a path ---------------------------------------------------------------


def assert_clear(path: PlannedPath, world: World) -> None:
    s, t, obstacles, radius, margin = world
    inflated = clearance_radii(s, t, obstacles, radius, margin)
    points = path.polyline(0.01)
    gap = np.hypot(points[:, None, 0] - obstacles[None, :, 0],
                   points[:, None, 1] - obstacles[None, :, 1]) - inflated[None, :]
    assert gap.min() >= -1e-9, f"path enters an inflated disk by {-gap.min():.3g}"


def piece_directions(path: PlannedPath) -> list[tuple[np.ndarray, np.ndarray]]:
    """The unit direction at the start and at the end of every piece."""
    arcs = {arc.index: arc for arc in path.arcs}
    out = []
    for i in range(len(path.vertices) - 1):
        arc = arcs.get(i)
        if arc is None:
            v = path.vertices[i + 1] - path.vertices[i]
            u = v / np.linalg.norm(v)
            out.append((u, u))
            continue
        ends = arc.start_angle + arc.direction * np.array([0.0, arc.sweep])
        tangents = arc.direction * np.column_stack((-np.sin(ends), np.cos(ends)))
        out.append((tangents[0], tangents[1]))
    return out


def assert_smooth(path: PlannedPath) -> None:
    """Consecutive pieces meet tangentially; the arcs' ends are the vertices."""
    arcs = {arc.index: arc for arc in path.arcs}
    for i, arc in arcs.items():
        ends = arc.points(np.array([0.0, 1.0]))
        assert np.allclose(ends, path.vertices[i:i + 2], atol=1e-9)
        assert i - 1 not in arcs or arcs[i - 1].obstacle != arc.obstacle
    directions = piece_directions(path)
    for (_, out), (into, _) in itertools.pairwise(directions):
        assert np.dot(out, into) > 1.0 - 1e-9, (out, into)


# --- tests ------------------------------------------------------------------------------


def test_verdicts_agree_with_a_flood_fill_on_200_worlds():
    worlds = verdict_worlds()
    assert len(worlds) == 200
    agree, ambiguous, unreachable = 0, [], 0
    for n, world in enumerate(worlds):
        plan = plan_path(*world)
        grown, shrunk = flood_fill_reachable(world)
        if grown != shrunk:
            ambiguous.append(n)
            continue
        assert isinstance(plan, PlannedPath) == grown, (n, plan)
        agree += 1
        unreachable += isinstance(plan, Unreachable)
        if isinstance(plan, Unreachable):
            assert "enclosed" in plan.reason, plan.reason
    assert len(ambiguous) <= 6, ambiguous  # near-tangent gaps only
    assert unreachable >= 30 and agree - unreachable >= 100, (agree, unreachable)


def test_no_longer_than_a_grid_path():
    """8 worlds here; bench/bench_planning.py does 100 (results/planning.json)."""
    rng = np.random.default_rng(4)
    worlds = [*paper_worlds(5, first=300), *(crowded_world(rng) for _ in range(3))]
    checked = 0
    for world in worlds:
        plan = plan_path(*world)
        if isinstance(plan, Unreachable):
            continue
        grid = grid_path_length(world)
        assert plan.length <= grid, (plan.length, grid)
        assert plan.length >= math.dist(world[0], world[1]) - 1e-12
        checked += 1
    assert checked >= 6


def test_paths_are_clear_and_tangent_continuous():
    rng = np.random.default_rng(5)
    worlds = [*paper_worlds(20, first=100), *(crowded_world(rng) for _ in range(20))]
    planned = 0
    for world in worlds:
        plan = plan_path(*world)
        if isinstance(plan, Unreachable):
            continue
        planned += 1
        assert_clear(plan, world)
        assert_smooth(plan)
        assert np.array_equal(plan.vertices[0], world[0])
        assert np.array_equal(plan.vertices[-1], world[1])
        assert math.isclose(plan.length, plan.piece_lengths().sum(), rel_tol=1e-12)
        line = plan.polyline(0.1)
        cuts = sum(math.ceil(arc.length / 0.1) - 1 for arc in plan.arcs)
        assert len(line) == len(plan.vertices) + cuts  # each arc in chords of <= 0.1
        chords = np.hypot(*np.diff(line, axis=0).T).sum()
        assert plan.length - 1e-3 <= chords <= plan.length + 1e-9
    assert planned >= 30


def test_single_disk_exact_length():
    # Tangents from (0, 0) and (10, 0) to the circle of radius 2 at (5, 0), and its arc.
    plan = plan_path((0.0, 0.0), (10.0, 0.0), np.array([[5.0, 0.5, 1.0]]), 0.75, 0.25)
    assert isinstance(plan, PlannedPath)
    d = math.hypot(5.0, 0.5)
    exact = 2.0 * math.sqrt(d * d - 4.0) + 2.0 * (math.pi - 2.0 * math.acos(2.0 / d)
                                                  - 2.0 * math.atan2(0.5, 5.0))
    assert math.isclose(plan.length, exact, rel_tol=1e-12)
    assert len(plan.arcs) == 1 and plan.arcs[0].direction == 1  # below, counter-clockwise
    assert plan.arcs[0].obstacle == 0


def test_straight_when_nothing_is_in_the_way():
    plan = plan_path((0.0, 0.0), (3.0, 4.0), np.array([[0.0, 10.0, 1.0]]), 1.0)
    assert isinstance(plan, PlannedPath)
    assert plan.length == 5.0 and plan.arcs == ()
    assert np.array_equal(plan.vertices, [[0.0, 0.0], [3.0, 4.0]])
    samples = plan.sample(2.0)
    assert np.allclose(samples, [[1.2, 1.6], [2.4, 3.2], [3.0, 4.0]])


def test_sample_spacing_follows_the_arcs():
    world = next(paper_worlds(1))
    plan = plan_path(*world)
    assert isinstance(plan, PlannedPath) and plan.arcs
    samples = plan.sample(0.5)
    assert len(samples) == math.ceil(plan.length / 0.5)
    assert np.array_equal(samples[-1], world[1])
    # along an arc the chord is shorter than 0.5; nowhere longer
    steps = np.hypot(*np.diff(np.vstack((world[0], samples)), axis=0).T)
    assert steps.max() <= 0.5 + 1e-9 and np.median(steps) > 0.5 - 1e-6
    fine = plan.sample(1e-3)
    assert abs(np.hypot(*np.diff(np.vstack((world[0], fine)), axis=0).T).sum()
               - plan.length) < 1e-5


def test_enclosed_target_is_unreachable_with_the_ring_named():
    ring = [(10.0 + 4.0 * math.cos(a), 10.0 + 4.0 * math.sin(a), 1.0)
            for a in np.linspace(0.0, 2.0 * math.pi, 12, endpoint=False)]
    obstacles = np.array([(30.0, 30.0, 1.0), *ring])
    plan = plan_path((0.0, 0.0), (10.0, 10.0), obstacles, 0.3)
    assert isinstance(plan, Unreachable)
    names = ", ".join(str(k) for k in range(1, 13))
    assert plan.reason == (f"the target is enclosed: no way between obstacles {names} "
                           "for a disk of radius 0.3")
    back = plan_path((10.0, 10.0), (0.0, 0.0), obstacles, 0.3)
    assert isinstance(back, Unreachable) and back.reason.startswith("the start is enclosed")
    # the gaps are 0.07 m wide: a disk of radius 0.03 passes
    assert isinstance(plan_path((0.0, 0.0), (10.0, 10.0), obstacles, 0.03), PlannedPath)


@pytest.mark.parametrize("which", ["start", "target"])
def test_within_an_obstacle_is_unreachable(which):
    obstacles = np.array([[5.0, 5.0, 1.0], [0.0, 1.5, 1.0]])
    inside, outside = (0.0, 0.0), (9.0, 9.0)
    ends = (inside, outside) if which == "start" else (outside, inside)
    plan = plan_path(*ends, obstacles, 0.7)
    assert isinstance(plan, Unreachable)
    assert plan.reason.startswith(f"the {which} is within obstacles[1] (clearance -0.2")


def test_margin_shrinks_where_the_robot_stands():
    """A robot stalled 0.1 m from an obstacle, inside the 0.5 m margin, can still plan."""
    obstacles = np.array([[0.0, 0.0, 1.0], [20.0, 0.0, 1.0]])
    start, target = (0.0, 2.1), (0.0, -8.0)
    radii = clearance_radii(start, target, obstacles, 1.0, 0.5)
    assert radii[0] == pytest.approx(2.1) and radii[1] == 2.5
    plan = plan_path(start, target, obstacles, 1.0, 0.5)
    assert isinstance(plan, PlannedPath)
    world = (np.array(start), np.array(target), obstacles, 1.0, 0.5)
    assert_clear(plan, world)
    assert_smooth(plan)
    # it goes round the disk at the clearance the start has (after a tangent of ~1e-4 m
    # from the start, which is 1e-9 m outside that circle)
    assert plan.arcs[0].radius == pytest.approx(2.1) and plan.arcs[0].index == 1
    assert math.dist(*plan.vertices[:2]) < 1e-3


def test_stalled_in_the_corner_of_two_margins():
    """Inside the margin bands of two obstacles at once: the start is at the corner where
    both reduced circles cross, and the path leaves along the free side."""
    obstacles = np.array([[0.0, 0.0, 1.0], [3.0, 0.0, 1.0]])
    start = (1.5, math.sqrt(2.2**2 - 1.5**2))  # 2.2 m from both centres
    target = (-4.0, -2.5)
    world = (np.array(start), np.array(target), obstacles, 1.0, 0.5)
    radii = clearance_radii(*world)
    assert radii == pytest.approx([2.2, 2.2], abs=1e-8)
    plan = plan_path(*world)
    assert isinstance(plan, PlannedPath)
    assert_clear(plan, world)
    assert_smooth(plan)
    assert [a.obstacle for a in plan.arcs] == [0]
    assert plan.length <= grid_path_length(world, 0.01)


def test_overlapping_disks_split_the_arcs():
    """Two overlapping disks: the path hugs their union, not the covered lens."""
    obstacles = np.array([[0.0, 0.0, 1.0], [1.5, 0.0, 1.0]])
    plan = plan_path((-5.0, 0.2), (6.5, 0.2), obstacles, 0.5)
    assert isinstance(plan, PlannedPath)
    world = (np.array([-5.0, 0.2]), np.array([6.5, 0.2]), obstacles, 0.5, 0.0)
    assert_clear(plan, world)
    assert_smooth(plan)
    assert [a.obstacle for a in plan.arcs] == [0, 1]  # round one, bridge, round the other
    grid = grid_path_length(world, 0.01)
    assert grid * 0.92 < plan.length <= grid  # 8 directions: at most 8% longer


@pytest.mark.parametrize(("args", "field"), [
    (((math.nan, 0.0), (1.0, 1.0), np.zeros((0, 3)), 1.0), "start"),
    (((0.0, 0.0, 0.0), (1.0, 1.0), np.zeros((0, 3)), 1.0), "start"),
    (((0.0, 0.0), (1.0, math.inf), np.zeros((0, 3)), 1.0), "target"),
    (((0.0, 0.0), (1.0, 1.0), np.zeros((2, 2)), 1.0), "obstacles"),
    (((0.0, 0.0), (1.0, 1.0), [[1.0, 2.0, 0.5], [3.0, math.nan, 1.0]], 1.0), "obstacles[1]"),
    (((0.0, 0.0), (1.0, 1.0), [[1.0, 2.0, -0.5]], 1.0), "obstacles[0]"),
    (((0.0, 0.0), (1.0, 1.0), np.zeros((0, 3)), -1.0), "radius"),
    (((0.0, 0.0), (1.0, 1.0), np.zeros((0, 3)), math.nan), "radius"),
    (((0.0, 0.0), (1.0, 1.0), np.zeros((0, 3)), 1.0, -0.1), "margin"),
    (((0.0, 0.0), "far", np.zeros((0, 3)), 1.0), "target"),
])
def test_bad_input_names_the_field(args, field):
    for function in (plan_path, clearance_radii):
        with pytest.raises(ScenarioError) as info:
            function(*args)
        assert info.value.field == field
        assert "\n" not in str(info.value)


def test_bad_spacing_names_the_field():
    plan = plan_path((0.0, 0.0), (1.0, 0.0), np.zeros((0, 3)), 1.0)
    assert isinstance(plan, PlannedPath)
    for value, call in ((0.0, plan.sample), (-1.0, plan.polyline), (math.nan, plan.sample)):
        with pytest.raises(ScenarioError, match=r"^(spacing|max_chord): "):
            call(value)


def test_redundant_and_reordered_disks_change_nothing():
    world = next(paper_worlds(1, first=7))
    s, t, obstacles, radius, margin = world
    plan = plan_path(*world)
    assert isinstance(plan, PlannedPath)
    # a copy of every disk, and a small disk inside each one, in shuffled order
    inner = obstacles.copy()
    inner[:, 2] *= 0.5
    more = np.vstack((obstacles, obstacles, inner))
    order = np.random.default_rng(0).permutation(len(more))
    again = plan_path(s, t, more[order], radius, margin)
    assert isinstance(again, PlannedPath)
    assert again.length == pytest.approx(plan.length, rel=1e-12)
    for a, b in zip(plan.arcs, again.arcs, strict=True):
        assert more[order][b.obstacle].tolist() == obstacles[a.obstacle].tolist()


@pytest.mark.parametrize(("world", "k", "gap", "angle", "reachable"), [
    (26, 14, 1e-12, 1.2092838037534581, False), (182, 3, 0.0, 3.074030697801341, True)])
def test_stalled_where_two_margin_circles_cross(world, k, gap, angle, reachable):
    """Starts found by a stress run where the reduced circles of two obstacles cross at the
    start: rounding once put it inside a covered arc (a path through a disk, out of a pocket
    that has no way out) or joined free arcs across one (a path with a cusp)."""
    s, t, obstacles, radius, _ = next(paper_worlds(1, first=world))
    start = obstacles[k, :2] + (obstacles[k, 2] + radius + gap) * np.array(
        [math.cos(angle), math.sin(angle)])
    for ends in ((start, t), (s, start)):
        world_ = (*ends, obstacles, radius, 0.5)
        plan = plan_path(*world_)
        if not reachable:
            assert isinstance(plan, Unreachable), plan
            assert not flood_fill_reachable(world_)[1]  # not even with the disks shrunk by h
            continue
        assert isinstance(plan, PlannedPath)
        assert_clear(plan, world_)
        assert_smooth(plan)
