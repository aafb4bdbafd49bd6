# SPDX-License-Identifier: Apache-2.0
"""The controller node's rclpy side: its parameters (the speed limits, the watchdogs, the
clock mode, the moving obstacles of `ros.movers_io`), its outputs (cmd_vel, lbcs/lyapunov,
lbcs/subsystem, lbcs/guard_scale, lbcs/stalled) and the detector's plans it follows
(lbcs/plan with lbcs/obstacles)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseArray, Twist, TwistStamped
from nav_msgs.msg import Path
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from std_msgs.msg import Bool, Float64, Int32

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.ros.cmd_vel import declare_stamped
from lbcs_ros.ros.movers_io import MoversIn
from lbcs_ros.ros.params import NodeParameters, StartupError
from lbcs_ros.ros.plan_messages import PLAN_QOS
from lbcs_ros.ros.qos import LATCHED_QOS, STREAM_QOS, declare_odom_qos
from lbcs_ros.ros.scenario_params import ScenarioParameters, declare_control_point_offset
from lbcs_ros.runtime.control import Command
from lbcs_ros.runtime.goals import obstacles_inputs, plan_inputs
from lbcs_ros.runtime.pairing import PlanParts
from lbcs_ros.runtime.safety import Watchdog

if TYPE_CHECKING:
    from lbcs_ros.ros.nodes.controller import Controller

# `max_speed` of a point mass (m/s; the paper gives it none): above every shipped world's
# sampled run (8.2 reaches 273 m/s near an action landmark), so the nodes stay the twin of
# `lbcs simulate --mode sampled`; and the bound of any vehicle's.
POINT_MASS_MAX_SPEED = 1e3
MAX_SPEED_BOUND = 1e6
CAR_V_MAX = "v_max: must be > 0 for the car (the v_max of (46))"


def declare_controller(node: Controller) -> QoSProfile:
    """Declare the controller's parameters onto `node` (the scenario's, then its own);
    returns the odom subscription's QoS (real time)."""
    params = node.node_params = NodeParameters(node)
    # car.v_max (the point mass's v_max) is this node's `v_max`: one name for one limit.
    node.params = ScenarioParameters(params, on_change=node.rebuild, skip=("car.v_max", "v_max"))
    scenario = node.params.scenario
    file_v_max = scenario.car.v_max if scenario.car is not None else scenario.v_max
    node.max_speed = float(params.declare(
        "max_speed", file_v_max or POINT_MASS_MAX_SPEED, "the vehicle's own speed limit "
        "(m/s; default: the car's v_max, 1000 for the point mass): v_max never exceeds "
        "it, and it bounds the commands when v_max is 0", lo=0.0, hi=MAX_SPEED_BOUND,
        lo_open=True))
    node.v_max = float(params.declare(
        "v_max", file_v_max, "speed limit on every command (m/s); for the car also v_max "
        "of (46); 0 = max_speed only (point mass only)", lo=0.0, hi=node.max_speed,
        on_change=node.set_v_max))
    if scenario.car is not None and node.v_max == 0.0:
        raise StartupError(f"parameter {CAR_V_MAX}")
    node.offset = declare_control_point_offset(
        params, scenario, lambda v: setattr(node, "offset", v))
    node.odom_watch = Watchdog(params.declare(
        "odom_timeout", 0.5, "command zero when odometry is older than this (s), on the "
        "node's clock or the wall clock", lo=0.0, hi=3600.0, lo_open=True,
        on_change=lambda v: setattr(node.odom_watch, "timeout", v)))
    node.landmark_watch = Watchdog(params.declare(
        "landmark_timeout", 0.5, "real time: command zero when the action landmark is "
        "older than this (s; a dead detector)", lo=0.0, hi=3600.0, lo_open=True,
        on_change=lambda v: setattr(node.landmark_watch, "timeout", v)))
    node.lockstep = bool(params.declare(
        "lockstep", False, "pair odom and action landmark by stamp, answer each once"))
    node.stamped = declare_stamped(node)
    odom_qos = declare_odom_qos(params)
    node.movers_in = MoversIn(node, STREAM_QOS if node.lockstep else odom_qos)
    params.refuse_unknown_overrides()

    def validate_v_max(changed: list[Parameter]) -> SetParametersResult:
        for p in changed:
            if p.name == "v_max" and node.params.scenario.car is not None and p.value == 0:
                return SetParametersResult(successful=False, reason=CAR_V_MAX)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(validate_v_max)
    return odom_qos


def speed_limit(v_max: float, max_speed: float) -> float:
    """The speed limit in force: `v_max`, where 0 means `max_speed` (the point mass)."""
    return v_max if v_max > 0.0 else max_speed


class ControllerOutputs:
    """What the controller publishes: cmd_vel (TwistStamped when `stamped`, stamped with
    the odom it answers, else Twist) and, one of each per law's command, the active L_p,
    the paper's p and the guard's scale; lbcs/stalled (latched) when the stall state changes.
    """

    def __init__(self, node: Node, stamped: bool) -> None:
        self.node = node
        self.stamped = stamped
        self.cmd = node.create_publisher(TwistStamped if stamped else Twist, "cmd_vel",
                                         STREAM_QOS)
        self.stalled = node.create_publisher(Bool, "lbcs/stalled", LATCHED_QOS)
        self.stalled.publish(Bool(data=False))  # latched: "not stalled", not "unknown"
        self.lyapunov = node.create_publisher(Float64, "lbcs/lyapunov", STREAM_QOS)
        self.subsystem = node.create_publisher(Int32, "lbcs/subsystem", STREAM_QOS)
        self.guard = node.create_publisher(Float64, "lbcs/guard_scale", STREAM_QOS)

    def publish(self, stamp: Time | None, out: Command, p: int | None = None
                ) -> Twist | TwistStamped:
        """cmd_vel for `out` (never a non-finite value: `lbcs_ros.runtime.safety`), and for
        a law's command (`p` given) its L_p, p and scale. `stamp`: the odom's (None: now)."""
        if out.stalled is not None:
            self.stalled.publish(Bool(data=out.stalled))
        twist = Twist()
        twist.linear.x, twist.linear.y, twist.angular.z = out.twist
        cmd: Twist | TwistStamped = twist
        if self.stamped:
            cmd = TwistStamped(twist=twist)
            cmd.header.stamp = stamp if stamp is not None else (
                self.node.get_clock().now().to_msg())
            cmd.header.frame_id = "base_link"
        self.cmd.publish(cmd)
        if p is not None and out.lyapunov is not None:
            self.lyapunov.publish(Float64(data=out.lyapunov))
            self.subsystem.publish(Int32(data=p))
            self.guard.publish(Float64(data=out.guard_scale))
        return cmd


class PlanInputsIn:
    """The detector's plans: lbcs/plan and lbcs/obstacles, paired by the plan's id
    (`PlanParts`), rebuilt (`PlanFollower.add_plan`) and handed to the node's `take`."""

    def __init__(self, node: Controller) -> None:
        self.node = node
        self.parts = PlanParts()
        node.create_subscription(Path, "lbcs/plan", self.on_plan, PLAN_QOS)
        node.create_subscription(PoseArray, "lbcs/obstacles", self.on_obstacles, PLAN_QOS)

    def on_plan(self, msg: Path) -> None:
        inputs = plan_inputs(msg)
        if inputs is not None:
            self.follow(self.parts.path(*inputs))

    def on_obstacles(self, msg: PoseArray) -> None:
        self.follow(self.parts.obstacles(*obstacles_inputs(msg)))

    def follow(self, whole: tuple | None) -> None:
        if whole is None:
            return  # the other half of the plan is on its way
        ident = whole[0]
        try:
            ready = self.node.path.plans.add_plan(*whole)
        except ScenarioError as exc:
            self.node.get_logger().error(
                f"lbcs/plan of t = {ident * 1e-9:.3f} s: cannot follow it: {exc} (do the "
                "detector and the controller have the same scenario?)")
            return
        self.node.take(ready)
