# SPDX-License-Identifier: Apache-2.0
"""Tracking moving obstacles from the simulated lidar: clusters, the partial-view fit, the
constant-velocity filter, association, birth and death (perception.tracker)."""

from __future__ import annotations

import math
import subprocess
import sys
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.perception.lidar import Grid, Lidar
from lbcs_ros.perception.scan import HIT, LaserScan, Mounting, ScanPoints, scan_points
from lbcs_ros.perception.tracker import (
    ClusterRules,
    StaticCells,
    Tracker,
    TrackRules,
    Tracks,
    find_clusters,
)
from lbcs_ros.perception.transforms import NS, Pose2D

pytestmark = pytest.mark.ros_free

ORIGIN = Pose2D(0.0, 0.0, 0.0)
PERIOD = 0.1  # s, a 10 Hz lidar
Motion = Callable[[float], tuple[np.ndarray, np.ndarray]]  # t -> disks (q, 3), velocities


def seen(lidar: Lidar, disks: np.ndarray, t: float = 1.0, pose: Pose2D = ORIGIN,
         grid: Grid | None = None, rng: np.random.Generator | None = None,
         ranges: np.ndarray | None = None) -> tuple[LaserScan, ScanPoints]:
    """One scan of `disks` (and `grid`) at time t from a still robot, as the nodes get it."""
    if ranges is None:
        ranges = lidar.scan(pose, disks, grid, rng)
    stamp = round(t * NS)
    scan = LaserScan(lidar.angle_min, lidar.angle_increment, 0.0, lidar.range_min,
                     lidar.range_max, ranges, stamp)
    points = scan_points(scan, np.array([stamp - 1000, stamp + 1000]), np.array([pose, pose]),
                         Mounting.of(lidar.mounting))
    return scan, points


def track(motion: Motion, scans: int, lidar: Lidar, seed: int = 0,
          rules: TrackRules | None = None
          ) -> tuple[Tracker, list[Tracks], list[np.ndarray]]:
    """The tracker over `scans` scans of the moving disks; its outputs and the truths."""
    tracker, rng = Tracker(rules or TrackRules()), np.random.default_rng(seed)
    outs, truths = [], []
    for k in range(scans):
        t = k * PERIOD
        disks, velocity = motion(t)
        outs.append(tracker.scan(*seen(lidar, disks, t, rng=rng)))
        truths.append(np.column_stack((disks, velocity)))
    return tracker, outs, truths


def nearest_truth(out: Tracks, truth: np.ndarray) -> np.ndarray:
    """For each track, the row of the true disk nearest to it."""
    d = np.hypot(out.disks[:, None, 0] - truth[None, :, 0], out.disks[:, None, 1]
                 - truth[None, :, 1])
    return np.asarray(d.argmin(axis=1))


# --- clusters and disks -------------------------------------------------------------------

def test_fit_puts_the_centre_back_where_the_centroid_is_biased() -> None:
    lidar = Lidar(beams=360)
    for distance, radius in ((2.0, 0.3), (4.0, 0.3), (8.0, 0.5), (3.0, 0.15)):
        disk = np.array([[distance, 1.0, radius]])
        _, points = seen(lidar, disk)
        clusters = find_clusters(points, lidar.angle_increment, True)
        assert len(clusters.disks) == 1
        hits = points.ends[points.kind == HIT]
        centroid_error = np.hypot(*(hits.mean(axis=0) - disk[0, :2]))
        error = np.hypot(*(clusters.disks[0, :2] - disk[0, :2]))
        spacing = math.hypot(distance, 1.0) * lidar.angle_increment
        assert centroid_error > 0.6 * radius  # what the fit corrects
        assert error < spacing
        reach = np.hypot(*(hits - clusters.disks[0, :2]).T).max()
        assert clusters.disks[0, 2] >= reach + ClusterRules().margin - 1e-12
        assert clusters.fitted[0] == pytest.approx(radius, abs=spacing)


@settings(max_examples=60, deadline=None)
@given(distance=st.floats(1.5, 8.0), radius=st.floats(0.1, 0.6),
       bearing=st.floats(-math.pi, math.pi))
def test_fitted_centre_within_a_beam_spacing(distance: float, radius: float,
                                             bearing: float) -> None:
    lidar = Lidar(beams=360)
    disk = np.array([[distance * math.cos(bearing), distance * math.sin(bearing), radius]])
    _, points = seen(lidar, disk)
    hits = points.ends[points.kind == HIT]
    clusters = find_clusters(points, lidar.angle_increment, True)
    if len(hits) < ClusterRules().min_points:
        assert len(clusters.disks) == 0
        return
    assert len(clusters.disks) == 1  # also across the circle's seam at -pi
    assert np.hypot(*(clusters.disks[0, :2] - disk[0, :2])) < distance * lidar.angle_increment
    assert (np.hypot(*(hits - clusters.disks[0, :2]).T) <= clusters.disks[0, 2]).all()


def test_known_radius_is_used() -> None:
    lidar = Lidar(beams=360, noise_std=0.02)
    disk = np.array([[4.0, -2.0, 0.25]])
    _, points = seen(lidar, disk, rng=np.random.default_rng(3))
    clusters = find_clusters(points, lidar.angle_increment, True,
                             ClusterRules(known_radius=0.25))
    assert clusters.fitted[0] == 0.25
    assert np.hypot(*(clusters.disks[0, :2] - disk[0, :2])) < 0.05


def test_near_disks_are_two_clusters_and_labels_name_their_rows() -> None:
    lidar = Lidar(beams=360)
    disks = np.array([[3.0, 0.0, 0.3], [3.0, 0.9, 0.3]])  # 0.3 m apart at the surfaces
    _, points = seen(lidar, disks)
    clusters = find_clusters(points, lidar.angle_increment, True)
    assert len(clusters.disks) == 2
    for row in range(2):
        beams = clusters.labels == row
        assert beams.sum() >= 3 and (points.kind[beams] == HIT).all()


def room(pillar: bool) -> Grid:
    """A 10 x 10 m room of 0.05 m cells centred on the origin, walls one cell thick, and a
    0.2 m square pillar at (2, -2) the tracker must not take for an obstacle."""
    blocked = np.zeros((200, 200), dtype=bool)
    blocked[0], blocked[-1], blocked[:, 0], blocked[:, -1] = True, True, True, True
    if pillar:
        blocked[56:60, 140:144] = True
    return Grid(blocked, 0.05, (-5.0, -5.0, 0.0))


def test_the_maps_cells_are_left_out_when_given() -> None:
    lidar = Lidar(beams=360, noise_std=0.02)
    grid = room(pillar=True)
    # one disk in the open, one 0.1 m in front of the east wall
    disks = np.array([[-2.0, 1.5, 0.3], [4.55, 0.0, 0.3]])
    _, points = seen(lidar, disks, grid=grid, rng=np.random.default_rng(1))
    everything = find_clusters(points, lidar.angle_increment, True, ClusterRules(max_radius=50))
    assert len(everything.disks) > 2  # walls and the pillar
    static = StaticCells(grid.blocked, grid.resolution, (-5.0, -5.0))
    clusters = find_clusters(points, lidar.angle_increment, True, static=static)
    assert len(clusters.disks) == 2
    error = np.hypot(clusters.disks[:, None, 0] - disks[None, :, 0],
                     clusters.disks[:, None, 1] - disks[None, :, 1]).min(axis=0)
    assert (error < 0.1).all()


def test_nan_and_inf_readings_never_reach_the_filter() -> None:
    lidar = Lidar(beams=360)
    disk = np.array([[3.0, 0.0, 0.4]])
    ranges = lidar.scan(ORIGIN, disk)
    on_disk = np.flatnonzero(np.isfinite(ranges))
    broken = ranges.copy()
    broken[on_disk[2]] = math.nan
    broken[on_disk[4]] = -math.inf
    broken[on_disk[6]] = 1e9  # beyond range_max: INVALID
    broken[:: 7] = np.where(np.isfinite(broken[:: 7]), broken[:: 7], math.nan)
    tracker = Tracker(TrackRules(confirm_hits=1))
    scan, points = seen(lidar, disk, ranges=broken)
    clusters = find_clusters(points, lidar.angle_increment, True)
    assert len(clusters.disks) == 1 and np.isfinite(clusters.disks).all()  # not split
    out = tracker.scan(scan, points)
    assert np.isfinite(out.disks).all() and np.isfinite(out.covariance).all()
    nothing = np.full(360, math.nan)
    nothing[::2] = math.inf
    scan, points = seen(lidar, disk, t=1.1, ranges=nothing)
    assert len(find_clusters(points, lidar.angle_increment, True).disks) == 0
    assert np.isfinite(tracker.scan(scan, points).disks).all()


# --- tracks ---------------------------------------------------------------------------------

def straight(t: float) -> tuple[np.ndarray, np.ndarray]:
    v = np.array([0.5, 0.2])
    return np.array([[3.0 + v[0] * t, -1.0 + v[1] * t, 0.3]]), v[None]


def turning(t: float) -> tuple[np.ndarray, np.ndarray]:
    """0.5 m/s on a circle of radius 2 m about (2, 0): 0.125 m/s^2 of turn."""
    a = 0.25 * t
    return (np.array([[2.0 + 2.0 * math.cos(a), 2.0 * math.sin(a), 0.3]]),
            0.5 * np.array([[-math.sin(a), math.cos(a)]]))


def still(t: float) -> tuple[np.ndarray, np.ndarray]:
    return np.array([[3.0, 1.0, 0.3]]), np.zeros((1, 2))


# the velocity error bound 20 scans (2 s) after the first sight, noise 0.01-0.03 m
VELOCITY_BOUND = {"straight": 0.15, "turning": 0.2, "still": 0.15}


@pytest.mark.parametrize("noise", [0.01, 0.02, 0.03])
@pytest.mark.parametrize("motion", [straight, turning, still], ids=lambda m: m.__name__)
def test_velocity_error_within_its_bound_after_20_scans(motion: Motion, noise: float) -> None:
    for seed in range(3):
        tracker, outs, truths = track(motion, 40, Lidar(beams=360, noise_std=noise), seed)
        assert tracker.next_id == 1  # one track all along
        for out, truth in zip(outs[20:], truths[20:], strict=True):
            assert list(out.ids) == [0]
            assert np.hypot(*(out.disks[0, 3:] - truth[0, 3:])) < VELOCITY_BOUND[
                motion.__name__]
            assert np.hypot(*(out.disks[0, :2] - truth[0, :2])) < 0.1
            assert out.disks[0, 2] >= truth[0, 2]


def test_a_still_disk_has_a_velocity_near_zero_and_a_shrinking_covariance() -> None:
    _, outs, _ = track(still, 60, Lidar(beams=360, noise_std=0.02), seed=5)
    speeds = np.array([np.hypot(*o.disks[0, 3:]) for o in outs[2:]])
    assert speeds[-20:].max() < 0.05
    var = np.array([o.covariance[0, 2, 2] for o in outs[2:]])
    assert var[-1] < 0.5 * var[0]
    assert (speeds[-20:] < 3.0 * np.sqrt(var[-20:])).all()  # the covariance is not smug


def crossing(t: float) -> tuple[np.ndarray, np.ndarray]:
    """Two disks crossing the point (4, 0) 1.5 s apart (closest 0.6 m centre to centre at
    t = 2.75 s, 0.3 m between the surfaces, side by side as the robot sees them), and two
    passing each other head-on on lanes 1.2 m apart (at t = 4.17 s); none hides another
    before t = 4.5 s."""
    va, vb = np.array([0.3, 0.4]), np.array([-0.3, 0.4])
    vc, vd = np.array([0.6, 0.0]), np.array([-0.6, 0.0])
    a = np.array([4.0, 0.0]) + va * (t - 2.0)
    b = np.array([4.0, 0.0]) + vb * (t - 3.5)
    c = np.array([-6.0, -0.6]) + vc * t
    d = np.array([-1.0, 0.6]) + vd * t
    disks = np.column_stack((np.array([a, b, c, d]), np.full(4, 0.15)))
    return disks, np.array([va, vb, vc, vd])


def test_crossing_disks_keep_their_ids() -> None:
    for seed in range(3):
        tracker, outs, truths = track(crossing, 45, Lidar(beams=360, noise_std=0.02), seed)
        assert tracker.next_id == 4
        owner: dict[int, int] = {}
        # the far one (b, 5.2 m away) has 3 returns from the fourth scan on
        for out, truth in zip(outs[5:], truths[5:], strict=True):
            assert len(out) == 4
            for i, row in zip(out.ids, nearest_truth(out, truth), strict=True):
                assert owner.setdefault(int(i), int(row)) == row


def test_a_disk_is_born_when_it_enters_the_view_and_dies_when_it_leaves() -> None:
    lidar = Lidar(beams=180, field_of_view=math.pi)  # the half plane x > 0

    def across(t: float) -> tuple[np.ndarray, np.ndarray]:
        """One disk leaving the view (to x < 0), one entering it (from x < 0)."""
        v = np.array([[-1.0, 0.0], [1.0, 0.0]])
        return np.array([[2.0 - t, 2.0, 0.2], [-3.0 + t, -2.0, 0.2]]), v

    rules, least = TrackRules(), ClusterRules().min_points
    tracker, outs, truths = track(across, 70, lidar, rules=rules)
    hits = np.array([[np.isfinite(lidar.true_ranges(ORIGIN, t[[row], :3])).sum()
                      for row in (0, 1)] for t in truths])
    last_seen = int(np.flatnonzero(hits[:, 0] >= least).max())
    first_seen = int(np.flatnonzero(hits[:, 1] >= least).min())
    ids = [set(o.ids.tolist()) for o in outs]
    assert ids[rules.confirm_hits - 1] == {0} and ids[rules.confirm_hits - 2] == set()
    assert 0 in ids[last_seen + rules.max_misses]  # coasting
    assert 0 not in set().union(*ids[last_seen + rules.max_misses + 1:])
    born = min(k for k, s in enumerate(ids) if s - {0})
    assert first_seen + rules.confirm_hits - 1 <= born <= first_seen + rules.confirm_hits + 2
    assert ids[-1] == {1} and tracker.next_id == 2  # one id each, none born again


@settings(max_examples=40, deadline=None)
@given(vx=st.floats(-1.0, 1.0), vy=st.floats(-1.0, 1.0), seed=st.integers(0, 2 ** 16))
def test_filter_alone_finds_any_constant_velocity(vx: float, vy: float, seed: int) -> None:
    """Centres measured with N(0, 0.03^2) noise, 10 Hz: after 40 scans the velocity is within
    0.25 m/s (1.5 times the filter's own steady-state standard deviation per axis, 0.165
    m/s with its default q and sigma; the 0.03 m noise is below its sigma of 0.05 m), one id
    all along, and the covariance stays symmetric positive definite."""
    rng, tracker = np.random.default_rng(seed), Tracker()
    for k in range(40):
        t = k * PERIOD
        centre = np.array([1.0 + vx * t, -2.0 + vy * t]) + rng.normal(0.0, 0.03, 2)
        out = tracker.update(t, np.array([[*centre, 0.3]]))
        if k >= 2:
            assert list(out.ids) == [0]
            cov = out.covariance[0]
            assert np.allclose(cov, cov.T) and (np.linalg.eigvalsh(cov) > 0.0).all()
    assert np.hypot(out.disks[0, 3] - vx, out.disks[0, 4] - vy) < 0.25


def test_a_tentative_track_dies_at_its_first_miss() -> None:
    tracker = Tracker()
    tracker.update(0.0, np.array([[1.0, 1.0, 0.2]]))
    tracker.update(0.1, np.array([[1.0, 1.0, 0.2]]))
    assert len(tracker.ids) == 1 and len(tracker.confirmed()) == 0
    tracker.update(0.2, np.zeros((0, 3)))
    assert len(tracker.ids) == 0


def test_a_confirmed_track_coasts_then_dies_by_misses_or_age() -> None:
    for rules, dies_after in ((TrackRules(max_misses=3), 4), (TrackRules(max_age=0.25), 3)):
        tracker = Tracker(rules)
        for k in range(3):
            tracker.update(0.1 * k, np.array([[1.0 + 0.05 * k, 1.0, 0.2]]))
        for k in range(1, 10):
            out = tracker.update(0.2 + 0.1 * k, np.zeros((0, 3)))
            if k < dies_after:
                assert list(out.ids) == [0] and out.misses[0] == k
            else:
                assert len(out) == 0
                break


def test_bad_input_is_one_line_naming_the_field() -> None:
    with pytest.raises(ScenarioError, match=r"^tracker.gap: must be > 0, got -1"):
        ClusterRules(gap=-1)
    with pytest.raises(ScenarioError, match=r"^tracker.confirm_hits: must be an integer >= 1"):
        TrackRules(confirm_hits=0)
    with pytest.raises(ScenarioError, match=r"^tracker.measurement_std: must be > 0"):
        TrackRules(measurement_std=math.nan)
    with pytest.raises(ScenarioError, match=r"^tracker.static: must be a 2-D array"):
        StaticCells(np.zeros(4, dtype=bool), 0.05)
    tracker = Tracker()
    tracker.update(1.0, np.zeros((0, 3)))
    with pytest.raises(ScenarioError, match=r"^tracker.time: went back from 1\.0+ to 0\.5"):
        tracker.update(0.5, np.zeros((0, 3)))
    with pytest.raises(ScenarioError, match=r"^tracker.disks: must be finite"):
        tracker.update(2.0, np.array([[1.0, math.nan, 0.2]]))


def test_lbcs_warm_compiles_the_tracker_kernels() -> None:
    from lbcs_ros.core import jit
    if not jit.ENABLED:
        pytest.skip("LBCS_JIT=0: nothing is compiled")
    # a process of its own: here the other tests have compiled the kernels already
    code = ("from lbcs_ros.cli.warm import warm_perception\n"
            "from lbcs_ros.perception import tracker\n"
            "warm_perception()\n"
            "print([bool(k.signatures) for k in (tracker._clusters, tracker._filter_step)])\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[True, True]"


def test_a_radius_that_grows_with_the_view_is_no_velocity() -> None:
    # a still disk at (5, 0), r 1, coming into view from the laser at the origin: its fit
    # is near + r_fit, r_fit growing 0.2 -> 1.0, so the centre moves 0.8 m away
    fits = [0.2, 0.4, 0.6, 0.8, 1.0, 1.0, 1.0, 1.0]
    z = [np.array([[4.0 + r, 0.0, r]]) for r in fits]
    seen, blind = Tracker(), Tracker()
    for k, disk in enumerate(z):
        out = seen.update(0.1 * k, disk, origin=(0.0, 0.0))
        blind_out = blind.update(0.1 * k, disk)
    assert abs(out.disks[0, 3]) < 0.3 and out.disks[0, 0] == pytest.approx(5.0, abs=0.1)
    assert blind_out.disks[0, 3] > 1.0  # without the line of sight: read as a velocity
