# SPDX-License-Identifier: Apache-2.0
"""REP 103 frame conventions shared by the nodes and the sampled-mode integrator.

The sampled integrator calls the same conversions as the nodes (yaw through a
quaternion, commands through the body frame), so both compute the same numbers.
"""

from __future__ import annotations

import math

from lbcs_ros.core.jit import inline
from lbcs_ros.core.vehicles import Control

Quaternion = tuple[float, float, float, float]


@inline
def yaw_to_quaternion(yaw: float) -> Quaternion:
    """(x, y, z, w) of a rotation by `yaw` about z."""
    return 0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw)


@inline
def quaternion_to_yaw(x: float, y: float, z: float, w: float) -> float:
    """Yaw (rotation about z) of a quaternion, in (-pi, pi]."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


@inline
def measured_yaw(yaw: float) -> float:
    """The yaw a subscriber reads back from an Odometry carrying `yaw`."""
    qx, qy, qz, qw = yaw_to_quaternion(yaw)
    return quaternion_to_yaw(qx, qy, qz, qw)


@inline
def body_twist(v: float, w: float, yaw: float, car: bool) -> tuple[float, float, float]:
    """A control as a body-frame twist (linear.x, linear.y, angular.z): the car's (v, 0, w),
    the point mass's world-frame velocity rotated into base_link."""
    if car:
        return v, 0.0, w
    c, s = math.cos(yaw), math.sin(yaw)
    return c * v + s * w, -s * v + c * w, 0.0


@inline
def twist_command(linear_x: float, linear_y: float, angular_z: float, yaw: float,
                  car: bool) -> tuple[float, float]:
    """Inverse of `body_twist`, at the vehicle's own yaw."""
    if car:
        return linear_x, angular_z
    c, s = math.cos(yaw), math.sin(yaw)
    return c * linear_x - s * linear_y, s * linear_x + c * linear_y


def command_to_body(control: Control, yaw: float, model: str) -> tuple[float, float, float]:
    """`body_twist` of a control, for a model named "car" or "point_mass"."""
    return body_twist(float(control[0]), float(control[1]), float(yaw), model == "car")


def body_to_command(linear_x: float, linear_y: float, angular_z: float, yaw: float,
                    model: str) -> Control:
    """`twist_command`: inverse of `command_to_body`, at the vehicle's own yaw."""
    return twist_command(float(linear_x), float(linear_y), float(angular_z), float(yaw),
                         model == "car")


def control_point(x: float, y: float, yaw: float, offset: float) -> tuple[float, float]:
    """The paper's (x, y), the vehicle centre, from a pose reported `offset` behind it.

    A car whose odometry is at the rear axle has offset eta/2 (NOTES: (41) is the motion
    of the point eta/2 ahead of the rear axle).
    """
    return x + offset * math.cos(yaw), y + offset * math.sin(yaw)
