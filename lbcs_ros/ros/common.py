# SPDX-License-Identifier: Apache-2.0
"""What the three nodes share: the scenario as ROS parameters, QoS, messages, main()."""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import rclpy
from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.duration import Duration
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

from lbcs_ros.core import ScenarioError, jit
from lbcs_ros.io.distro import ros_distro
from lbcs_ros.io.files import read_yaml
from lbcs_ros.ros.params import NodeParameters, StartupError
from lbcs_ros.runtime.safety import pose_from_odometry
from lbcs_ros.scenario import Scenario, parse_scenario
from lbcs_ros.scenario.model import scenario_leaves

# Reliable and deep enough that lockstep never drops a step; REP 2003 asks sensor data to
# be best effort, but these are one message per control period and must all arrive.
STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
# Latched: the world and its markers reach RViz, Foxglove and a recorder that start late.
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)

# Odometry QoS choices (the `odom_qos` parameter of the detector and the controller).
ODOM_QOS = {
    "reliable": STREAM_QOS,
    "best_effort": QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=STREAM_QOS.depth,
                              reliability=ReliabilityPolicy.BEST_EFFORT,
                              durability=DurabilityPolicy.VOLATILE),
    "sensor_data": qos_profile_sensor_data,
}

# Scenario keys that may change while running (`ros2 param set`); the rest are read-only.
RUNTIME_KEYS = ("gains.", "detection.range", "detection.half_angle")


def declare_odom_qos(params: NodeParameters) -> QoSProfile:
    name = params.declare(
        "odom_qos", "reliable", "QoS of the odom subscription: reliable (the simulator, most "
        "bases), best_effort or sensor_data (for a robot that publishes odometry best effort)",
        choices=tuple(ODOM_QOS))
    return ODOM_QOS[name]


def declare_control_point_offset(params: NodeParameters, scenario: Scenario,
                                 on_change: Callable[[float], None]) -> float:
    """`control_point_offset`, within the vehicle: |offset| <= its protective radius (the
    car's r_v, the point mass's r_a), since the odometry frame is a point of the vehicle."""
    reach = scenario.robot_radius
    return float(params.declare(
        "control_point_offset", 0.0, "distance (m) from the odometry frame forward to the "
        "vehicle centre (eta/2 for odometry at the rear axle), within robot_radius",
        lo=-reach, hi=reach, on_change=on_change))


def _parameter_value(value: Any) -> Any:
    """A scenario value as a ROS parameter holds it: numbers as doubles, lists of doubles."""
    if isinstance(value, bool | str):
        return value
    if isinstance(value, int | float):
        return float(value)
    if (isinstance(value, list) and value
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)):
        return [float(v) for v in value]
    return None  # lists of disks (landmarks, obstacles): no ROS parameter type, file only


def _lookup(data: dict[str, Any], dotted: str) -> Any:
    node: Any = data
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


class ScenarioParameters:
    """The `scenario` file of a node, with every value of the schema a parameter.

    ``ros2 run lbcs_ros controller --ros-args -p scenario:=x.yaml -p gains.lambda:=0.1``.
    Every key of the schema that the file's model and rule can hold is declared, with the
    file's value or the schema's default (`core.scenario.LEAVES`), and its range. Gains and
    the detection region can also be changed at run time; each change is validated as the
    whole scenario and refused with the validator's reason.
    """

    def __init__(self, params: NodeParameters,
                 on_change: Callable[[Scenario], None] | None = None,
                 skip: Sequence[str] = ()) -> None:
        node = self.node = params.node
        path = params.declare("scenario", "", "scenario YAML file")
        if not path:
            raise StartupError("parameter 'scenario' is not set: pass -p scenario:=FILE.yaml")
        self.path = Path(str(path))
        self.data = read_yaml(self.path, lambda where, why: StartupError(
            f"scenario: {where}: {why}"))
        if not isinstance(self.data, dict):
            raise StartupError(f"scenario: {self.path}: must be a mapping")
        overrides = node._parameter_overrides  # rclpy has no public view of them
        # The model and rule decide which keys exist; a derived default (the car's
        # protective radius, escape.alpha) comes from the scenario as the file resolves it.
        kinds = {key: (overrides[key].value if key in overrides else self.data.get(key))
                 for key in ("model", "rule")}
        resolved = self._parse({k: v for k, v in kinds.items() if v is not None})
        derived = {"robot_radius": resolved.robot_radius, "escape.alpha": resolved.escape.alpha,
                   "planning.alpha": resolved.planning.alpha}
        self.names: list[str] = []
        self.defaults: dict[str, Any] = {}
        for name, leaf in scenario_leaves(str(kinds["model"]), str(kinds["rule"])).items():
            if name in skip:
                continue
            value = _parameter_value(_lookup(self.data, name))
            explicit = value is not None
            if value is None:
                value = _parameter_value(derived.get(name, leaf.default))
            if value is None:
                continue  # required and missing: the validator has named it above
            if leaf.kind == "integer" and isinstance(value, float) and value.is_integer():
                value = int(value)
            numeric = leaf.kind in ("number", "integer") or isinstance(value, float)
            params.declare(name, value, "scenario: " + ("from the file" if explicit else
                                                        "schema default"),
                           lo=leaf.lo if numeric else None, hi=leaf.hi if numeric else None,
                           lo_open=leaf.lo_open, choices=leaf.choices,
                           read_only=not name.startswith(RUNTIME_KEYS))
            self.names.append(name)
            if not explicit:
                self.defaults[name] = value
        self.scenario = self._parse(self._overrides())
        self.on_change = on_change
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._apply)

    def _overrides(self, pending: Sequence[Parameter] = ()) -> dict[str, Any]:
        values = {name: self.node.get_parameter(name).value for name in self.names}
        values.update({p.name: p.value for p in pending if p.name in self.names})
        # A schema default is passed on only when changed: the file's own resolution of it
        # (e.g. escape.alpha from the gains) stays in force otherwise.
        return {name: (v if isinstance(v, bool | int | float | str) else list(v))
                for name, v in values.items()
                if name not in self.defaults or v != self.defaults[name]}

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


def seconds_to_stamp(t: float) -> Time:
    """Simulation time t (seconds) as a message stamp."""
    ns = round(t * 1e9)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_ns(stamp: Time) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def odometry_pose(msg: Odometry, offset: float = 0.0) -> tuple[float, float, float] | None:
    """The paper's (x, y, theta) from odometry, or None if it is no pose (`pose_from_odometry`).

    `offset` moves a pose reported at the rear axle forward to the vehicle's centre.
    """
    p = msg.pose.pose.position
    q = msg.pose.pose.orientation
    return pose_from_odometry(p.x, p.y, q.x, q.y, q.z, q.w, offset)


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
        node.get_logger().warning("odom: ignoring a pose with NaN or inf (or a quaternion of "
                                  "zero norm)", throttle_duration_sec=5.0)
    return pose


def wait_for_acknowledgements(publishers: Sequence[Publisher | None],
                              timeout: float) -> list[str]:
    """Until every reliable subscriber has acknowledged what the publishers sent, for at most
    `timeout` s in all; the topics still unacknowledged.

    A node that exits right after its last message can lose it: a reader that had not taken
    it in yet (a busy machine) asks for it again, and the writer is gone.
    """
    deadline = time.monotonic() + timeout
    late = []
    for pub in publishers:
        if pub is None or pub.qos_profile.reliability != ReliabilityPolicy.RELIABLE:
            continue
        left = Duration(nanoseconds=int(max(0.0, deadline - time.monotonic()) * 1e9))
        if not pub.wait_for_all_acked(left):
            late.append(pub.topic_name)
    return late


def prepare_jit() -> None:
    """Do numba's one-time set-up of its compiler now, e.g. in a thread while a node starts.

    The first kernel call of a process would do it (about half a second). numba's probe for
    BLAS in it imports scipy.linalg (another third of a second); the kernels use no linear
    algebra, so the probe is told there is none.
    """
    if not jit.ENABLED:
        return
    from numba.core.compiler_lock import global_compiler_lock
    from numba.core.registry import cpu_target

    probe = "scipy.linalg.cython_blas"
    hide = probe not in sys.modules
    with global_compiler_lock:
        if hide:
            sys.modules[probe] = None  # type: ignore[assignment]  # import -> ImportError
        try:
            cpu_target.typing_context.refresh()
            cpu_target.target_context.refresh()
        finally:
            if hide and sys.modules.get(probe, "") is None:
                del sys.modules[probe]


class StopSignals:
    """SIGINT and SIGTERM recorded, never raised as KeyboardInterrupt.

    Python raises KeyboardInterrupt wherever the main thread happens to be, which may be a
    finalizer (numba's LLVM objects print "Exception ignored" and a traceback then). rclpy's
    own handler, installed by `rclpy.init` over these, still shuts rclpy down and then calls
    them. A signal that comes before `rclpy.init` is recorded here, so it is not lost.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.received = threading.Event()
        self._previous = {sig: signal.signal(sig, self._record) for sig in self.SIGNALS}

    def _record(self, signum: int, frame: object) -> None:
        self.received.set()

    def restore(self) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


def run_node(name: str, factory: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """Init rclpy, spin the node, and end cleanly on SIGINT/SIGTERM (no traceback).

    A `StartupError` is printed as one line naming the node and gives exit status 2.
    """
    stop = StopSignals()  # before rclpy.init, which chains its handlers to these
    # numba's compiler set-up overlaps rclpy's and the node's start-up and discovery.
    prepare = threading.Thread(target=prepare_jit, name="jit-prepare", daemon=True)
    prepare.start()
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
        while rclpy.ok() and not stop.received.is_set():
            executor.spin_once(timeout_sec=0.25)
    except StartupError as exc:
        print(f"[FATAL] [{name}]: {exc}", file=sys.stderr)
        status = 2
    except ExternalShutdownException:
        pass
    except SystemExit as exc:  # a node that finishes its run on its own
        status = int(exc.code or 0)
    except Exception:
        # A signal in the last moments of start-up shuts rclpy down under the executor
        # being built ("context is invalid"): that is a clean stop too. Anything else is
        # a real error.
        if rclpy.ok() and not stop.received.is_set():
            raise
    finally:
        with contextlib.suppress(ExternalShutdownException):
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
        # numba's set-up must end before the interpreter does: cut off by the exit, it
        # leaves LLVM objects whose finalizers print tracebacks.
        prepare.join()
        stop.restore()
    return status
