# SPDX-License-Identifier: Apache-2.0
"""What the three nodes share: the scenario as ROS parameters, QoS, messages, main()."""

from __future__ import annotations

import contextlib
import math
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import rclpy
from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from lbcs_ros.core import Scenario, ScenarioError, parse_scenario
from lbcs_ros.core.frames import control_point, quaternion_to_yaw
from lbcs_ros.core.scenario import read_yaml

# Reliable and deep enough that lockstep never drops a step; REP 2003 asks sensor data to
# be best effort, but these are one message per control period and must all arrive.
STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
# Latched: the world and its markers reach RViz, Foxglove and a recorder that start late.
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)

# Scenario keys that may change while running (`ros2 param set`); the rest are read-only.
RUNTIME_KEYS = ("gains.", "detection.range", "detection.half_angle")


class StartupError(Exception):
    """A node cannot start as configured; the message is one line."""


def flatten(data: dict[str, Any], prefix: str = "") -> Iterator[tuple[str, Any]]:
    """Scenario leaves as (dotted name, value) that a ROS parameter can hold."""
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            yield from flatten(value, f"{name}.")
        elif isinstance(value, bool | int | float | str):
            yield name, value
        elif (isinstance(value, list) and value
              and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)):
            yield name, [float(v) for v in value]
        # Lists of disks (landmarks, obstacles) have no ROS parameter type: file only.


class ScenarioParameters:
    """The `scenario` file of a node, with every scalar value overridable as a parameter.

    ``ros2 run lbcs_ros controller --ros-args -p scenario:=x.yaml -p gains.lambda:=0.1``.
    Gains and the detection region can also be changed at run time; each change is
    validated as the whole scenario and refused with the validator's reason.
    """

    def __init__(self, node: Node, on_change: Callable[[Scenario], None] | None = None,
                 skip: Sequence[str] = ()) -> None:
        self.node = node
        path = node.declare_parameter(
            "scenario", "", ParameterDescriptor(description="scenario YAML file",
                                                read_only=True)).value
        if not path:
            raise StartupError("parameter 'scenario' is not set: pass -p scenario:=FILE.yaml")
        self.path = Path(str(path))
        self.data = read_yaml(self.path, lambda where, why: StartupError(
            f"scenario: {where}: {why}"))
        if not isinstance(self.data, dict):
            raise StartupError(f"scenario: {self.path}: must be a mapping")
        self.names: list[str] = []
        for name, value in flatten(self.data):
            if name in skip:
                continue
            runtime = name.startswith(RUNTIME_KEYS)
            node.declare_parameter(name, value, ParameterDescriptor(
                dynamic_typing=True, read_only=not runtime,
                description="from the scenario file" + ("" if runtime else " (start-up only)")))
            self.names.append(name)
        self.scenario = self._parse(self._overrides())
        self.on_change = on_change
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._apply)

    def _overrides(self, pending: Sequence[Parameter] = ()) -> dict[str, Any]:
        values = {name: self.node.get_parameter(name).value for name in self.names}
        values.update({p.name: p.value for p in pending if p.name in self.names})
        return values

    def _parse(self, overrides: dict[str, Any]) -> Scenario:
        try:
            return parse_scenario(self.data, overrides, source=str(self.path))
        except ScenarioError as exc:
            raise StartupError(f"scenario: {self.path}: {exc}") from None

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        if not any(p.name in self.names for p in params):
            return SetParametersResult(successful=True)
        try:
            parse_scenario(self.data, self._overrides(params), source=str(self.path))
        except ScenarioError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply(self, params: list[Parameter]) -> None:
        changed = [p for p in params if p.name in self.names]
        if not changed:
            return
        self.scenario = self._parse(self._overrides())
        self.node.get_logger().info(
            "scenario updated: " + ", ".join(f"{p.name}={p.value}" for p in changed))
        if self.on_change is not None:
            self.on_change(self.scenario)


def declare(node: Node, name: str, default: Any, description: str,
            validate: Callable[[Any], str | None] | None = None) -> Any:
    """Declare a node parameter (not from the scenario) and return its value."""
    descriptor = ParameterDescriptor(description=description)
    value = node.declare_parameter(name, default, descriptor).value
    if validate is not None and (problem := validate(value)) is not None:
        raise StartupError(f"parameter '{name}': {problem}")
    return value


# Nav2 publishes cmd_vel as TwistStamped by default from Kilted on, as Twist up to Jazzy.
TWIST_DISTROS = ("foxy", "galactic", "humble", "iron", "jazzy")
STAMPED_NAMES = ("stamped", "enable_stamped_cmd_vel")


def stamped_by_default(distro: str | None = None) -> bool:
    """Nav2's default for this ROS distro: TwistStamped from Kilted on (Twist when unknown)."""
    if distro is None:
        from lbcs_ros.bag._nodeutil import ros_distro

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


def non_negative(value: Any) -> str | None:
    return None if isinstance(value, float | int) and value >= 0 else f"must be >= 0, got {value}"


def positive(value: Any) -> str | None:
    return None if isinstance(value, float | int) and value > 0 else f"must be > 0, got {value}"


def seconds_to_stamp(t: float) -> Time:
    """Simulation time t (seconds) as a message stamp."""
    ns = round(t * 1e9)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_ns(stamp: Time) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def odometry_pose(msg: Odometry, offset: float = 0.0) -> tuple[float, float, float] | None:
    """The paper's (x, y, theta) from odometry, or None if any value is not finite.

    `offset` moves a pose reported at the rear axle forward to the vehicle's centre.
    """
    p = msg.pose.pose.position
    q = msg.pose.pose.orientation
    values = (p.x, p.y, q.x, q.y, q.z, q.w)
    if not all(math.isfinite(v) for v in values):
        return None
    yaw = quaternion_to_yaw(q.x, q.y, q.z, q.w)
    x, y = control_point(p.x, p.y, yaw, offset) if offset else (p.x, p.y)
    return x, y, yaw


class CallbackTimes:
    """CPU time of a node's main callback; summarised in the log when the node stops.

    Thread CPU time, not wall time: on a busy machine the wall time of a callback mostly
    measures how long the other nodes held the cores.
    """

    def __init__(self, node: Node, what: str) -> None:
        self.node = node
        self.what = what
        self.samples: list[float] = []

    def __enter__(self) -> CallbackTimes:
        self.start = time.thread_time()
        return self

    def __exit__(self, *exc: object) -> None:
        if len(self.samples) < 1_000_000:
            self.samples.append(time.thread_time() - self.start)

    def summary(self) -> str:
        if not self.samples:
            return f"{self.what}: no callbacks"
        data = sorted(self.samples)
        p50 = data[len(data) // 2]
        p99 = data[min(len(data) - 1, int(0.99 * len(data)))]
        return (f"{self.what} CPU time over {len(data)} callbacks: "
                f"p50 {p50 * 1e6:.0f} us, p99 {p99 * 1e6:.0f} us")


def checked_pose(node: Node, msg: Odometry, offset: float) -> tuple[float, float, float] | None:
    """`odometry_pose`, with a throttled warning when the pose is not finite.

    NaN or inf odometry is dropped here, so it never reaches a command or a landmark.
    """
    pose = odometry_pose(msg, offset)
    if pose is None:
        node.get_logger().warning("odom: ignoring a pose with NaN or inf",
                                  throttle_duration_sec=5.0)
    return pose


def run_node(name: str, factory: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """Init rclpy, spin the node, and end cleanly on SIGINT/SIGTERM (no traceback).

    A `StartupError` is printed as one line naming the node and gives exit status 2.
    """
    rclpy.init(args=args)
    node: Node | None = None
    status = 0
    try:
        # Before the node: once its start-up line is out, a signal must not find the
        # executor half built (its __del__ then prints tracebacks on a clean exit).
        executor = SingleThreadedExecutor()
        node = factory()
        executor.add_node(node)
        # Not rclpy.spin(): a wait with no timer to wake it misses rclpy's SIGTERM shutdown.
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.25)
    except StartupError as exc:
        print(f"[FATAL] [{name}]: {exc}", file=sys.stderr)
        status = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SystemExit as exc:  # a node that finishes its run on its own
        status = int(exc.code or 0)
    except Exception:
        # A signal in the last moments of start-up shuts rclpy down under the executor
        # being built ("context is invalid"): that is a clean stop too. Anything else is
        # a real error.
        if rclpy.ok():
            raise
    finally:
        # A second Ctrl-C (or a SIGTERM after SIGINT) while tearing down is not an error.
        with contextlib.suppress(KeyboardInterrupt, ExternalShutdownException):
            if node is not None:
                times = getattr(node, "callback_times", None)
                if isinstance(times, CallbackTimes):
                    print(f"[INFO] [{name}]: {times.summary()}", file=sys.stderr, flush=True)
                node.destroy_node()
            try:
                rclpy.try_shutdown()
            except Exception:
                if rclpy.ok():
                    raise  # else the signal handler shut it down between check and call
    return status
