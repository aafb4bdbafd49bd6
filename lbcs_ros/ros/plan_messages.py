# SPDX-License-Identifier: Apache-2.0
"""lbcs/plan, lbcs/obstacles and lbcs/plan_stamp as messages (the protocol is in
`lbcs_ros.runtime.goals`).

lbcs/obstacles is a geometry_msgs/PoseArray stamped with the plan's id, in the odom frame:
pose k's position is disk k of (22) beyond the scenario's, x and y its centre and z its
radius r (the orientation the identity). A standard message, so a recorder, RViz and the
bag tools take it as they are; the numbers are float64, so a follower rebuilds the plan
among the very disks the detector planned among.
"""

from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Pose, PoseArray, PoseStamped
from nav_msgs.msg import Path
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import TimeReference

from lbcs_ros.core.frames import yaw_to_quaternion
from lbcs_ros.ros.poses import ns_to_stamp
from lbcs_ros.runtime.goals import PLAN_HISTORY, Plan

# Transient local: RViz, Foxglove or a recorder that starts late still gets the plan; a
# history of several so that a slow follower misses none of a quick succession of goals.
PLAN_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=PLAN_HISTORY,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
PLAN_STAMP_SOURCE = "lbcs/plan"
_MAX_CHORD = 0.1  # m: arcs of the path as chords this long at most


def path_message(plan: Plan, frame: str) -> Path:
    """The plan as a Path stamped with its id: the first pose is the pose it was planned
    from (heading included), the last the goal (z: the plan's target radius when not the
    scenario's, else 0); each pose between faces along the path."""
    path = plan.scenario.plan
    assert path is not None, "a plan without a path"
    points = path.polyline(_MAX_CHORD)
    points[0] = plan.start[:2]
    points[-1] = plan.goal
    stamp = ns_to_stamp(plan.ident)
    msg = Path()
    msg.header.stamp = stamp
    msg.header.frame_id = frame
    for i, (x, y) in enumerate(points):
        if i == 0:
            yaw = plan.start[2]
        else:
            yaw = math.atan2(y - points[i - 1][1], x - points[i - 1][0])
        pose = PoseStamped()
        pose.header.stamp = stamp
        pose.header.frame_id = frame
        pose.pose.position.x, pose.pose.position.y = float(x), float(y)
        o = pose.pose.orientation
        o.x, o.y, o.z, o.w = yaw_to_quaternion(yaw)
        msg.poses.append(pose)
    msg.poses[-1].pose.position.z = float(plan.target_radius)
    return msg


def plan_stamp(ident: int) -> TimeReference:
    """An lbcs/plan_stamp naming plan `ident`; its header.stamp is set per odom."""
    return TimeReference(time_ref=ns_to_stamp(ident), source=PLAN_STAMP_SOURCE)


def obstacles_message(plan: Plan, frame: str) -> PoseArray:
    """lbcs/obstacles of `plan`: the disks it was planned among beyond the scenario's."""
    msg = PoseArray()
    msg.header.stamp = ns_to_stamp(plan.ident)
    msg.header.frame_id = frame
    for x, y, r in np.asarray(plan.obstacles, dtype=float).reshape(-1, 3):
        pose = Pose()
        pose.position.x, pose.position.y, pose.position.z = float(x), float(y), float(r)
        pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg
