# SPDX-License-Identifier: Apache-2.0
"""controller: the laws (16)/(27) or (43)/(46) on odometry and the action landmark.

Publishes `cmd_vel` (TwistStamped with `stamped` or `enable_stamped_cmd_vel`, by default from
Kilted on as Nav2 does, else Twist; stamped with the odom it answers), and `lbcs/lyapunov`
(Float64, the active L_p) and `lbcs/subsystem` (Int32, the paper's p; 0 = no action
landmark), one of each per command.

In lockstep it computes each odom stamp's command once, pairing odom and action landmark by
stamp. An odom sent again (the simulator's `lockstep_resend`) gets the same command again
when it cannot be taken for another step's: when it is a TwistStamped (consumers match it by
stamp), or when more cmd_vel subscribers are matched now than when it last went out (one of
them can have missed it: DDS matches the two ends of a topic separately, so the simulator
can hear the controller before the controller's writer has matched the simulator). In real
time it uses the latest action landmark. For real robots: `v_max` bounds every command and
never exceeds `max_speed`, the vehicle's own limit (start-up only; it bounds the commands
when `v_max` is 0), odometry is acted on only while one publisher sends it (a restart,
stamps going back, is said and its stamps forgotten: `lbcs_ros.runtime.odometry`), a
watchdog commands zero once when odometry is older than `odom_timeout`, the target commands
zero, and NaN or inf odometry is ignored (never reaches cmd_vel). The scenario's
`limits.max_accel` / `limits.max_decel` rate-limit the commands as `--mode sampled` does, over
the time between the odom stamps (lockstep) or since the previous command (real time); the
zero commands are not limited. Then the held-command guard (the scenario's `guard`, as in
`--mode sampled`) scales each command so that its motion over the hold stays outside every
obstacle, and `lbcs/guard_scale` (Float64, one per command) says by how much.

Goals at run time are planned by the landmark detector; the controller follows its plans
(`lbcs/plan`) and reads each action landmark in the plan its `lbcs/plan_stamp` names, so in
lockstep a command is never computed with another plan (`lbcs_ros.runtime.pairing`).
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Sequence

from geometry_msgs.msg import PointStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import TimeReference
from std_msgs.msg import Bool, Float64, Int32

from lbcs_ros.core import ScenarioError, Subsystem, System
from lbcs_ros.core.vehicles import State
from lbcs_ros.planning.landmarks import plan_scenario
from lbcs_ros.ros.cmd_vel import declare_stamped
from lbcs_ros.ros.params import NodeParameters, StartupError
from lbcs_ros.ros.plan_messages import PLAN_QOS
from lbcs_ros.ros.poses import checked_pose
from lbcs_ros.ros.qos import LATCHED_QOS, STREAM_QOS, declare_odom_qos
from lbcs_ros.ros.runner import CallbackTimes, run_node, timed
from lbcs_ros.ros.scenario_params import ScenarioParameters, declare_control_point_offset
from lbcs_ros.runtime.goals import plan_inputs
from lbcs_ros.runtime.odometry import OdomTrust
from lbcs_ros.runtime.pairing import LockstepPairing, PlanFollower, Ready
from lbcs_ros.runtime.safety import ZERO_TWIST, CommandGuard, CommandLaw, CommandRamp, Watchdog
from lbcs_ros.runtime.stall_watch import StallDetector
from lbcs_ros.runtime.stamps import stamp_ns
from lbcs_ros.scenario import Scenario

# `max_speed` of a point mass (m/s; the paper gives it none): above every shipped world's
# sampled run (8.2 reaches 273 m/s near an action landmark), so the nodes stay the twin of
# `lbcs simulate --mode sampled`; and the bound of any vehicle's.
POINT_MASS_MAX_SPEED = 1e3
MAX_SPEED_BOUND = 1e6


class Controller(Node):
    def __init__(self) -> None:
        super().__init__("controller")
        params = self.node_params = NodeParameters(self)
        # car.v_max (the point mass's v_max) is this node's `v_max`: one name for one limit.
        self.params = ScenarioParameters(params, on_change=self.rebuild,
                                         skip=("car.v_max", "v_max"))
        scenario = self.params.scenario
        file_v_max = scenario.car.v_max if scenario.car is not None else scenario.v_max
        self.max_speed = float(params.declare(
            "max_speed", file_v_max or POINT_MASS_MAX_SPEED, "the vehicle's own speed limit "
            "(m/s; default: the car's v_max, 1000 for the point mass): v_max never exceeds "
            "it, and it bounds the commands when v_max is 0", lo=0.0, hi=MAX_SPEED_BOUND,
            lo_open=True))
        self.v_max = float(params.declare(
            "v_max", file_v_max, "speed limit on every command (m/s); for the car also v_max "
            "of (46); 0 = max_speed only (point mass only)", lo=0.0, hi=self.max_speed,
            on_change=self.set_v_max))
        if scenario.car is not None and self.v_max == 0.0:
            raise StartupError("parameter v_max: must be > 0 for the car (the v_max of (46))")
        self.offset = declare_control_point_offset(
            params, scenario, lambda v: setattr(self, "offset", v))
        self.odom_watch = Watchdog(params.declare(
            "odom_timeout", 0.5, "command zero when odometry is older than this (s), on the "
            "node's clock or the wall clock", lo=0.0, hi=3600.0, lo_open=True,
            on_change=lambda v: setattr(self.odom_watch, "timeout", v)))
        self.landmark_watch = Watchdog(params.declare(
            "landmark_timeout", 0.5, "real time: command zero when the action landmark is "
            "older than this (s; a dead detector)", lo=0.0, hi=3600.0, lo_open=True,
            on_change=lambda v: setattr(self.landmark_watch, "timeout", v)))
        self.lockstep = bool(params.declare(
            "lockstep", False, "pair odom and action landmark by stamp, answer each once"))
        self.stamped = declare_stamped(self)
        odom_qos = declare_odom_qos(params)
        params.refuse_unknown_overrides()
        self.plan_ident = 0  # the plan in force (lbcs_ros.runtime.goals)
        self.rebuild(scenario)
        self.plans = PlanFollower(self.plan_system)
        self.add_on_set_parameters_callback(self.validate_v_max)
        self.callback_times = CallbackTimes(self, "odom, action_landmark and lbcs/plan_stamp")

        self.landmark: Subsystem | None = None  # latest, real time
        self.pairing: LockstepPairing[tuple[Odometry, State], Twist | TwistStamped] = (
            LockstepPairing())
        self.arrived = False
        self.awaiting_landmark = False
        self.waiting_logged = False
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.ramp = CommandRamp()

        self.cmd_pub = self.create_publisher(TwistStamped if self.stamped else Twist, "cmd_vel",
                                             STREAM_QOS)
        self.stalled_pub = self.create_publisher(Bool, "lbcs/stalled", LATCHED_QOS)
        self.stalled = False
        self.stalled_pub.publish(Bool(data=False))  # latched: "not stalled", not "unknown"
        self.lyapunov_pub = self.create_publisher(Float64, "lbcs/lyapunov", STREAM_QOS)
        self.subsystem_pub = self.create_publisher(Int32, "lbcs/subsystem", STREAM_QOS)
        self.guard_pub = self.create_publisher(Float64, "lbcs/guard_scale", STREAM_QOS)
        self.trust = OdomTrust()
        self.odom_sub = self.create_subscription(Odometry, "odom", self.on_odom,
                                                 STREAM_QOS if self.lockstep else odom_qos)
        self.create_subscription(PointStamped, "action_landmark", self.on_landmark, STREAM_QOS)
        self.create_subscription(Path, "lbcs/plan", self.on_plan, PLAN_QOS)
        self.stamp_sub = self.create_subscription(TimeReference, "lbcs/plan_stamp",
                                                  self.on_plan_stamp, STREAM_QOS)
        if not self.lockstep:
            # On the wall clock: with use_sim_time, a dead /clock stops timers on ROS time.
            self.create_timer(0.05, self.watchdog, clock=self.wall)
        self.get_logger().info(
            f"{scenario.name}: {scenario.model} laws, v_max {self.v_max:g}, "
            f"{'lockstep' if self.lockstep else 'real time'}, "
            f"cmd_vel as {'TwistStamped' if self.stamped else 'Twist'}")

    # --- configuration ----------------------------------------------------------------

    def rebuild(self, scenario: Scenario) -> None:
        self.stall = StallDetector(scenario.stall)
        if scenario.car is not None:
            scenario = dataclasses.replace(
                scenario, car=dataclasses.replace(scenario.car, v_max=self.limit))
        self.scenario = scenario
        self.guard = CommandGuard(scenario.guard, scenario.integration.dt)
        if hasattr(self, "plans"):
            self.plans.rebuild()
            self.system = self.plans.systems[self.plan_ident]
        else:
            self.system = self.plan_system(None)
        self.law = CommandLaw(self.system)

    @property
    def limit(self) -> float:
        """The speed limit in force: `v_max`, where 0 means `max_speed` (the point mass)."""
        return self.v_max if self.v_max > 0.0 else self.max_speed

    def plan_system(self, inputs: tuple[State, tuple[float, float]] | None) -> System:
        """The closed loop of the scenario's own plan (None) or of a detector's plan."""
        scenario = self.scenario if inputs is None else plan_scenario(self.scenario, *inputs)
        system = scenario.build_system()
        system.v_max = self.limit
        return system

    def set_v_max(self, value: float) -> None:
        self.v_max = value
        self.rebuild(self.params.scenario)

    def validate_v_max(self, params: list[Parameter]) -> SetParametersResult:
        for p in params:
            if p.name == "v_max" and self.scenario.car is not None and p.value == 0:
                return SetParametersResult(successful=False, reason="v_max: must be > 0 for "
                                           "the car (the v_max of (46))")
        return SetParametersResult(successful=True)

    def times(self) -> tuple[float, float]:
        """(node clock, wall clock) in seconds, for the watchdogs."""
        return (self.get_clock().now().nanoseconds * 1e-9,
                self.wall.now().nanoseconds * 1e-9)

    # --- inputs -----------------------------------------------------------------------

    @timed
    def on_odom(self, msg: Odometry) -> None:
        pose = checked_pose(self, msg, self.offset)
        if pose is None:
            return
        if self.odom_watch.heard(*self.times()):
            self.get_logger().info("odom: receiving again")
        heard = self.trust.heard(stamp_ns(msg.header.stamp), self.odom_sub.get_publisher_count())
        if heard.text is not None:
            self.get_logger().warning(heard.text)
        if not heard.trusted:
            self.publish(msg, None, None, pose)  # zero: whose pose this is is not known
            return
        if heard.restart:
            self.restart()
        if self.lockstep:
            key = stamp_ns(msg.header.stamp)
            if self.pairing.answered(key):
                again = self.pairing.again(key, self.stamped, self.cmd_pub.get_subscription_count())
                if again is not None:
                    self.cmd_pub.publish(again)
            else:
                self.answer(self.pairing.odom(key, (msg, pose)))
            return
        if self.landmark is None:
            if not self.waiting_logged:
                self.get_logger().info("waiting for action_landmark; commanding zero")
                self.waiting_logged = True
            self.publish(msg, None, None, pose)
            return
        # Timed from the first odom the detector has not answered yet: slow odometry is not
        # a dead detector.
        if not self.awaiting_landmark:
            self.awaiting_landmark = True
            self.landmark_watch.arm(*self.times())
        age = self.landmark_watch.expired(*self.times())
        if age is not None:
            self.get_logger().warning(
                f"action_landmark: none for {age:.2f} s (landmark_timeout "
                f"{self.landmark_watch.timeout:g} s); commanding zero")
        if self.landmark_watch.stale:
            self.publish(msg, None, None, pose)
            return
        self.command(msg, pose, self.landmark)

    def restart(self) -> None:
        """The odometry restarted: what was keyed by its stamps is of the run before."""
        self.pairing = LockstepPairing()
        self.plans.restart()
        self.ramp.stopped()
        self.stall = StallDetector(self.scenario.stall)
        self.arrived = False

    @timed
    def on_landmark(self, msg: PointStamped) -> None:
        key = stamp_ns(msg.header.stamp)
        if self.lockstep and self.pairing.answered(key):
            return
        if not self.plans.stamped and self.stamp_sub.get_publisher_count() > 0:
            self.plans.expect_stamps()
        self.take(self.plans.add_landmark(key, msg.point.x, msg.point.y))

    @timed
    def on_plan_stamp(self, msg: TimeReference) -> None:
        key = stamp_ns(msg.header.stamp)
        if not (self.lockstep and self.pairing.answered(key)):
            self.take(self.plans.add_stamp(key, stamp_ns(msg.time_ref)))

    def on_plan(self, msg: Path) -> None:
        inputs = plan_inputs(msg)
        if inputs is None:
            return
        ident, start, goal = inputs
        try:
            ready = self.plans.add_plan(ident, start, goal)
        except ScenarioError as exc:
            self.get_logger().error(f"lbcs/plan of t = {ident * 1e-9:.3f} s: cannot follow it: "
                                    f"{exc} (do the detector and the controller have the "
                                    "same scenario?)")
            return
        self.take(ready)

    def take(self, ready: list[Ready]) -> None:
        """Action landmarks read in their plans: the latest (real time), or paired by stamp."""
        for r in ready:
            key, sub, ident, system, (x, y) = r
            if sub is None:
                plan = "the scenario" if ident == 0 else f"the plan of t = {ident * 1e-9:.3f} s"
                self.get_logger().warning(f"action_landmark: ({x:g}, {y:g}) is no landmark of "
                                          f"{plan}; ignored", throttle_duration_sec=5.0)
                continue
            if not self.lockstep:
                self.follow(ident, system)
                self.landmark = sub
                self.awaiting_landmark = False
                if self.landmark_watch.heard(*self.times()):
                    self.get_logger().info("action_landmark: receiving again")
                continue
            if not self.pairing.answered(key):
                self.answer(self.pairing.landmark(r))

    def follow(self, ident: int, system: System) -> None:
        """Answer with plan `ident` from now on."""
        if ident == self.plan_ident and system is self.system:
            return
        if ident != self.plan_ident:
            target = system.target
            self.get_logger().info(f"following the plan of t = {ident * 1e-9:.3f} s to "
                                   f"({target[0]:g}, {target[1]:g})")
            self.stall = StallDetector(self.scenario.stall)
            self.arrived = False
        self.plan_ident = ident
        self.system = system
        self.law = CommandLaw(system)

    def answer(self, pair: tuple[tuple[Odometry, State], Ready] | None) -> None:
        """Lockstep: the command for an odom and its action landmark, in that one's plan."""
        if pair is None:
            return
        (msg, pose), ready = pair
        assert ready.sub is not None
        self.follow(ready.ident, ready.system)
        # Counted before publishing: a reader matched while it went out may have missed it
        # (volatile), and is then answered when odom k comes again. Counted after, such a
        # reader was taken as served, and a lockstep simulator waited for odom k forever.
        matched = self.cmd_pub.get_subscription_count()
        self.pairing.answer(ready.key, self.command(msg, pose, ready.sub), matched)

    # --- output -----------------------------------------------------------------------

    def command(self, msg: Odometry, pose: State, sub: Subsystem) -> Twist | TwistStamped:
        system = self.system
        result = self.law.command(pose, sub)
        if result is None:
            self.get_logger().warning(
                f"odom: no finite command at ({pose[0]:g}, {pose[1]:g}) (far outside the "
                "world?); commanding zero", throttle_duration_sec=5.0)
            return self.publish(msg, None, None, pose)
        arrived = system.in_target(pose)
        if arrived and not self.arrived:
            self.get_logger().info(
                f"target reached at ({pose[0]:.3f}, {pose[1]:.3f}), "
                f"{system.distance_to_target(pose):.3f} from its centre; commanding zero")
        self.arrived = arrived
        self.watch_for_stall(msg, pose, sub, arrived)
        return self.publish(msg, sub, result, pose)

    def watch_for_stall(self, msg: Odometry, pose: State, sub: Subsystem, arrived: bool) -> None:
        """A local minimum: at rest short of the target with L flat (logged once)."""
        t = stamp_ns(msg.header.stamp) * 1e-9
        f, g = self.system.field.gradient(pose[0], pose[1], sub)
        stalled = self.stall.update(t, arrived, pose[0], pose[1], f, g)
        if stalled and not self.stalled:
            s = self.scenario.stall
            self.get_logger().warning(
                f"stalled at ({pose[0]:.3f}, {pose[1]:.3f}), t = {t:.3f} s, subsystem {sub.p}: "
                f"a local minimum of L (moved < {s.speed:g} m/s and mean |grad L| < "
                f"{s.gradient:g} over {s.dwell:g} s)")
        elif self.stalled and not stalled:
            self.get_logger().info("moving again")
        if stalled != self.stalled:
            self.stalled = stalled
            self.stalled_pub.publish(Bool(data=stalled))

    def command_time(self, msg: Odometry | None) -> float:
        """When a command goes out, for the acceleration limits: its odom's stamp in
        lockstep (the simulator's steps), the node's clock in real time."""
        if self.lockstep and msg is not None:
            return stamp_ns(msg.header.stamp) * 1e-9
        return self.get_clock().now().nanoseconds * 1e-9

    def publish(self, msg: Odometry | None, sub: Subsystem | None,
                result: tuple[tuple[float, float], float] | None,
                pose: State) -> Twist | TwistStamped:
        """cmd_vel for `result` (control, L_p), zero for None; never a non-finite value.

        A command other than the target's zero keeps to the acceleration limits; a zero
        command is not limited.
        """
        if result is None or self.arrived:
            self.ramp.stopped()
            self.guard.scale = 1.0
        else:
            control = self.ramp.limited(result[0], self.command_time(msg), self.scenario.limits,
                                        self.system.model, self.scenario.integration.dt,
                                        lambda c: self.guard.scaled(self.system, pose, c))
            result = (control, result[1])
        lx, ly, wz = ZERO_TWIST if result is None else self.law.body_twist(result[0], pose[2])
        twist = Twist()
        twist.linear.x, twist.linear.y, twist.angular.z = lx, ly, wz
        out: Twist | TwistStamped = twist
        if self.stamped:
            out = TwistStamped(twist=twist)
            if msg is not None:
                out.header.stamp = msg.header.stamp
            else:
                out.header.stamp = self.get_clock().now().to_msg()
            out.header.frame_id = "base_link"
        self.cmd_pub.publish(out)
        if sub is not None and result is not None:
            self.lyapunov_pub.publish(Float64(data=result[1]))
            self.subsystem_pub.publish(Int32(data=sub.p))
            self.guard_pub.publish(Float64(data=self.guard.scale))
        return out

    def watchdog(self) -> None:
        age = self.odom_watch.expired(*self.times())
        if age is not None:
            self.get_logger().warning(f"odom: none for {age:.2f} s (odom_timeout "
                                      f"{self.odom_watch.timeout:g} s); commanding zero")
            self.publish(None, None, None, (0.0, 0.0, 0.0))


def main(args: Sequence[str] | None = None) -> None:
    sys.exit(run_node("controller", Controller, args))


if __name__ == "__main__":
    main()
