# SPDX-License-Identifier: Apache-2.0
"""Stamped rigid transforms (REP 105 frames), ROS-free: what tf2 does for the package.

rclpy has no tf2_ros wheel, so the nodes keep /tf and /tf_static here. A transform
"parent -> child" (a TransformStamped with header.frame_id = parent, child_frame_id = child)
maps coordinates in the child frame to the parent frame: p_parent = T * p_child.

- `Pose2D`: a planar transform (x, y, yaw); compose, inverse, apply, and `interpolate`
  (position linear, yaw along the shortest angle).
- `Transform3D`: what /tf carries (translation, unit quaternion x, y, z, w); compose,
  inverse, slerp, and `planar` (its 2x2 + offset action on the z = 0 plane).
- `TransformBuffer`: a tf tree of stamped transforms by time (each child has one parent),
  looked up between any two frames at a stamp, each edge interpolated between the two
  stamps around it; static edges hold at every time. Stamps are integer nanoseconds.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.core.frames import quaternion_to_yaw, yaw_to_quaternion
from lbcs_ros.core.potentials import FloatArray
from lbcs_ros.core.switching import wrap

NS = 1_000_000_000


class TransformError(ScenarioError):
    """A lookup the buffer cannot answer: ``map -> odom: ...`` in one line."""


class Pose2D(NamedTuple):
    """A planar rigid transform: rotation by `yaw`, then translation by (x, y)."""

    x: float
    y: float
    yaw: float

    def compose(self, other: Pose2D) -> Pose2D:
        """self * other: `other` expressed in the frame `self` maps into."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return Pose2D(self.x + c * other.x - s * other.y, self.y + s * other.x + c * other.y,
                      wrap(self.yaw + other.yaw))

    def inverse(self) -> Pose2D:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return Pose2D(-c * self.x - s * self.y, s * self.x - c * self.y, wrap(-self.yaw))

    def apply(self, points: FloatArray) -> FloatArray:
        """(k, 2) points of the child frame in the parent frame."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        p = np.asarray(points, dtype=float)
        return np.column_stack((self.x + c * p[:, 0] - s * p[:, 1],
                                self.y + s * p[:, 0] + c * p[:, 1]))

    def to_3d(self) -> Transform3D:
        return Transform3D((self.x, self.y, 0.0), yaw_to_quaternion(self.yaw))


def interpolate(a: Pose2D, b: Pose2D, fraction: float) -> Pose2D:
    """The pose `fraction` of the way from a (0) to b (1): position linear, yaw by the
    shortest angle (a turn of pi goes the positive way: wrap is into (-pi, pi])."""
    turn = wrap(b.yaw - a.yaw)
    return Pose2D(a.x + fraction * (b.x - a.x), a.y + fraction * (b.y - a.y),
                  wrap(a.yaw + fraction * turn))


Quaternion = tuple[float, float, float, float]


def _qmul(p: Quaternion, q: Quaternion) -> Quaternion:
    """Hamilton product p q, (x, y, z, w) order."""
    px, py, pz, pw = p
    qx, qy, qz, qw = q
    return (pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
            pw * qw - px * qx - py * qy - pz * qz)


def _rotation_matrix(q: Quaternion) -> FloatArray:
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def unit_quaternion(q: Quaternion, name: str = "rotation") -> Quaternion:
    """`q` normalised; a zero or non-finite quaternion is refused with its field name."""
    n = math.sqrt(sum(c * c for c in q))
    if not math.isfinite(n) or n < 1e-9:
        raise ScenarioError(name, f"must be a nonzero finite quaternion, got {list(q)}")
    x, y, z, w = (c / n for c in q)
    return x, y, z, w


@dataclass(frozen=True)
class Transform3D:
    """translation (x, y, z) and unit quaternion rotation (x, y, z, w), as in /tf."""

    translation: tuple[float, float, float]
    rotation: Quaternion

    def compose(self, other: Transform3D) -> Transform3D:
        moved = _rotation_matrix(self.rotation) @ np.asarray(other.translation, dtype=float)
        t = tuple(float(a + b) for a, b in zip(self.translation, moved, strict=True))
        return Transform3D((t[0], t[1], t[2]), unit_quaternion(_qmul(self.rotation,
                                                                     other.rotation)))

    def inverse(self) -> Transform3D:
        x, y, z, w = self.rotation
        conj = (-x, -y, -z, w)
        t = -(_rotation_matrix(conj) @ np.asarray(self.translation, dtype=float))
        return Transform3D((float(t[0]), float(t[1]), float(t[2])), conj)

    def yaw(self) -> float:
        return float(quaternion_to_yaw(*self.rotation))

    def to_2d(self) -> Pose2D:
        """The planar part: translation x, y and the yaw of the rotation."""
        return Pose2D(self.translation[0], self.translation[1], self.yaw())

    def planar(self) -> tuple[FloatArray, FloatArray]:
        """(A, b): the xy-projection of the image of a point (u, v, 0) is A (u, v) + b.

        For a laser mounted upright A is the rotation by its yaw; mounted upside down (roll
        pi) it is a reflection, and the scan's angles run the other way in base_link.
        """
        m = _rotation_matrix(self.rotation)
        return m[:2, :2].copy(), np.array(self.translation[:2], dtype=float)


def slerp(a: Transform3D, b: Transform3D, fraction: float) -> Transform3D:
    """Translation linear, rotation by spherical linear interpolation (the shorter way)."""
    qa, qb = np.asarray(a.rotation), np.asarray(b.rotation)
    dot = float(qa @ qb)
    if dot < 0.0:
        qb, dot = -qb, -dot
    if dot > 1.0 - 1e-12:
        q = qa + fraction * (qb - qa)
    else:
        theta = math.acos(min(1.0, dot))
        q = (math.sin((1.0 - fraction) * theta) * qa + math.sin(fraction * theta) * qb) \
            / math.sin(theta)
    t = tuple(float(x + fraction * (y - x)) for x, y in zip(a.translation, b.translation,
                                                              strict=True))
    return Transform3D((t[0], t[1], t[2]), unit_quaternion((float(q[0]), float(q[1]),
                                                            float(q[2]), float(q[3]))))


@dataclass
class _Edge:
    parent: str
    static: bool
    stamps: list[int] = field(default_factory=list)
    transforms: list[Transform3D] = field(default_factory=list)


class TransformBuffer:
    """A tf tree by time: `set` edges parent -> child, `lookup` between any two frames.

    Dynamic edges keep `cache_ns` of history behind their newest stamp (tf2: 10 s) and are
    interpolated between the two stamps around the one asked for (`slerp`); a stamp before
    the oldest or after the newest is refused (tf2's extrapolation error), except that a
    stamp of None asks for the latest time at which every edge of the chain is known
    (tf2's time 0). A static edge holds at every stamp. A child that changes parent is
    refused, as tf2 warns and ignores it.
    """

    def __init__(self, cache_ns: int = 10 * NS) -> None:
        self.cache_ns = int(cache_ns)
        self.edges: dict[str, _Edge] = {}

    def set(self, parent: str, child: str, stamp_ns: int, transform: Transform3D | Pose2D,
            static: bool = False) -> None:
        if not parent or not child or parent == child:
            raise TransformError(f"{parent} -> {child}", "needs two different frame names")
        t = transform.to_3d() if isinstance(transform, Pose2D) else transform
        t = Transform3D(t.translation, unit_quaternion(t.rotation, f"{parent} -> {child}"))
        edge = self.edges.get(child)
        if edge is not None and edge.parent != parent:
            raise TransformError(f"{parent} -> {child}",
                                 f"{child} already has parent {edge.parent}")
        if edge is None or edge.static != static:
            edge = self.edges[child] = _Edge(parent, static)
        if static:
            edge.stamps, edge.transforms = [int(stamp_ns)], [t]
            return
        i = bisect.bisect_left(edge.stamps, int(stamp_ns))
        if i < len(edge.stamps) and edge.stamps[i] == int(stamp_ns):
            edge.transforms[i] = t  # the same stamp again replaces it
        else:
            edge.stamps.insert(i, int(stamp_ns))
            edge.transforms.insert(i, t)
        drop = bisect.bisect_left(edge.stamps, edge.stamps[-1] - self.cache_ns)
        if drop:
            del edge.stamps[:drop], edge.transforms[:drop]

    def _chain(self, frame: str) -> list[str]:
        """frame, its parent, ..., the root."""
        chain = [frame]
        while chain[-1] in self.edges:
            chain.append(self.edges[chain[-1]].parent)
            if len(chain) > len(self.edges) + 1:
                raise TransformError(frame, "the tf tree has a loop")
        return chain

    def _path(self, target: str, source: str) -> tuple[list[str], list[str]]:
        """The frames from source up to the common ancestor, and from target up to it."""
        up_s, up_t = self._chain(source), self._chain(target)
        common = next((f for f in up_s if f in set(up_t)), None)
        if common is None:
            raise TransformError(f"{target} -> {source}",
                                 "the frames are not connected by the transforms received")
        return up_s[:up_s.index(common)], up_t[:up_t.index(common)]

    def _edge_at(self, child: str, stamp_ns: int) -> Transform3D:
        edge = self.edges[child]
        if edge.static:
            return edge.transforms[0]
        stamps = edge.stamps
        if stamp_ns < stamps[0] or stamp_ns > stamps[-1]:
            raise TransformError(
                f"{edge.parent} -> {child}",
                f"no transform at {stamp_ns / NS:.9f} s (known from {stamps[0] / NS:.9f} "
                f"to {stamps[-1] / NS:.9f} s; tf2 does not extrapolate)")
        i = bisect.bisect_left(stamps, stamp_ns)
        if stamps[i] == stamp_ns:
            return edge.transforms[i]
        f = (stamp_ns - stamps[i - 1]) / (stamps[i] - stamps[i - 1])
        return slerp(edge.transforms[i - 1], edge.transforms[i], f)

    def latest_common(self, target: str, source: str) -> int:
        """The newest stamp at which every dynamic edge between the frames is known."""
        up, down = self._path(target, source)
        newest = [self.edges[c].stamps[-1] for c in up + down if not self.edges[c].static]
        return min(newest) if newest else 0

    def lookup(self, target: str, source: str, stamp_ns: int | None) -> Transform3D:
        """The transform target -> source at `stamp_ns`: p_target = T * p_source."""
        up, down = self._path(target, source)
        at = self.latest_common(target, source) if stamp_ns is None else int(stamp_ns)
        to_common = Transform3D((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
        for child in reversed(up):  # common -> ... -> source
            to_common = to_common.compose(self._edge_at(child, at))
        target_in_common = Transform3D((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
        for child in reversed(down):
            target_in_common = target_in_common.compose(self._edge_at(child, at))
        return target_in_common.inverse().compose(to_common)

    def lookup_2d(self, target: str, source: str, stamp_ns: int | None) -> Pose2D:
        return self.lookup(target, source, stamp_ns).to_2d()
