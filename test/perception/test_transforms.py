# SPDX-License-Identifier: Apache-2.0
"""Stamped transforms: composition, inverses, interpolation and the tf tree's lookups."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.core.frames import yaw_to_quaternion
from lbcs_ros.perception.transforms import (
    NS,
    Pose2D,
    Transform3D,
    TransformBuffer,
    TransformError,
    interpolate,
    slerp,
    unit_quaternion,
)

pytestmark = pytest.mark.ros_free

coord = st.floats(-100.0, 100.0)
angle = st.floats(-math.pi, math.pi)
poses = st.builds(Pose2D, coord, coord, angle)
quats = st.tuples(*[st.floats(-1.0, 1.0)] * 4).filter(
    lambda q: sum(c * c for c in q) > 1e-2).map(unit_quaternion)
transforms = st.builds(Transform3D, st.tuples(coord, coord, coord), quats)


def angle_gap(a: float, b: float) -> float:
    return abs(math.remainder(a - b, 2.0 * math.pi))


def close3(a: Transform3D, b: Transform3D, tol: float = 1e-9) -> bool:
    qa, qb = np.asarray(a.rotation), np.asarray(b.rotation)
    same_rotation = min(np.abs(qa - qb).max(), np.abs(qa + qb).max()) < tol
    return bool(np.allclose(a.translation, b.translation, atol=tol * 100) and same_rotation)


@settings(deadline=None)
@given(poses)
def test_pose_composed_with_its_inverse_is_the_identity(p: Pose2D) -> None:
    for q in (p.compose(p.inverse()), p.inverse().compose(p)):
        assert abs(q.x) < 1e-9 and abs(q.y) < 1e-9 and angle_gap(q.yaw, 0.0) < 1e-12


@settings(deadline=None)
@given(poses, poses, st.tuples(coord, coord))
def test_compose_applies_like_the_two_in_turn(a: Pose2D, b: Pose2D, point: tuple) -> None:
    p = np.array([point])
    np.testing.assert_allclose(a.compose(b).apply(p), a.apply(b.apply(p)), atol=1e-9)


def test_known_composition() -> None:
    # base_link at (1, 2) facing +y; a laser 0.5 m ahead of it sees a point 1 m ahead
    base, laser = Pose2D(1.0, 2.0, math.pi / 2), Pose2D(0.5, 0.0, 0.0)
    np.testing.assert_allclose(base.compose(laser).apply(np.array([[1.0, 0.0]])),
                               [[1.0, 3.5]], atol=1e-12)


@settings(deadline=None)
@given(transforms)
def test_transform3d_composed_with_its_inverse_is_the_identity(t: Transform3D) -> None:
    identity = Transform3D((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    assert close3(t.compose(t.inverse()), identity, 1e-9)
    assert close3(t.inverse().compose(t), identity, 1e-9)


@settings(deadline=None)
@given(poses, poses)
def test_3d_composition_of_planar_transforms_is_the_planar_one(a: Pose2D, b: Pose2D) -> None:
    c = a.to_3d().compose(b.to_3d()).to_2d()
    d = a.compose(b)
    assert math.isclose(c.x, d.x, abs_tol=1e-9) and math.isclose(c.y, d.y, abs_tol=1e-9)
    assert angle_gap(c.yaw, d.yaw) < 1e-9


@settings(deadline=None)
@given(poses, poses)
def test_interpolation_endpoints_and_shortest_turn(a: Pose2D, b: Pose2D) -> None:
    start, end = interpolate(a, b, 0.0), interpolate(a, b, 1.0)
    assert math.isclose(start.x, a.x) and angle_gap(start.yaw, a.yaw) < 1e-12
    assert math.isclose(end.y, b.y, abs_tol=1e-12) and angle_gap(end.yaw, b.yaw) < 1e-9
    mid = interpolate(a, b, 0.5)
    assert angle_gap(mid.yaw, a.yaw) <= math.pi / 2 + 1e-9  # never the long way round


def test_interpolation_crosses_pi_the_short_way() -> None:
    mid = interpolate(Pose2D(0, 0, math.pi - 0.1), Pose2D(2, 0, -math.pi + 0.1), 0.5)
    assert mid.x == 1.0 and angle_gap(mid.yaw, math.pi) < 1e-12


@settings(deadline=None)
@given(transforms, transforms)
def test_slerp_endpoints(a: Transform3D, b: Transform3D) -> None:
    assert close3(slerp(a, b, 0.0), a, 1e-7) and close3(slerp(a, b, 1.0), b, 1e-7)


def test_slerp_of_yaws_is_the_planar_interpolation() -> None:
    a, b = Pose2D(0, 0, 0.3), Pose2D(4, -2, 2.9)
    for f in (0.1, 0.5, 0.8):
        got, want = slerp(a.to_3d(), b.to_3d(), f).to_2d(), interpolate(a, b, f)
        assert angle_gap(got.yaw, want.yaw) < 1e-12
        assert math.isclose(got.x, want.x) and math.isclose(got.y, want.y)


def test_planar_of_an_upside_down_laser_is_a_reflection() -> None:
    # roll pi: the laser's +y axis points to base_link's -y
    flipped = Transform3D((0.1, 0.0, 0.3), (1.0, 0.0, 0.0, 0.0))
    linear, offset = flipped.planar()
    np.testing.assert_allclose(linear @ [0.0, 1.0] + offset, [0.1, -1.0], atol=1e-12)


def robot_tree() -> TransformBuffer:
    """map -> odom (moving), odom -> base_link (moving), base_link -> laser (static)."""
    tf = TransformBuffer()
    tf.set("map", "odom", 0, Pose2D(1.0, 0.0, 0.0))
    tf.set("map", "odom", 2 * NS, Pose2D(1.0, 2.0, math.pi / 2))
    for k in range(5):
        tf.set("odom", "base_link", k * NS // 2, Pose2D(0.5 * k, 0.0, 0.0))
    tf.set("base_link", "laser", 0, Pose2D(0.2, 0.0, math.pi), static=True)
    return tf


def test_lookup_through_the_tree_at_a_stamp() -> None:
    tf = robot_tree()
    # at 1 s: map -> odom halfway, (1, 1, pi/4); odom -> base_link (1, 0, 0)
    got = tf.lookup_2d("map", "laser", NS)
    want = Pose2D(1.0, 1.0, math.pi / 4).compose(Pose2D(1.0, 0.0, 0.0)).compose(
        Pose2D(0.2, 0.0, math.pi))
    assert math.isclose(got.x, want.x) and math.isclose(got.y, want.y)
    assert angle_gap(got.yaw, want.yaw) < 1e-12
    back = tf.lookup_2d("laser", "map", NS).compose(got)
    assert abs(back.x) < 1e-12 and abs(back.y) < 1e-12 and angle_gap(back.yaw, 0.0) < 1e-12


def test_lookup_between_siblings_and_the_latest_time() -> None:
    tf = robot_tree()
    assert tf.latest_common("map", "base_link") == 2 * NS
    latest = tf.lookup_2d("odom", "laser", None)
    assert math.isclose(latest.x, 2.2) and angle_gap(latest.yaw, math.pi) < 1e-12


def test_extrapolation_and_unconnected_frames_are_refused() -> None:
    tf = robot_tree()
    with pytest.raises(TransformError, match=r"^odom -> base_link: no transform at 2\.5"):
        tf.lookup("odom", "base_link", 5 * NS // 2)
    with pytest.raises(TransformError, match="not connected"):
        tf.lookup("map", "camera", 0)
    with pytest.raises(TransformError, match="already has parent odom"):
        tf.set("map", "base_link", 0, Pose2D(0, 0, 0))


def test_history_is_kept_for_cache_ns() -> None:
    tf = TransformBuffer(cache_ns=NS)
    for k in range(5):
        tf.set("odom", "base_link", k * NS, Pose2D(k, 0.0, 0.0))
    assert tf.edges["base_link"].stamps == [3 * NS, 4 * NS]
    tf.set("odom", "base_link", 4 * NS, Pose2D(9.0, 0.0, 0.0))  # the same stamp replaces
    assert tf.lookup_2d("odom", "base_link", 4 * NS).x == 9.0


def test_a_zero_quaternion_is_refused_by_name() -> None:
    with pytest.raises(ScenarioError, match=r"^map -> odom: must be a nonzero"):
        TransformBuffer().set("map", "odom", 0, Transform3D((0, 0, 0), (0, 0, 0, 0)))


def test_yaw_round_trip_reuses_core_frames() -> None:
    for yaw in (-3.0, -1.0, 0.0, 2.0, math.pi):
        t = Transform3D((0.0, 0.0, 0.0), yaw_to_quaternion(yaw))
        assert angle_gap(t.yaw(), yaw) < 1e-12


@settings(max_examples=50, deadline=None)
@given(poses, poses, st.floats(0.0, 1.0))
def test_buffer_interpolates_as_interpolate(a: Pose2D, b: Pose2D, f: float) -> None:
    assume(angle_gap(a.yaw, b.yaw) < math.pi - 1e-6)  # a half turn has two shortest ways
    tf = TransformBuffer()
    tf.set("odom", "base_link", 0, a)
    tf.set("odom", "base_link", NS, b)
    at = round(f * NS)
    got, want = tf.lookup_2d("odom", "base_link", at), interpolate(a, b, at / NS)
    assert math.isclose(got.x, want.x, abs_tol=1e-7) and angle_gap(got.yaw, want.yaw) < 1e-7
