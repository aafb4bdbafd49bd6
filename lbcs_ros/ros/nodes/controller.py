# SPDX-License-Identifier: Apache-2.0
"""controller: the laws (16)/(27) or (43)/(46) on odometry and the action landmark.

Publishes `cmd_vel` (Twist, or TwistStamped stamped with the odom it answers),
`lbcs/lyapunov` (the active L_p), `lbcs/subsystem` (the paper's p; 0 = no action landmark),
`lbcs/guard_scale`, one of each per command, and `lbcs/stalled` (`lbcs_ros.ros.controller_io`).
Other robots' odometry (`other_robots`) and lbcs/tracks are moving obstacles
(`lbcs_ros.ros.movers_io`).
In lockstep it computes each odom stamp's command once, pairing odom and action landmark by
stamp (an odom sent again: `lbcs_ros.runtime.pairing`); in real time it uses the latest
action landmark. Each plan of the detector is followed among the disks it was planned
among (lbcs/plan with its lbcs/obstacles: the map's and the scan's, in odom; the detector
re-expresses what is kept in map and plans again, so nothing here reads /tf). Odometry is
acted on only while one publisher sends it
(`lbcs_ros.runtime.odometry`); a watchdog commands zero once when odometry is older than
`odom_timeout`; NaN or inf odometry is ignored. The command path (`v_max`, acceleration
limits, guard, target, stall watch, the detector's plans) is `lbcs_ros.runtime.control`.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from geometry_msgs.msg import PointStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import TimeReference

from lbcs_ros.core import Subsystem
from lbcs_ros.core.vehicles import State
from lbcs_ros.ros.controller_io import (
    ControllerOutputs,
    PlanInputsIn,
    declare_controller,
    speed_limit,
)
from lbcs_ros.ros.poses import checked_pose
from lbcs_ros.ros.qos import STREAM_QOS
from lbcs_ros.ros.runner import CallbackTimes, run_node, timed
from lbcs_ros.runtime.control import ControlPath, LatestLandmark, Note
from lbcs_ros.runtime.odometry import OdomTrust
from lbcs_ros.runtime.pairing import LockstepPairing, Ready
from lbcs_ros.runtime.stamps import stamp_ns
from lbcs_ros.scenario import Scenario


class Controller(Node):
    def __init__(self) -> None:
        super().__init__("controller")
        odom_qos = declare_controller(self)
        self.path = ControlPath(self.params.scenario, speed_limit(self.v_max, self.max_speed),
                                self.movers_in.movers)
        self.callback_times = CallbackTimes(self, "odom, action_landmark and lbcs/plan_stamp")
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.landmark = LatestLandmark(self.landmark_watch, self.times)  # real time
        self.pairing: LockstepPairing[tuple[Odometry, State], Twist | TwistStamped] = (
            LockstepPairing())
        self.out = ControllerOutputs(self, self.stamped)
        self.trust = OdomTrust()
        self.odom_sub = self.create_subscription(Odometry, "odom", self.on_odom,
                                                 STREAM_QOS if self.lockstep else odom_qos)
        self.create_subscription(PointStamped, "action_landmark", self.on_landmark, STREAM_QOS)
        self.plan_in = PlanInputsIn(self)
        self.stamp_sub = self.create_subscription(TimeReference, "lbcs/plan_stamp",
                                                  self.on_plan_stamp, STREAM_QOS)
        if not self.lockstep:
            # On the wall clock: with use_sim_time, a dead /clock stops timers on ROS time.
            self.create_timer(0.05, self.watchdog, clock=self.wall)
        scenario = self.params.scenario
        self.get_logger().info(
            f"{scenario.name}: {scenario.model} laws, v_max {self.v_max:g}, "
            f"{'lockstep' if self.lockstep else 'real time'}, "
            f"cmd_vel as {'TwistStamped' if self.stamped else 'Twist'}")

    def rebuild(self, scenario: Scenario) -> None:
        self.path.rebuild(scenario, speed_limit(self.v_max, self.max_speed))

    def set_v_max(self, value: float) -> None:
        self.v_max = value
        self.rebuild(self.params.scenario)

    def times(self) -> tuple[float, float]:
        """(node clock, wall clock) in seconds, for the watchdogs."""
        return self.get_clock().now().nanoseconds * 1e-9, self.wall.now().nanoseconds * 1e-9

    @timed
    def on_odom(self, msg: Odometry) -> None:
        pose = checked_pose(self, msg, self.offset)
        if pose is None:
            return
        self.movers_in.own_odometry(msg)
        if self.odom_watch.heard(*self.times()):
            self.get_logger().info("odom: receiving again")
        heard = self.trust.heard(stamp_ns(msg.header.stamp), self.odom_sub.get_publisher_count())
        if heard.text is not None:
            self.get_logger().warning(heard.text)
        if not heard.trusted:
            # zero: whose pose this is is not known
            self.out.publish(msg.header.stamp, self.path.zero())
            return
        if heard.restart:
            self.pairing = LockstepPairing()
            self.path.restart()
        if self.lockstep:
            key = stamp_ns(msg.header.stamp)
            if self.pairing.answered(key):
                again = self.pairing.again(key, self.stamped, self.out.cmd.get_subscription_count())
                if again is not None:
                    self.out.cmd.publish(again)
            else:
                self.answer(self.pairing.odom(key, (msg, pose)))
            return
        sub, notes = self.landmark.usable()
        self.say(notes)
        if sub is None:
            self.out.publish(msg.header.stamp, self.path.zero())
        else:
            self.command(msg, pose, sub)

    @timed
    def on_landmark(self, msg: PointStamped) -> None:
        key = stamp_ns(msg.header.stamp)
        if self.lockstep and self.pairing.answered(key):
            return
        if not self.path.plans.stamped and self.stamp_sub.get_publisher_count() > 0:
            self.path.plans.expect_stamps()
        self.take(self.path.plans.add_landmark(key, msg.point.x, msg.point.y))

    @timed
    def on_plan_stamp(self, msg: TimeReference) -> None:
        key = stamp_ns(msg.header.stamp)
        if not (self.lockstep and self.pairing.answered(key)):
            self.take(self.path.plans.add_stamp(key, stamp_ns(msg.time_ref)))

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
                self.say([self.path.follow(ident, system), self.landmark.heard(sub)])
                continue
            if not self.pairing.answered(key):
                self.answer(self.pairing.landmark(r))

    def say(self, notes: Sequence[Note | None]) -> None:
        # One call site per kind of line: rclpy keys a line's severity and throttle by it.
        for note in filter(None, notes):
            if note.throttled:
                self.get_logger().warning(note.text, throttle_duration_sec=5.0)
            elif note.level == "warning":
                self.get_logger().warning(note.text)
            else:
                self.get_logger().info(note.text)

    def answer(self, pair: tuple[tuple[Odometry, State], Ready] | None) -> None:
        """Lockstep: the command for an odom and its action landmark, in that one's plan."""
        if pair is None or self.movers_in.hold(stamp_ns(pair[0][0].header.stamp) * 1e-9,
                                               pair, self.answer):
            return  # no pair yet, or another robot is behind this step (ros.movers_io)
        (msg, pose), ready = pair
        assert ready.sub is not None
        self.say([self.path.follow(ready.ident, ready.system)])
        # Counted before publishing: a reader matched while it went out may have missed it
        # (volatile), and is then answered when odom k comes again. Counted after, such a
        # reader was taken as served, and a lockstep simulator waited for odom k forever.
        matched = self.out.cmd.get_subscription_count()
        self.pairing.answer(ready.key, self.command(msg, pose, ready.sub), matched)

    def command(self, msg: Odometry, pose: State, sub: Subsystem) -> Twist | TwistStamped:
        t = stamp_ns(msg.header.stamp) * 1e-9
        # The limits' clock: the odom stamps in lockstep (the steps), else the node's clock.
        now = t if self.lockstep else self.get_clock().now().nanoseconds * 1e-9
        out = self.path.command(pose, sub, t, now)
        self.say(out.notes)
        return self.out.publish(msg.header.stamp, out, sub.p)

    def watchdog(self) -> None:
        age = self.odom_watch.expired(*self.times())
        if age is not None:
            self.get_logger().warning(f"odom: none for {age:.2f} s (odom_timeout "
                                      f"{self.odom_watch.timeout:g} s); commanding zero")
            self.out.publish(None, self.path.zero())


def main(args: Sequence[str] | None = None) -> None:
    sys.exit(run_node("controller", Controller, args))


if __name__ == "__main__":
    main()
