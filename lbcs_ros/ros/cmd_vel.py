# SPDX-License-Identifier: Apache-2.0
"""cmd_vel as Twist or TwistStamped: the `stamped` parameter and Nav2's default for it."""

from __future__ import annotations

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.node import Node
from rclpy.parameter import Parameter

from lbcs_ros.io.distro import ros_distro
from lbcs_ros.ros.params import StartupError

# Nav2 publishes cmd_vel as TwistStamped by default from Kilted on, as Twist up to Jazzy.
TWIST_DISTROS = ("foxy", "galactic", "humble", "iron", "jazzy")
STAMPED_NAMES = ("stamped", "enable_stamped_cmd_vel")


def stamped_by_default(distro: str | None = None) -> bool:
    """Nav2's default for this ROS distro: TwistStamped from Kilted on (Twist when unknown)."""
    if distro is None:
        distro = ros_distro()
    return bool(distro) and distro not in TWIST_DISTROS


def declare_stamped(node: Node) -> bool:
    """Whether cmd_vel is TwistStamped: `stamped`, or Nav2's name `enable_stamped_cmd_vel`.

    Either may be given (both: they must agree); neither, Nav2's default for the distro.
    Both are then declared read-only with the value in use, so `ros2 param get` shows it.
    """
    given: dict[str, bool] = {}
    for name in STAMPED_NAMES:
        try:
            value = node.declare_parameter(name, Parameter.Type.BOOL).value
        except InvalidParameterTypeException:
            raise StartupError(f"parameter '{name}': must be true or false") from None
        if value is not None:
            given[name] = bool(value)
    if len(set(given.values())) > 1:
        raise StartupError("parameters 'stamped' and 'enable_stamped_cmd_vel' disagree: "
                           "set one of them")
    stamped = next(iter(given.values()), None)
    if stamped is None:
        stamped = stamped_by_default()
    descriptor = ParameterDescriptor(
        read_only=True, description="cmd_vel is geometry_msgs/TwistStamped (default: as Nav2 "
        "on this distro, TwistStamped from Kilted on; start-up only)")
    for name in STAMPED_NAMES:
        node.undeclare_parameter(name)
        node.declare_parameter(name, stamped, descriptor, ignore_override=True)
    return stamped
