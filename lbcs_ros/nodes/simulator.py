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
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence

from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry, Path
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from visualization_msgs.msg import MarkerArray

from lbcs_ros.core import ScenarioError
from lbcs_ros.core.frames import yaw_to_quaternion
from lbcs_ros.core.integration import plant_step, segment_hits_obstacle
from lbcs_ros.core.scenario import plan_scenario
from lbcs_ros.core.vehicles import State
from lbcs_ros.nodes import markers
from lbcs_ros.nodes.common import (
    LATCHED_QOS,
    STREAM_QOS,
    CallbackTimes,
    ScenarioParameters,
    declare,
    declare_stamped,
    non_negative,
    positive,
    run_node,
    seconds_to_stamp,
    stamp_ns,
)
from lbcs_ros.nodes.plan_messages import PLAN_QOS
from lbcs_ros.nodes.plans import plan_inputs
from lbcs_ros.nodes.tf import TfBroadcaster

_MAX_TRAJECTORY_POINTS = 2000


class Simulator(Node):
    def __init__(self) -> None:
        super().__init__("simulator")
        self.params = ScenarioParameters(self)
        scenario = self.params.scenario
        self.scenario = scenario
        self.system = scenario.build_system()
        rate = declare(self, "rate", 1.0 / scenario.integration.dt,
                       "steps per second of simulated time (default 1 / integration.dt)",
                       positive)
        self.dt = 1.0 / rate
        self.lockstep = bool(declare(self, "lockstep", False,
                                     "integrate step k only after the command for odom k"))
        time_scale = declare(self, "time_scale", 1.0, "real-time mode: simulated s per wall s",
                             positive)
        self.publish_clock = bool(declare(self, "publish_clock", True, "publish /clock"))
        self.frame_id = declare(self, "frame_id", "odom", "odometry frame (REP 105)")
        self.child_frame_id = declare(self, "child_frame_id", "base_link", "body frame")
        stamped = declare_stamped(self)
        self.peers = declare(self, "wait_for_subscribers", 2,
                             "odom subscribers (and a cmd_vel publisher) to wait for before "
                             "step 0; 0 starts at once", non_negative)
        self.clock_peers = declare(self, "wait_for_clock_subscribers", 0,
                                   "/clock subscribers (e.g. a recorder) to wait for too",
                                   non_negative)
        # DDS matches the two ends of a topic separately: the far end of a link that looks
        # connected from here can lag, and what is sent before it catches up is lost.
        self.start_delay = declare(self, "start_delay", 0.5,
                                   "s from the pipeline looking connected to step 0",
                                   non_negative)
        self.resend_after = declare(self, "lockstep_resend", 1.0,
                                    "lockstep: republish odom k if no command after this (s)",
                                    positive)
        self.exit_on_finish = bool(declare(self, "exit_on_finish", False,
                                           "exit once t_final or the target is reached"))
        marker_rate = declare(self, "marker_rate", 5.0, "world marker updates per wall s",
                              positive)
        self.tf = self.declare_tf()

        self.callback_times = CallbackTimes(self, "cmd_vel")
        self.state: State = scenario.start
        self.k = 0
        self.last_steps = round(scenario.integration.t_final / self.dt)
        self.twist = (0.0, 0.0, 0.0)  # zero until the first command arrives
        self.trajectory: list[tuple[float, float]] = [scenario.start[:2]]
        self.finished = False
        self.started = False
        self.connected_since: float | None = None
        self.waiting_since = 0.0
        self.time_scale = time_scale

        self.odom_pub = self.create_publisher(Odometry, "odom", STREAM_QOS)
        self.odom_msg = Odometry()
        self.odom_msg.header.frame_id = self.frame_id
        self.odom_msg.child_frame_id = self.child_frame_id
        self.clock_pub = self.create_publisher(Clock, "/clock", STREAM_QOS)
        self.marker_pub = self.create_publisher(MarkerArray, "lbcs/world_markers", LATCHED_QOS)
        self.cmd_type = TwistStamped if stamped else Twist
        self.cmd_sub = self.create_subscription(self.cmd_type, "cmd_vel", self.on_cmd_vel,
                                                STREAM_QOS)
        self.world = markers.world_markers(scenario, seconds_to_stamp(0.0), self.frame_id)
        self.plan_ident = 0
        self.create_subscription(Path, "lbcs/plan", self.on_plan, PLAN_QOS)
        self.create_timer(1.0 / marker_rate, self.publish_markers)
        self.create_timer(0.05, self.watch)
        self.get_logger().info(
            f"{scenario.name}: {scenario.model} from ({scenario.start[0]:g}, "
            f"{scenario.start[1]:g}, {scenario.start[2]:g}), dt {self.dt:g} s, "
            + ("lockstep" if self.lockstep else f"real time x{time_scale:g}"))

    def declare_tf(self) -> TfBroadcaster | None:
        if not declare(self, "publish_tf", True, "broadcast frame_id -> child_frame_id on /tf"):
            return None
        map_frame = declare(self, "map_frame_id", "map", "map frame (REP 105)")
        with_map = declare(self, "publish_map_odom_tf", False,
                           "also an identity map_frame_id -> frame_id on /tf_static")
        return TfBroadcaster(self, self.frame_id, self.child_frame_id,
                             map_frame if with_map else None)

    # --- stepping ---------------------------------------------------------------------

    @property
    def t(self) -> float:
        return self.k * self.dt

    def tick(self) -> None:
        """Real time: advance one period with the latest command held."""
        if not self.finished:
            self.advance()

    def start(self) -> None:
        self.started = True
        self.get_logger().info("pipeline connected, starting")
        self.publish_odom()
        if not self.lockstep:
            self.create_timer(self.dt / self.time_scale, self.tick)

    def advance(self) -> None:
        before = self.state
        self.state = plant_step(self.system, self.state, self.twist, self.dt)
        self.k += 1
        hit = segment_hits_obstacle(self.system, before, self.state)
        self.trajectory.append(self.state[:2])
        if len(self.trajectory) > _MAX_TRAJECTORY_POINTS:
            self.trajectory = [*self.trajectory[::2], self.trajectory[-1]]
        self.publish_odom()
        self.check_finished(hit)

    def check_finished(self, hit: int = -1) -> None:
        in_target = self.system.in_target(self.state)
        if hit < 0 and not (self.k >= self.last_steps or
                            (in_target and self.scenario.integration.stop_at_target)):
            return
        self.finished = True
        if hit >= 0:
            what = f"COLLISION with obstacles[{hit}]"
            self.get_logger().error(f"t = {self.t:g} s: the step entered obstacles[{hit}]")
        elif in_target:
            what = "reached the target"
        else:
            what = "t_final without reaching the target"
        self.get_logger().info(
            f"finished at t = {self.t:g} s: {what}; pose ({self.state[0]:.4f}, "
            f"{self.state[1]:.4f}, {self.state[2]:.4f}), "
            f"distance {self.system.distance_to_target(self.state):.4f}")
        self.publish_markers()
        if self.exit_on_finish:
            raise SystemExit(0 if in_target and hit < 0 else 1)

    def on_cmd_vel(self, msg: Twist | TwistStamped) -> None:
        with self.callback_times:
            self.handle_cmd_vel(msg)

    def handle_cmd_vel(self, msg: Twist | TwistStamped) -> None:
        twist = msg.twist if isinstance(msg, TwistStamped) else msg
        values = (twist.linear.x, twist.linear.y, twist.angular.z)
        if not all(math.isfinite(v) for v in values):
            self.get_logger().warning("cmd_vel: ignoring a command with NaN or inf",
                                   throttle_duration_sec=5.0)
            return
        if not self.lockstep:
            self.twist = values
            return
        if not self.started or self.finished:
            return
        if isinstance(msg, TwistStamped) and stamp_ns(msg.header.stamp) != stamp_ns(
                seconds_to_stamp(self.t)):
            return  # an answer to another step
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
        self.system = planned.build_system()
        self.world = markers.world_markers(planned, seconds_to_stamp(self.t), self.frame_id)
        self.get_logger().info(f"t = {self.t:g} s: the target is now ({goal[0]:g}, "
                               f"{goal[1]:g}) (lbcs/plan of t = {ident * 1e-9:.3f} s)")

    def connected(self) -> bool:
        if self.clock_pub.get_subscription_count() < self.clock_peers:
            return False
        return self.peers == 0 or (self.odom_pub.get_subscription_count() >= self.peers
                                   and self.cmd_sub.get_publisher_count() > 0)

    def watch(self) -> None:
        """Start once the pipeline is connected; in lockstep, republish odom k if late."""
        if not self.started:
            if not self.connected():
                self.connected_since = None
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

    def publish_odom(self) -> None:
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

    def publish_markers(self) -> None:
        stamp = seconds_to_stamp(self.t)
        vehicle = markers.vehicle_markers(self.scenario, self.state, stamp, self.trajectory,
                                          self.frame_id)
        self.marker_pub.publish(markers.as_array(self.world + vehicle))


def main(args: Sequence[str] | None = None) -> None:
    sys.exit(run_node("simulator", Simulator, args))


if __name__ == "__main__":
    main()
