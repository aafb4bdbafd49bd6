# SPDX-License-Identifier: Apache-2.0
"""RViz/Foxglove markers of the world, the vehicle and the detection region.

Every marker is in the node's odometry frame (`frame`, default ``odom``).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from lbcs_ros.core.frames import yaw_to_quaternion
from lbcs_ros.scenario import Scenario

FRAME = "odom"
OBSTACLE = ColorRGBA(r=0.45, g=0.45, b=0.45, a=1.0)
UNKNOWN = ColorRGBA(r=0.6, g=0.2, b=0.7, a=0.6)  # violet, see-through: not in the plan
MARGIN = ColorRGBA(r=0.45, g=0.45, b=0.45, a=0.25)
MOVING = ColorRGBA(r=0.85, g=0.2, b=0.2, a=0.8)  # red: the disks that move
LANDMARK = ColorRGBA(r=0.1, g=0.4, b=0.9, a=0.9)
TARGET = ColorRGBA(r=0.1, g=0.7, b=0.2, a=0.9)
VEHICLE = ColorRGBA(r=0.9, g=0.5, b=0.1, a=0.9)
PROTECTIVE = ColorRGBA(r=0.9, g=0.5, b=0.1, a=0.3)
SECTOR = ColorRGBA(r=0.9, g=0.8, b=0.1, a=0.35)
DETECTED = ColorRGBA(r=0.95, g=0.75, b=0.1, a=1.0)
ACTION = ColorRGBA(r=0.9, g=0.1, b=0.1, a=1.0)


def _marker(ns: str, ident: int, kind: int, stamp: Time, color: ColorRGBA,
            frame: str = FRAME) -> Marker:
    m = Marker()
    m.header.frame_id = frame
    m.header.stamp = stamp
    m.ns = ns
    m.id = ident
    m.type = kind
    m.action = Marker.ADD
    m.color = color
    m.pose.orientation.w = 1.0
    m.lifetime = Duration()  # forever
    return m


def disk(ns: str, ident: int, x: float, y: float, r: float, stamp: Time, color: ColorRGBA,
         height: float = 0.05, frame: str = FRAME) -> Marker:
    m = _marker(ns, ident, Marker.CYLINDER, stamp, color, frame)
    m.pose.position.x, m.pose.position.y, m.pose.position.z = x, y, height / 2
    m.scale.x = m.scale.y = max(2.0 * r, 1e-3)
    m.scale.z = height
    return m


def circle(ns: str, ident: int, x: float, y: float, r: float, stamp: Time, color: ColorRGBA,
           width: float = 0.05, segments: int = 48, frame: str = FRAME) -> Marker:
    m = _marker(ns, ident, Marker.LINE_STRIP, stamp, color, frame)
    m.scale.x = width
    m.points = [Point(x=x + r * math.cos(a), y=y + r * math.sin(a))
                for a in (2 * math.pi * k / segments for k in range(segments + 1))]
    return m


def label(ns: str, ident: int, x: float, y: float, text: str, stamp: Time,
          frame: str = FRAME) -> Marker:
    m = _marker(ns, ident, Marker.TEXT_VIEW_FACING, stamp, ColorRGBA(r=1.0, g=1.0, b=1.0, a=1.0),
                frame)
    m.pose.position.x, m.pose.position.y, m.pose.position.z = x, y, 0.5
    m.scale.z = 0.6
    m.text = text
    return m


def world_markers(scenario: Scenario, stamp: Time, frame: str = FRAME,
                  unknown: Sequence[Sequence[float]] = (),
                  obstacles: Sequence[Sequence[float]] | None = None) -> list[Marker]:
    """Obstacles (with the robot-radius margin; `obstacles`, default all the scenario's),
    landmarks and the target; the unknown obstacles (only the simulator's world holds them)
    in their own namespace and colour."""
    out: list[Marker] = []
    for k, (x, y, r) in enumerate(unknown):
        out.append(disk("unknown_obstacles", k, x, y, r, stamp, UNKNOWN, height=0.5,
                        frame=frame))
    for k, (x, y, r) in enumerate(scenario.obstacles if obstacles is None else obstacles):
        out.append(disk("obstacles", k, x, y, r, stamp, OBSTACLE, height=0.5, frame=frame))
        out.append(circle("obstacle_margins", k, x, y, r + scenario.robot_radius, stamp, MARGIN,
                          frame=frame))
    for i, (x, y, r) in enumerate(scenario.landmarks):
        out.append(disk("landmarks", i, x, y, max(r, 0.1), stamp, LANDMARK, frame=frame))
        out.append(label("landmark_ids", i, x, y, str(i), stamp, frame))
    tx, ty = scenario.target
    out.append(disk("target", 0, tx, ty, scenario.target_radius, stamp, TARGET, frame=frame))
    return out


def moving_markers(disks: Sequence[Sequence[float]], robot_radius: float, stamp: Time,
                   frame: str = FRAME) -> list[Marker]:
    """The moving obstacles ([x, y, r] where they are at `stamp`; namespace `moving`) and
    their robot-radius margins (`moving_margins`)."""
    out: list[Marker] = []
    for j, (x, y, r) in enumerate(disks):
        out.append(disk("moving", j, x, y, r, stamp, MOVING, height=0.5, frame=frame))
        out.append(circle("moving_margins", j, x, y, r + robot_radius, stamp, MOVING,
                          frame=frame))
    return out


def vehicle_markers(scenario: Scenario, pose: tuple[float, float, float], stamp: Time,
                    trajectory: Sequence[tuple[float, float]],
                    frame: str = FRAME) -> list[Marker]:
    """The footprint (car: eta x l rectangle; point mass: its disk), protective circle, path."""
    x, y, yaw = pose
    out: list[Marker] = []
    if scenario.car is not None:
        body = _marker("vehicle", 0, Marker.CUBE, stamp, VEHICLE, frame)
        body.pose.position.x, body.pose.position.y, body.pose.position.z = x, y, 0.25
        q = yaw_to_quaternion(yaw)
        body.pose.orientation.x, body.pose.orientation.y = q[0], q[1]
        body.pose.orientation.z, body.pose.orientation.w = q[2], q[3]
        body.scale.x, body.scale.y, body.scale.z = scenario.car.eta, scenario.car.l, 0.5
        out.append(body)
    else:
        out.append(disk("vehicle", 0, x, y, scenario.robot_radius, stamp, VEHICLE, height=0.3,
                        frame=frame))
    out.append(circle("protective_circle", 0, x, y, scenario.robot_radius, stamp, PROTECTIVE,
                      frame=frame))
    path = _marker("trajectory", 0, Marker.LINE_STRIP, stamp, VEHICLE, frame)
    path.scale.x = 0.08
    path.points = [Point(x=px, y=py) for px, py in trajectory]
    if len(path.points) >= 2:
        out.append(path)
    return out


def detection_markers(scenario: Scenario, pose: tuple[float, float], detected: Sequence[int],
                      action: int, stamp: Time, frame: str = FRAME) -> MarkerArray:
    """The sector of Def. 8.1 aimed at the target, the detected set M, the action landmark."""
    out = MarkerArray()
    clear = Marker()
    clear.action = Marker.DELETEALL
    clear.header.frame_id = frame
    out.markers.append(clear)
    x, y = pose
    region = scenario.detection
    if region is not None:
        sector = _marker("detection_sector", 0, Marker.TRIANGLE_LIST, stamp, SECTOR, frame)
        sector.scale.x = sector.scale.y = sector.scale.z = 1.0
        phi = math.atan2(scenario.target[1] - y, scenario.target[0] - x)
        steps = 24
        half = region.half_angle
        arc = [phi - half + 2 * half * k / steps for k in range(steps + 1)]
        for a, b in itertools.pairwise(arc):
            sector.points += [Point(x=x, y=y),
                              Point(x=x + region.range_ * math.cos(a),
                                    y=y + region.range_ * math.sin(a)),
                              Point(x=x + region.range_ * math.cos(b),
                                    y=y + region.range_ * math.sin(b))]
        out.markers.append(sector)
    positions = [*map(tuple, scenario.landmarks[:, :2]), scenario.target]
    for i in detected:
        lx, ly = positions[i]
        color = ACTION if i == action else DETECTED
        out.markers.append(circle("detected", i, lx, ly, 0.6, stamp, color, width=0.1,
                                  frame=frame))
    return out


def as_array(markers: list[Marker]) -> MarkerArray:
    return MarkerArray(markers=markers)


PLAN = ColorRGBA(r=0.6, g=0.2, b=0.8, a=0.9)
CAPTURE = ColorRGBA(r=0.6, g=0.2, b=0.8, a=0.35)


def plan_markers(scenario: Scenario, stamp: Time, frame: str = FRAME) -> MarkerArray:
    """The planned path, its landmarks (numbered in path order, with their capture circles)
    and the goal; the first marker clears the previous plan's."""
    clear = Marker()
    clear.action = Marker.DELETEALL
    clear.header.frame_id = frame
    out = [clear]
    path = scenario.plan
    if path is not None:
        line = _marker("plan_path", 0, Marker.LINE_STRIP, stamp, PLAN)
        line.scale.x = 0.06
        line.points = [Point(x=float(x), y=float(y)) for x, y in path.polyline(0.1)]
        out.append(line)
    capture = scenario.planning.capture
    for i, (x, y, _) in enumerate(scenario.landmarks):
        out.append(disk("plan_landmarks", i, x, y, 0.15, stamp, PLAN))
        out.append(circle("plan_capture", i, x, y, capture, stamp, CAPTURE, width=0.03))
        out.append(label("plan_landmark_ids", i, x, y, str(i), stamp))
    tx, ty = scenario.target
    out.append(disk("plan_goal", 0, tx, ty, scenario.target_radius, stamp, TARGET))
    for m in out:
        m.header.frame_id = frame
    return MarkerArray(markers=out)
