# SPDX-License-Identifier: Apache-2.0
"""simulator: integrates the car (41) or the point mass (5) from cmd_vel, publishes odom.

In real time a timer at `rate` Hz (times `time_scale`) holds the latest cmd_vel for a period
(zero-order hold, `runtime.safety.CommandHold`); in lockstep step k is integrated once odom
k's command is in, as `lbcs simulate --mode sampled` (`runtime.lockstep`). It follows the
detector's plans (`lbcs/plan`), after the finish too (docs/ros.md: goals after arrival).
The scenario's moving obstacles move with its time (`runtime.sim_world`)."""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence

from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Path
from rclpy.node import Node
from rclpy.timer import Timer

from lbcs_ros.core import ScenarioError
from lbcs_ros.planning.landmarks import plan_scenario
from lbcs_ros.ros.plan_messages import PLAN_QOS
from lbcs_ros.ros.poses import seconds_to_stamp
from lbcs_ros.ros.qos import STREAM_QOS
from lbcs_ros.ros.runner import CallbackTimes, retimed, run_node, timed
from lbcs_ros.ros.simulator_io import SimulatorOutputs, declare_simulator
from lbcs_ros.runtime.goals import aimed, plan_inputs
from lbcs_ros.runtime.lockstep import UnstampedAnswers
from lbcs_ros.runtime.plant import Plant
from lbcs_ros.runtime.safety import ZERO_TWIST, finite_twist
from lbcs_ros.runtime.stamps import stamp_ns


class Simulator(Node):
    def __init__(self) -> None:
        super().__init__("simulator")
        stamped, marker_rate = declare_simulator(self)
        scenario = self.scenario
        self.callback_times = CallbackTimes(self, "cmd_vel")
        self.plant = Plant(scenario.build_system(), scenario.start, self.dt,
                           scenario.integration.t_final, scenario.integration.stop_at_target,
                           self.sensors.world, self.sensors.laser)
        self.twist = ZERO_TWIST  # what the step being taken applies
        self.started = self.finished = self.crashed = self.standing = False
        self.stood_at = -math.inf  # wall s of the last odometry published standing still
        self.waiting_since = 0.0  # wall s of the odom last published
        self.step_timer: Timer | None = None
        self.out = SimulatorOutputs(self, self.frame_id, self.child_frame_id, self.tf)
        self.answers = UnstampedAnswers() if self.lockstep and not stamped else None
        self.cmd_sub = self.create_subscription(TwistStamped if stamped else Twist, "cmd_vel",
                                                self.on_cmd_vel, STREAM_QOS)
        self.out.set_world(scenario, 0.0)
        self.plan_ident = 0  # the goal's plan followed (0: the scenario's)
        self.create_subscription(Path, "lbcs/plan", self.on_plan, PLAN_QOS)
        self.marker_timer = self.create_timer(1.0 / marker_rate, self.publish_markers)
        self.create_timer(0.05, self.watch)
        x0, y0, theta0 = scenario.start
        mode = "lockstep" if self.lockstep else f"real time x{self.time_scale:g}"
        self.get_logger().info(f"{scenario.name}: {scenario.model} from ({x0:g}, {y0:g}, "
                               f"{theta0:g}), dt {self.dt:g} s, {mode}")

    def set_time_scale(self, value: float) -> None:
        self.time_scale = value
        self.step_timer = retimed(self, self.step_timer, self.dt / value, self.tick)

    def set_marker_rate(self, value: float) -> None:
        self.marker_timer = retimed(self, self.marker_timer, 1.0 / value, self.publish_markers)

    def tick(self) -> None:
        """Real time: advance one period with the latest command held (once it is in)."""
        now = time.monotonic()
        if self.finished:
            # Standing still: time goes on, and so does the odometry, at most at the rate of
            # time_scale 1 (a fast run standing must not keep the machine busy).
            if not self.crashed and now - self.stood_at >= self.dt:
                self.stood_at = now
                self.out.publish_scans(self.plant.stand())
                self.publish_odom(awaits_answer=False)
                self.check_finished()  # a moving obstacle may strike the standing robot
            return
        if not self.hold.ready(now, self.cmd_sub.get_publisher_count() > 0):
            return  # the answer to the last odom is late: the clock waits for it
        self.twist, event = self.hold.current(now)
        if event == "timeout":
            self.get_logger().warning(
                f"cmd_vel: none for {self.hold.timeout:g} s (cmd_vel_timeout) at t = "
                f"{self.plant.t:g} s; holding the vehicle still")
        elif event == "resumed":
            self.get_logger().info("cmd_vel: receiving again")
        self.advance()

    def start(self) -> None:
        self.started = True
        self.get_logger().info("pipeline connected, starting")
        self.publish_odom()
        if not self.lockstep:
            self.step_timer = self.create_timer(self.dt / self.time_scale, self.tick)

    def advance(self) -> None:
        self.out.publish_scans(self.plant.step(self.twist))
        self.publish_odom()
        self.check_finished()

    def check_finished(self) -> None:
        status = self.plant.status()
        if status is None or (self.finished and status != "collision"):
            return  # going on, or standing after the finish
        self.finished, self.crashed, self.twist = True, status == "collision", ZERO_TWIST
        if status == "collision":
            self.get_logger().error(self.plant.collision())
        self.get_logger().info(self.plant.summary(status))
        self.publish_markers()
        if self.exit_on_finish:
            self.out.exit(0 if status == "reached" else 1)

    @timed
    def on_cmd_vel(self, msg: Twist | TwistStamped) -> None:
        twist = msg.twist if isinstance(msg, TwistStamped) else msg
        values = (twist.linear.x, twist.linear.y, twist.angular.z)
        if not finite_twist(values):
            self.get_logger().warning("cmd_vel: ignoring a command with NaN or inf",
                                      throttle_duration_sec=5.0)
            return
        for_this_step = not isinstance(msg, TwistStamped) or stamp_ns(
            msg.header.stamp) == stamp_ns(seconds_to_stamp(self.plant.t))
        if not self.lockstep:
            self.hold.command(values, time.monotonic(), for_this_step)
            return
        if not self.started or self.crashed or not for_this_step:
            return
        if self.answers is not None and not self.answers.take(values):
            return  # step k's answer sent again, after step k's odom was
        self.twist, self.standing = values, self.finished  # standing: watch takes the step
        if not self.standing:
            self.advance()

    def on_plan(self, msg: Path) -> None:
        """A goal's plan: its target ends the run (the vehicle and its world stay)."""
        inputs = plan_inputs(msg)
        if inputs is None or inputs[0] <= self.plan_ident:
            return  # the scenario's own plan, or not newer than the one followed
        ident, start, goal, radius = inputs
        try:
            planned = plan_scenario(aimed(self.params.scenario, radius), start, goal)
        except ScenarioError as exc:
            self.get_logger().error(f"lbcs/plan of t = {ident * 1e-9:.3f} s: {exc}")
            return
        self.plan_ident, self.scenario = ident, planned
        self.plant.system = planned.build_system()
        self.out.set_world(planned, self.plant.t)
        self.get_logger().info(f"t = {self.plant.t:g} s: the target is now ({goal[0]:g}, "
                               f"{goal[1]:g}) (lbcs/plan of t = {ident * 1e-9:.3f} s)")
        if self.finished and not self.crashed:
            self.finished = False
            self.plant.go_on(self.params.scenario.integration.t_final)
            self.get_logger().info(f"t = {self.plant.t:g} s: moving again, to the new target")

    def watch(self) -> None:
        """Start once the pipeline is connected; in lockstep, step standing, resend if late."""
        if not self.started:
            poll = self.gate.poll(time.monotonic(), self.out.odom.get_subscription_count(),
                                  self.cmd_sub.get_publisher_count(),
                                  self.out.clock.get_subscription_count())
            if poll.text is not None:
                self.get_logger().info(poll.text)
            if poll.stand:
                self.publish_odom(awaits_answer=False)
            if poll.start:
                self.start()
            return
        if self.standing:
            self.standing = False
            self.advance()
        late = time.monotonic() - self.waiting_since > self.resend_after
        if self.lockstep and not self.crashed and late:
            self.get_logger().warning(f"lockstep: no command for t = {self.plant.t:g} s yet; "
                                      "republishing odom", throttle_duration_sec=5.0)
            self.publish_odom()

    def publish_odom(self, awaits_answer: bool = True) -> None:
        self.out.publish_odom(self.plant.t, self.plant.state, self.twist, self.scenario.car,
                              self.publish_clock)
        self.waiting_since = time.monotonic()
        if awaits_answer:
            self.hold.asked(self.waiting_since)
            if self.answers is not None:
                self.answers.odom_sent()

    def publish_markers(self) -> None:
        self.out.publish_markers(self.scenario, self.plant)


def main(args: Sequence[str] | None = None) -> None:
    sys.exit(run_node("simulator", Simulator, args))


if __name__ == "__main__":
    main()
