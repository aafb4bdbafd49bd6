# SPDX-License-Identifier: Apache-2.0
"""The plan check: which pieces of a planned path new disks block (segments and arcs)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lbcs_ros.planning.blocked import blocked_pieces, piece_distances
from lbcs_ros.planning.paths import PlannedPath, plan_path

pytestmark = pytest.mark.ros_free

RADIUS = 0.2


def detour() -> PlannedPath:
    """Around one disk: segment, arc, segment."""
    path = plan_path((0.0, 0.0), (10.0, 0.0), np.array([[5.0, 0.0, 1.0]]), RADIUS)
    assert isinstance(path, PlannedPath) and len(path.arcs) == 1
    return path


def test_the_disks_a_path_was_planned_among_do_not_block_it() -> None:
    assert blocked_pieces(detour(), np.array([[5.0, 0.0, 1.0]]), RADIUS).size == 0


def test_a_disk_on_a_segment_or_on_the_arc_blocks_that_piece() -> None:
    path = detour()
    arc = path.arcs[0]
    a, b = path.vertices[0], path.vertices[1]
    on_first = (a + b) / 2
    assert blocked_pieces(path, np.array([[*on_first, 0.1]]), RADIUS).tolist() == [0]
    mid = arc.points(np.array([0.5]))[0]
    assert blocked_pieces(path, np.array([[*mid, 0.05]]), RADIUS).tolist() == [arc.index]
    # a disk just clear of the last segment (by 1 mm), and one just not
    c, d = path.vertices[-2], path.vertices[-1]
    normal = np.array([-(d - c)[1], (d - c)[0]]) / np.hypot(*(d - c))
    clear = (c + d) / 2 + normal * (0.3 + RADIUS + 1e-3)
    assert blocked_pieces(path, np.array([[*clear, 0.3]]), RADIUS).size == 0
    assert blocked_pieces(path, np.array([[*clear, 0.3]]), RADIUS, margin=0.01).tolist() == [
        len(path.vertices) - 2]


def test_a_disk_inside_the_arc_circle_off_its_sweep_is_measured_to_the_ends() -> None:
    path = detour()
    arc = path.arcs[0]
    # the far side of the obstacle's circle, opposite the arc's middle
    mid = arc.points(np.array([0.5]))[0]
    opposite = 2 * np.asarray(arc.centre) - mid
    d = piece_distances(path, opposite[None])[arc.index, 0]
    ends = path.vertices[arc.index:arc.index + 2]
    assert d == pytest.approx(np.hypot(*(ends - opposite).T).min())


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000))
def test_distances_against_a_dense_polyline(seed: int) -> None:
    rng = np.random.default_rng(seed)
    disks = np.column_stack((rng.uniform(2, 18, (6, 2)), rng.uniform(0.5, 2.0, 6)))
    path = plan_path((0.0, 0.0), (20.0, 20.0), disks, 0.3)
    if not isinstance(path, PlannedPath):
        return
    probes = rng.uniform(-2, 22, (40, 2))
    dense = np.vstack((path.vertices[:1], path.sample(1e-3)))
    got = piece_distances(path, probes).min(axis=0)
    want = np.hypot(dense[:, None, 0] - probes[:, 0], dense[:, None, 1] - probes[:, 1]).min(0)
    assert (got <= want + 1e-9).all() and (want - got <= 6e-4).all()  # spacing / 2
    assert blocked_pieces(path, disks, 0.3).size == 0


@pytest.mark.parametrize(("disks", "radius", "field"), [
    (np.array([[1.0, 1.0, 0.0]]), RADIUS, r"obstacles\[0\]"),
    (np.array([[1.0, np.nan, 1.0]]), RADIUS, r"obstacles\[0\]"),
    (np.ones((2, 2)), RADIUS, "obstacles"),
    (np.ones((1, 3)), float("nan"), "radius"), (np.ones((1, 3)), -1.0, "radius")])
def test_bad_input_names_the_field(disks: np.ndarray, radius: float, field: str) -> None:
    from lbcs_ros.core.errors import ScenarioError
    with pytest.raises(ScenarioError, match=rf"^{field}: "):
        blocked_pieces(detour(), disks, radius)
