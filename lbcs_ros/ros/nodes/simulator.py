# SPDX-License-Identifier: Apache-2.0
"""simulator: integrates the car (41) or the point mass (5) from cmd_vel, publishes odom.

Two clock modes:
- real time: a timer at `rate` Hz (sped up by `time_scale`) holds the latest cmd_vel for
  one period (zero-order hold) and publishes `odom` and `/clock`;
- lockstep: odom for step k is published, and step k is integrated only once the command
  computed from that odom has arrived, so the whole pipeline is deterministic and equals
  `lbcs simulate --mode sampled`.

It follows the landmark detector's plans (`lbcs/plan`): a goal's target is where the run
finishes, and its landmarks are in the world markers.

After the finish (the target, or t_final) without `exit_on_finish`, the real-time simulator
holds the vehicle still and goes on publishing its odometry: a robot that arrived still has
odometry, and a goal's plan comes into force at the next odom stamp, so a goal sent later is
taken and the run goes on to it (a new t_final from then). A collision ends the run for good.
In lockstep the finish ends the run (it is `lbcs simulate --mode sampled`'s twin).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence

from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry, Path
from rclpy.node import Node
from rclpy.timer import Timer
from rosgraph_msgs.msg import Clock
from visualization_msgs.msg import MarkerArray

from lbcs_ros.core import ScenarioError
from lbcs_ros.core.frames import yaw_to_quaternion
from lbcs_ros.core.vehicles import State
from lbcs_ros.planning.landmarks import plan_scenario
from lbcs_ros.ros import markers
from lbcs_ros.ros.cmd_vel import declare_stamped
from lbcs_ros.ros.params import NodeParameters
from lbcs_ros.ros.plan_messages import PLAN_QOS
from lbcs_ros.ros.poses import seconds_to_stamp
from lbcs_ros.ros.qos import LATCHED_QOS, STREAM_QOS
from lbcs_ros.ros.runner import CallbackTimes, run_node, timed, wait_for_acknowledgements
from lbcs_ros.ros.scenario_params import ScenarioParameters
from lbcs_ros.ros.tf import TfBroadcaster
from lbcs_ros.runtime.goals import plan_inputs
from lbcs_ros.runtime.lockstep import UnstampedAnswers
from lbcs_ros.runtime.plant import Plant
from lbcs_ros.runtime.safety import ZERO_TWIST, CommandHold, finite_twist
from lbcs_ros.runtime.stamps import stamp_ns

# exit_on_finish: wall s to wait for the subscribers to acknowledge the final state.
_EXIT_ACK_TIMEOUT = 5.0


class Simulator(Node):
    def __init__(self) -> None:
        super().__init__("simulator")
        params = self.node_params = NodeParameters(self)
        self.params = ScenarioParameters(params)
        scenario = self.params.scenario
        self.scenario = scenario
        self.system = scenario.build_system()
        rate = params.declare("rate", 1.0 / scenario.integration.dt,
                              "steps per second of simulated time (default 1 / integration.dt)",
                              lo=0.0, hi=1e6, lo_open=True)
        self.dt = 1.0 / rate
        self.lockstep = bool(params.declare(
            "lockstep", False, "integrate step k only after the command for odom k"))
        self.time_scale = params.declare(
            "time_scale", 1.0, "real-time mode: simulated s per wall s", lo=0.0, hi=1000.0,
            lo_open=True, on_change=self.set_time_scale)
        self.publish_clock = bool(params.declare(
            "publish_clock", True, "publish /clock",
            on_change=lambda v: setattr(self, "publish_clock", v)))
        # Start-up only: odom, /tf and the markers are all stamped with these frames.
        self.frame_id = params.declare("frame_id", "odom", "odometry frame (REP 105)")
        self.child_frame_id = params.declare("child_frame_id", "base_link", "body frame")
        stamped = declare_stamped(self)
        self.peers = params.declare(
            "wait_for_subscribers", 2, "odom subscribers (and a cmd_vel publisher) to wait for "
            "before step 0; 0 starts at once", lo=0, hi=1000)
        self.clock_peers = params.declare(
            "wait_for_clock_subscribers", 0, "/clock subscribers (e.g. a recorder) to wait "
            "for too", lo=0, hi=1000)
        # DDS matches the two ends of a topic separately: the far end of a link that looks
        # connected from here can lag, and what is sent before it catches up is lost.
        self.start_delay = params.declare(
            "start_delay", 0.5, "s from the pipeline looking connected to step 0", lo=0.0,
            hi=3600.0)
        self.resend_after = params.declare(
            "lockstep_resend", 1.0, "lockstep: republish odom k if no command after this (s)",
            lo=0.0, hi=3600.0, lo_open=True, on_change=lambda v: setattr(self, "resend_after", v))
        self.hold = CommandHold(
            params.declare("cmd_vel_timeout", 0.5, "real time: hold the vehicle still when "
                           "the newest cmd_vel is older than this (wall s; 0 = never)",
                           lo=0.0, hi=3600.0,
                           on_change=lambda v: setattr(self.hold, "timeout", v)),
            params.declare("command_wait", 0.2, "real time: a step waits up to this long "
                           "(wall s) for the command answering the odom before it; 0 = a "
                           "free-running clock", lo=0.0, hi=60.0,
                           on_change=lambda v: setattr(self.hold, "wait", v)))
        self.exit_on_finish = bool(params.declare(
            "exit_on_finish", False, "exit once t_final or the target is reached",
            on_change=lambda v: setattr(self, "exit_on_finish", v)))
        marker_rate = params.declare(
            "marker_rate", 5.0, "world marker updates per wall s (Hz)", lo=0.0, hi=1000.0,
            lo_open=True, on_change=self.set_marker_rate)
        self.tf = self.declare_tf(params)
        params.refuse_unknown_overrides()

        self.callback_times = CallbackTimes(self, "cmd_vel")
        self.plant = Plant(self.system, scenario.start, self.dt,
                           scenario.integration.t_final, scenario.integration.stop_at_target)
        self.twist = ZERO_TWIST  # what the step being taken applies
        self.finished = False
        self.crashed = False
        self.stood_at = -math.inf  # wall s of the last odometry published standing still
        self.started = False
        self.connected_since: float | None = None
        self.waiting_since = 0.0
        self.waiting_logged = False
        self.last_standing = -math.inf
        self.step_timer: Timer | None = None

        self.odom_pub = self.create_publisher(Odometry, "odom", STREAM_QOS)
        self.odom_msg = Odometry()
        self.odom_msg.header.frame_id = self.frame_id
        self.odom_msg.child_frame_id = self.child_frame_id
        self.clock_pub = self.create_publisher(Clock, "/clock", STREAM_QOS)
        self.marker_pub = self.create_publisher(MarkerArray, "lbcs/world_markers", LATCHED_QOS)
        self.cmd_type = TwistStamped if stamped else Twist
        self.answers = UnstampedAnswers() if self.lockstep and not stamped else None
        self.cmd_sub = self.create_subscription(self.cmd_type, "cmd_vel", self.on_cmd_vel,
                                                STREAM_QOS)
        self.world = markers.world_markers(scenario, seconds_to_stamp(0.0), self.frame_id)
        self.plan_ident = 0
        self.create_subscription(Path, "lbcs/plan", self.on_plan, PLAN_QOS)
        self.marker_timer = self.create_timer(1.0 / marker_rate, self.publish_markers)
        self.create_timer(0.05, self.watch)
        self.get_logger().info(
            f"{scenario.name}: {scenario.model} from ({scenario.start[0]:g}, "
            f"{scenario.start[1]:g}, {scenario.start[2]:g}), dt {self.dt:g} s, "
            + ("lockstep" if self.lockstep else f"real time x{self.time_scale:g}"))

    # --- run-time parameters ----------------------------------------------------------

    def set_time_scale(self, value: float) -> None:
        self.time_scale = value
        if self.step_timer is not None:
            self.destroy_timer(self.step_timer)
            self.step_timer = self.create_timer(self.dt / value, self.tick)

    def set_marker_rate(self, value: float) -> None:
        self.destroy_timer(self.marker_timer)
        self.marker_timer = self.create_timer(1.0 / value, self.publish_markers)

    def declare_tf(self, params: NodeParameters) -> TfBroadcaster | None:
        # Declared whatever the first says, so that an override of another is not unknown.
        publish = params.declare("publish_tf", True, "broadcast frame_id -> child_frame_id on /tf")
        map_frame = params.declare("map_frame_id", "map", "map frame (REP 105)")
        with_map = params.declare("publish_map_odom_tf", False,
                                  "also an identity map_frame_id -> frame_id on /tf_static")
        if not publish:
            return None
        return TfBroadcaster(self, self.frame_id, self.child_frame_id,
                             map_frame if with_map else None)

    # --- stepping ---------------------------------------------------------------------

    @property
    def t(self) -> float:
        return self.plant.t

    @property
    def state(self) -> State:
        return self.plant.state

    def tick(self) -> None:
        """Real time: advance one period with the latest command held (once it is in)."""
        if self.finished:
            now = time.monotonic()
            # Standing still: time goes on, and so does the odometry, at most at the rate of
            # time_scale 1 (a fast run standing must not keep the machine busy).
            if not self.crashed and now - self.stood_at >= self.dt:
                self.stood_at = now
                self.plant.stand()
                self.publish_odom(awaits_answer=False)
            return
        now = time.monotonic()
        if not self.hold.ready(now, self.cmd_sub.get_publisher_count() > 0):
            return  # the answer to the last odom is late: the clock waits for it
        self.twist, event = self.hold.current(now)
        if event == "timeout":
            self.get_logger().warning(
                f"cmd_vel: none for {self.hold.timeout:g} s (cmd_vel_timeout) at t = "
                f"{self.t:g} s; holding the vehicle still")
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
        self.plant.step(self.twist)
        self.publish_odom()
        self.check_finished()

    def check_finished(self) -> None:
        status = self.plant.status()
        if status is None:
            return
        self.finished = True
        self.crashed = status == "collision"
        self.twist = ZERO_TWIST
        if status == "collision":
            self.get_logger().error(f"t = {self.t:g} s: the step entered "
                                    f"obstacles[{self.plant.hit}]")
        self.get_logger().info(
            f"finished at t = {self.t:g} s: {self.plant.verdict(status)}; pose "
            f"({self.state[0]:.4f}, {self.state[1]:.4f}, {self.state[2]:.4f}), "
            f"distance {self.system.distance_to_target(self.state):.4f}")
        self.publish_markers()
        if self.exit_on_finish:
            # The final odom is the run's result: it must reach every subscriber before the
            # process, and with it the writer that would resend it, is gone.
            late = wait_for_acknowledgements(
                [self.odom_pub, self.clock_pub, self.marker_pub,
                 None if self.tf is None else self.tf.pub], _EXIT_ACK_TIMEOUT)
            if late:
                self.get_logger().warning(
                    f"exiting with the last {', '.join(late)} not acknowledged by every "
                    f"subscriber within {_EXIT_ACK_TIMEOUT:g} s")
            raise SystemExit(0 if status == "reached" else 1)

    @timed
    def on_cmd_vel(self, msg: Twist | TwistStamped) -> None:
        twist = msg.twist if isinstance(msg, TwistStamped) else msg
        values = (twist.linear.x, twist.linear.y, twist.angular.z)
        if not finite_twist(values):
            self.get_logger().warning("cmd_vel: ignoring a command with NaN or inf",
                                      throttle_duration_sec=5.0)
            return
        for_this_step = not isinstance(msg, TwistStamped) or stamp_ns(
            msg.header.stamp) == stamp_ns(seconds_to_stamp(self.t))
        if not self.lockstep:
            if for_this_step:
                self.hold.command(values, time.monotonic())
            else:  # an answer to an earlier step: newest command, but not this step's
                self.hold.twist = values
            return
        if not self.started or self.finished or not for_this_step:
            return
        if self.answers is not None and not self.answers.take(values):
            return  # step k's answer sent again, after step k's odom was
        self.twist = values
        self.advance()

    def on_plan(self, msg: Path) -> None:
        """A goal's plan: its target ends the run (the vehicle and its world stay)."""
        inputs = plan_inputs(msg)
        if inputs is None or inputs[0] <= self.plan_ident:
            return  # the scenario's own plan, or not newer than the one followed
        ident, start, goal = inputs
        try:
            planned = plan_scenario(self.params.scenario, start, goal)
        except ScenarioError as exc:
            self.get_logger().error(f"lbcs/plan of t = {ident * 1e-9:.3f} s: {exc}")
            return
        self.plan_ident = ident
        self.scenario = planned
        self.system = self.plant.system = planned.build_system()
        self.world = markers.world_markers(planned, seconds_to_stamp(self.t), self.frame_id)
        self.get_logger().info(f"t = {self.t:g} s: the target is now ({goal[0]:g}, "
                               f"{goal[1]:g}) (lbcs/plan of t = {ident * 1e-9:.3f} s)")
        if self.finished and not self.crashed and not self.lockstep:
            self.finished = False
            self.plant.go_on(self.params.scenario.integration.t_final)
            self.get_logger().info(f"t = {self.t:g} s: moving again, to the new target")

    def connected(self) -> bool:
        if self.clock_pub.get_subscription_count() < self.clock_peers:
            return False
        return self.peers == 0 or (self.odom_pub.get_subscription_count() >= self.peers
                                   and self.cmd_sub.get_publisher_count() > 0)

    def wait_for_pipeline(self) -> None:
        """Before step 0: say once what is missing; in real time, stand still and say where."""
        if not self.waiting_logged:
            self.waiting_logged = True
            self.get_logger().info(
                f"waiting for {self.peers} odom subscriber(s) and a cmd_vel publisher"
                + (f" and {self.clock_peers} /clock subscriber(s)" if self.clock_peers else "")
                + f" (have {self.odom_pub.get_subscription_count()}, "
                f"{self.cmd_sub.get_publisher_count()}"
                + (f", {self.clock_pub.get_subscription_count()}" if self.clock_peers else "")
                + ")" + ("" if self.lockstep else "; publishing the start pose, standing still"))
        now = time.monotonic()
        if not self.lockstep and now - self.last_standing >= 1.0:
            self.last_standing = now
            self.publish_odom(awaits_answer=False)

    def watch(self) -> None:
        """Start once the pipeline is connected; in lockstep, republish odom k if late."""
        if not self.started:
            if not self.connected():
                self.connected_since = None
                self.wait_for_pipeline()
                return
            now = time.monotonic()
            if self.connected_since is None:
                self.connected_since = now
            if self.peers == 0 or now - self.connected_since >= self.start_delay:
                self.start()
            return
        late = time.monotonic() - self.waiting_since > self.resend_after
        if self.lockstep and not self.finished and late:
            self.get_logger().warning(f"lockstep: no command for t = {self.t:g} s yet; "
                                      "republishing odom", throttle_duration_sec=5.0)
            self.publish_odom()

    # --- output -------------------------------------------------------------------------

    def publish_odom(self, awaits_answer: bool = True) -> None:
        x, y, yaw = self.state
        stamp = seconds_to_stamp(self.t)
        msg = self.odom_msg  # one message, refilled: building an Odometry costs ~50 us
        msg.header.stamp = stamp
        msg.pose.pose.position.x = x
        msg.pose.pose.position.y = y
        q = yaw_to_quaternion(yaw)
        o = msg.pose.pose.orientation
        o.x, o.y, o.z, o.w = q
        # Twist of base_link in base_link: the held command; for the car the centre moves
        # at (v, eta w / 2) in the body frame, by (41).
        lx, ly, wz = self.twist
        if self.scenario.car is not None:
            ly = 0.5 * self.scenario.car.eta * wz
        msg.twist.twist.linear.x, msg.twist.twist.linear.y = lx, ly
        msg.twist.twist.angular.z = wz
        if self.publish_clock:
            self.clock_pub.publish(Clock(clock=stamp))
        if self.tf is not None:  # before odom: a user of odom k finds its transform
            self.tf.publish(stamp, x, y, q)
        self.odom_pub.publish(msg)
        self.waiting_since = time.monotonic()
        if awaits_answer:
            self.hold.asked(self.waiting_since)
            if self.answers is not None:
                self.answers.odom_sent()

    def publish_markers(self) -> None:
        stamp = seconds_to_stamp(self.t)
        vehicle = markers.vehicle_markers(self.scenario, self.state, stamp, self.plant.trajectory,
                                          self.frame_id)
        self.marker_pub.publish(markers.as_array(self.world + vehicle))


def main(args: Sequence[str] | None = None) -> None:
    sys.exit(run_node("simulator", Simulator, args))


if __name__ == "__main__":
    main()
