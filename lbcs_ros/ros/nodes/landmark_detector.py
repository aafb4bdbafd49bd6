# SPDX-License-Identifier: Apache-2.0
"""landmark_detector: the switching rule on odometry; publishes the action landmark.

Applies the hierarchical rule (12)/(26) or the detection region of Def. 8.1 with rule
(39) to each odometry message and publishes `action_landmark` (PointStamped, the odom's
stamp, frame `odom`). No action landmark (rule (39) with nothing detected) is published
as a point whose x, y and z are all NaN. The start x(t0) of rule (12) is the scenario's,
never the first odometry, so a restarted detector resumes the same subsystem.

Goals at run time: a PoseStamped on `goal_pose` (RViz's "2D Goal Pose") in the odom frame
(`frame_id`), with an empty frame, or in `map_frame` (kept in map, planned in odom with
map -> odom from /tf, planned again when that moves it) is planned from the latest odometry
and comes into force at the next odom stamp; a refused goal (another frame, inside an
obstacle, unreachable) is logged with its reason and the plan in force stays; the same goal
again is planned again. The map on `map_topic` and the scans on `scan` join the obstacles
and replan (`lbcs_ros.ros.detector_io`, docs/scans.md). Only trusted odometry is acted on
(`lbcs_ros.runtime.odometry`: one publisher, stamps forward, a restart said); a goal not in
force `goal_timeout` s after it was accepted is said in one line. Plans go out on
`lbcs/plan` (nav_msgs/Path, transient local), `lbcs/obstacles` (the disks they were planned
among) and `lbcs/plan_markers`, and every odom's answer names its plan on `lbcs/plan_stamp`
(the protocol: `lbcs_ros.runtime.goals`).
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Sequence

import numpy as np
from geometry_msgs.msg import PointStamped, PoseStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import TimeReference
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from lbcs_ros.core.switching import DetectionRule
from lbcs_ros.ros import markers
from lbcs_ros.ros.detector_io import PlanOutputs, WorldInputs, declare_detector
from lbcs_ros.ros.plan_messages import plan_stamp
from lbcs_ros.ros.poses import checked_pose
from lbcs_ros.ros.qos import LATCHED_QOS, STREAM_QOS
from lbcs_ros.ros.runner import CallbackTimes, run_node, say, timed
from lbcs_ros.runtime.goals import Plan, Verdict
from lbcs_ros.runtime.odometry import OdomTrust
from lbcs_ros.runtime.stamps import stamp_ns
from lbcs_ros.scenario import Scenario

NO_LANDMARK_POINT = (math.nan, math.nan, math.nan)


class LandmarkDetector(Node):
    def __init__(self) -> None:
        super().__init__("landmark_detector")
        odom_qos = declare_detector(self)
        self.rebuild(self.params.scenario)
        self.callback_times = CallbackTimes(self, "odom")
        self.current = -2  # no message yet
        self.last_markers = 0.0
        self.pub = self.create_publisher(PointStamped, "action_landmark", STREAM_QOS)
        self.out = PointStamped()
        self.marker_pub = self.create_publisher(MarkerArray, "lbcs/detection_markers",
                                                STREAM_QOS)
        # The resolved scenario, so a recording can be replayed through the same loop.
        self.scenario_pub = self.create_publisher(String, "lbcs/scenario", LATCHED_QOS)
        self.publish_scenario()
        self.plans = PlanOutputs(self)
        self.stamp_pub = self.create_publisher(TimeReference, "lbcs/plan_stamp", STREAM_QOS)
        self.stamp_out = plan_stamp(self.planner.current.ident)  # refilled per odom
        if self.scenario.plan is not None:
            self.publish_plan(self.planner.current)
        self.trust = OdomTrust()
        self.odom_sub = self.create_subscription(Odometry, "odom", self.on_odom, odom_qos)
        self.create_subscription(PoseStamped, "goal_pose", self.on_goal, 10)
        self.world = WorldInputs(self)
        self.create_timer(0.25, self.watch_goal, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f"{self.scenario.name}: {self.scenario.rule} rule over "
                               f"{len(self.scenario.landmarks)} landmarks")

    def rebuild(self, scenario: Scenario) -> None:
        self.planner.set_base(scenario)
        # A path rule keeps its place in the plan (gains do not move planned landmarks),
        # and a goal's plan stays in force.
        if self.planner.current.ident == 0:
            if not (hasattr(self, "rule") and scenario.rule == "planned"):
                self.rule = scenario.build_system().rule
            self.scenario = scenario
        if hasattr(self, "scenario_pub"):
            self.publish_scenario()

    def publish_scenario(self) -> None:
        # by file: a replay tells the map's disks from the listed ones, as the nodes do
        self.scenario_pub.publish(String(data=json.dumps(self.planner.base.to_mapping(True))))

    @timed
    def on_odom(self, msg: Odometry) -> None:
        pose = checked_pose(self, msg, self.offset)
        if pose is None:
            return
        x, y, _ = pose
        stamp = stamp_ns(msg.header.stamp)
        heard = self.trust.heard(stamp, self.odom_sub.get_publisher_count())
        if heard.text is not None:
            self.get_logger().warning(heard.text)
        if not heard.trusted:
            self.planner.untrusted(f"{self.trust.crowded} publishers on odom, none trusted")
            return
        if heard.restart:
            self.planner.restart()
        self.replanned(self.planner.replan(stamp, pose))
        adopted = self.planner.odom(stamp, pose)
        if adopted is not None:
            self.adopt(adopted)
        for verdict in self.world.scans.odom(stamp, pose):
            self.replanned(verdict)
        sub = self.rule.select(x, y)
        out = self.out  # refilled, not rebuilt, every odom
        out.header.stamp = msg.header.stamp
        out.header.frame_id = msg.header.frame_id or self.frame
        point = (sub.xl, sub.yl, 0.0) if sub.landmark >= 0 else NO_LANDMARK_POINT
        out.point.x, out.point.y, out.point.z = point
        self.pub.publish(out)
        self.stamp_out.header.stamp = msg.header.stamp
        self.stamp_pub.publish(self.stamp_out)
        if sub.landmark != self.current:
            t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            self.get_logger().info(f"t = {t:.3f} s: subsystem {sub.p}, action landmark "
                                   f"{self.describe(sub.landmark)}")
            self.current = sub.landmark
        now = time.monotonic()
        if now - self.last_markers >= self.marker_period:
            self.last_markers = now
            detected: list[int] = []
            if isinstance(self.rule, DetectionRule):
                detected = np.flatnonzero(self.rule.detected(x, y)).tolist()
            self.marker_pub.publish(markers.detection_markers(
                self.scenario, (x, y), detected, sub.landmark, msg.header.stamp,
                msg.header.frame_id or self.frame))

    def on_goal(self, msg: PoseStamped) -> None:
        p = msg.pose.position
        verdict = self.planner.goal(stamp_ns(msg.header.stamp), msg.header.frame_id, p.x, p.y)
        say(self, verdict.accepted, verdict.text)
        if not verdict.accepted:
            return
        for problem in self.planner.plan_check():
            self.get_logger().warning(f"goal_pose: plan check: {problem}")

    def replanned(self, verdict: Verdict | None) -> None:
        """The goal in force planned again (map -> odom moved, a new map, a scan)."""
        if verdict is not None:
            say(self, verdict.accepted, verdict.text)

    def watch_goal(self) -> None:
        late = self.planner.overdue(time.monotonic(), self.goal_timeout)
        if late is not None:
            self.get_logger().warning(late)

    def adopt(self, plan: Plan) -> None:
        """A goal's plan comes into force at the odom stamp `plan.ident`."""
        self.scenario = plan.scenario
        self.rule = plan.scenario.build_system().rule
        self.current = -2  # log the first subsystem of the new plan
        self.stamp_out = plan_stamp(plan.ident)
        self.world.scans.follow(plan)
        self.get_logger().info(
            f"t = {plan.ident * 1e-9:.3f} s: following the plan to ({plan.goal[0]:g}, "
            f"{plan.goal[1]:g}) over {len(plan.scenario.landmarks)} landmarks")
        self.publish_plan(plan)

    def publish_plan(self, plan: Plan) -> None:
        self.plans.publish(plan)

    def describe(self, landmark: int) -> str:
        if landmark < 0:
            return "none"
        return "the target" if landmark == len(self.scenario.landmarks) else str(landmark)


def main(args: Sequence[str] | None = None) -> None:
    sys.exit(run_node("landmark_detector", LandmarkDetector, args))


if __name__ == "__main__":
    main()
