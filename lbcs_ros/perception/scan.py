# SPDX-License-Identifier: Apache-2.0
"""A laser scan (sensor_msgs/LaserScan's fields as plain values) as points in the odom frame.

Readings per REP 117 (docs/scans.md):
- a finite range in [range_min, range_max] is a return (HIT): an obstacle at that range;
- +inf: nothing within range_max (NO_RETURN): the beam is free out to its clearing range;
- -inf: something closer than range_min (TOO_CLOSE): where is unknown, so nothing is marked
  or cleared; counted;
- NaN, and a finite value outside [range_min, range_max] (the message's own rule: such
  values are to be discarded): INVALID, neither marks nor clears.

Beam i is taken at stamp + i * time_increment, at the pose interpolated (position linear,
yaw the shortest way) between the two odometry poses around that time, through the laser's
mounting on base_link (`Mounting`: an upright, tilted or upside-down laser).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.core.potentials import FloatArray
from lbcs_ros.perception.transforms import NS, Pose2D, Transform3D

HIT, NO_RETURN, TOO_CLOSE, INVALID = 0, 1, 2, 3


@dataclass(frozen=True)
class LaserScan:
    """The fields of a sensor_msgs/LaserScan that place its points; `stamp_ns` the header's."""

    angle_min: float
    angle_increment: float
    time_increment: float
    range_min: float
    range_max: float
    ranges: FloatArray
    stamp_ns: int

    def __post_init__(self) -> None:
        for name in ("angle_min", "angle_increment", "time_increment", "range_min",
                     "range_max"):
            value = getattr(self, name)
            if isinstance(value, bool) or not math.isfinite(float(value)):
                raise ScenarioError(f"scan.{name}", f"must be a finite number, got {value!r}")
        if self.range_min < 0.0:
            raise ScenarioError("scan.range_min", f"must be >= 0, got {self.range_min:g}")
        if not self.range_max > self.range_min:
            raise ScenarioError("scan.range_max", f"must be > range_min "
                                f"({self.range_min:g}), got {self.range_max:g}")
        ranges = np.asarray(self.ranges, dtype=np.float64)
        if ranges.ndim != 1:
            raise ScenarioError("scan.ranges", f"must be one-dimensional, got shape "
                                f"{ranges.shape}")
        object.__setattr__(self, "ranges", ranges)

    @property
    def angles(self) -> FloatArray:
        return self.angle_min + self.angle_increment * np.arange(len(self.ranges))

    @property
    def beam_stamps_ns(self) -> FloatArray:
        """Each beam's time, ns (float: time_increment is often below a microsecond)."""
        return self.stamp_ns + self.time_increment * NS * np.arange(len(self.ranges))

    @property
    def last_stamp_ns(self) -> int:
        return math.ceil(self.stamp_ns + self.time_increment * NS
                         * max(0, len(self.ranges) - 1))


def classify(ranges: FloatArray, range_min: float, range_max: float) -> np.ndarray:
    """REP 117 kind of each reading: HIT, NO_RETURN, TOO_CLOSE or INVALID (int8)."""
    r = np.asarray(ranges, dtype=np.float64)
    kind = np.full(r.shape, INVALID, dtype=np.int8)
    with np.errstate(invalid="ignore"):
        kind[(r >= range_min) & (r <= range_max)] = HIT
    kind[np.isposinf(r)] = NO_RETURN
    kind[np.isneginf(r)] = TOO_CLOSE
    return kind


@dataclass(frozen=True)
class Mounting:
    """The laser on base_link: a point (u, v) of the scan plane is at A (u, v) + b."""

    linear: FloatArray  # (2, 2)
    offset: FloatArray  # (2,)

    @classmethod
    def of(cls, pose: Pose2D | Transform3D) -> Mounting:
        """From base_link -> laser as (x, y, yaw) parameters or from /tf_static."""
        if isinstance(pose, Pose2D):
            c, s = math.cos(pose.yaw), math.sin(pose.yaw)
            return cls(np.array([[c, -s], [s, c]]), np.array([pose.x, pose.y], dtype=float))
        return cls(*pose.planar())


@dataclass(frozen=True)
class ScanPoints:
    """One scan in the odom frame, a row per beam.

    `origins` the laser's position at each beam's time, `ends` the point the beam reached:
    the return for HIT, the point at `clear_range` for NO_RETURN, the origin otherwise;
    `ranges` the distance origin -> end; `kind` as `classify`.
    """

    origins: FloatArray
    ends: FloatArray
    ranges: FloatArray
    kind: np.ndarray

    def counts(self) -> dict[str, int]:
        names = ("hit", "no_return", "too_close", "invalid")
        return {name: int((self.kind == k).sum()) for k, name in enumerate(names)}


def odometry_at(stamps_ns: np.ndarray, poses: FloatArray, times_ns: FloatArray
                ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """x, y, yaw (not wrapped) at each of `times_ns` from odometry poses (n, 3) [x, y, yaw]
    at the increasing `stamps_ns`: between two poses the position linear and the yaw the
    shortest way (`transforms.interpolate` on each interval; np.unwrap makes each step of
    yaw the shortest one). A time outside the poses' stamps is refused (no extrapolation).
    """
    t = np.asarray(stamps_ns, dtype=np.float64)
    p = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
    times = np.asarray(times_ns, dtype=np.float64)
    if len(t) != len(p) or len(t) == 0:
        raise ScenarioError("odometry", f"needs one stamp per pose, got {len(t)} stamps and "
                            f"{len(p)} poses")
    if np.any(np.diff(t) <= 0.0):
        raise ScenarioError("odometry", "stamps must increase")
    if times.size and (times.min() < t[0] - _ROUNDING_NS or times.max() > t[-1] + _ROUNDING_NS):
        raise ScenarioError("scan.header.stamp", f"beams from {times.min() / NS:.9f} to "
                            f"{times.max() / NS:.9f} s are not within the odometry received "
                            f"({t[0] / NS:.9f} to {t[-1] / NS:.9f} s)")
    yaw = np.unwrap(p[:, 2])
    return np.interp(times, t, p[:, 0]), np.interp(times, t, p[:, 1]), np.interp(times, t, yaw)


# Beam times are floats of ns; this much outside the odometry is rounding.
_ROUNDING_NS = 1000.0


def scan_points(scan: LaserScan, stamps_ns: np.ndarray, poses: FloatArray, mounting: Mounting,
                clear_range: float | None = None) -> ScanPoints:
    """The scan's beams in the odom frame, the robot's pose (`odometry_at`, odom ->
    base_link poses [x, y, yaw] at `stamps_ns` covering the scan's beam times) per beam.

    `clear_range` (default range_max) is how far a NO_RETURN beam reaches.
    """
    x, y, yaw = odometry_at(stamps_ns, poses, scan.beam_stamps_ns)
    kind = classify(scan.ranges, scan.range_min, scan.range_max)
    reach = scan.range_max if clear_range is None else float(clear_range)
    r = np.where(kind == HIT, scan.ranges, np.where(kind == NO_RETURN, reach, 0.0))
    a = scan.angles
    # the beam's start (the laser) and end in base_link, then into odom at the beam's pose
    local = np.column_stack((np.cos(a), np.sin(a)))
    start = np.broadcast_to(mounting.offset, local.shape)
    end = start + (r[:, None] * local) @ mounting.linear.T
    c, s = np.cos(yaw), np.sin(yaw)

    def to_odom(q: FloatArray) -> FloatArray:
        return np.column_stack((x + c * q[:, 0] - s * q[:, 1], y + s * q[:, 0] + c * q[:, 1]))

    origins, ends = to_odom(start), to_odom(end)
    return ScanPoints(origins, ends, np.hypot(*(ends - origins).T), kind)


def unseen_distance(points: ScanPoints, x: float, y: float, known: FloatArray,
                    angle_increment: float) -> float:
    """The distance from (x, y) to the nearest point the scan did not show free.

    A beam shows free the segment from its origin to its end (its return, or its clear
    range without one); what lies beyond is unseen, unless the return lies on one of the
    `known` disks (n, 3) [x, y, r]: then the beam's unseen part starts where it leaves that
    disk (a body outside the known disk cannot be inside it). A beam that saw nothing
    (too close, invalid) shows nothing. Each end is brought nearer by half the gap between
    two beams at its range: a disk wider than that gap cannot lie between two beams
    unseen (the rule's assumption: the scan resolves every obstacle it must avoid).
    """
    o, e, r = points.origins, points.ends, points.ranges
    reach = np.where((points.kind == HIT) | (points.kind == NO_RETURN), r, 0.0)
    hit = np.flatnonzero((points.kind == HIT) & (r > 0.0))
    if len(known) and hit.size:
        u = (e[hit] - o[hit]) / r[hit, None]
        c = known[None, :, :2] - o[hit, None, :]  # beam -> disk centre
        along = np.einsum("ijk,ik->ij", c, u)
        across2 = (c ** 2).sum(axis=2) - along ** 2
        half = np.sqrt(np.maximum(known[None, :, 2] ** 2 - across2, 0.0))
        inside = (np.hypot(e[hit, None, 0] - known[None, :, 0], e[hit, None, 1]
                           - known[None, :, 1]) <= known[None, :, 2] + 1e-9)
        leave = np.where(inside, along + half, -np.inf).max(axis=1)
        reach[hit] = np.maximum(reach[hit], leave)
    ends = o + (e - o) * np.divide(reach, r, out=np.zeros_like(r), where=r > 0.0)[:, None]
    gap = np.hypot(ends[:, 0] - x, ends[:, 1] - y) - 0.5 * abs(angle_increment) * reach
    return float(max(gap.min(), 0.0)) if len(gap) else 0.0
