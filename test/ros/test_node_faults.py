# SPDX-License-Identifier: Apache-2.0
"""Issue 21 over real DDS: no parameter a robot cannot survive, no goal accepted that never
comes into force, odometry trusted by the rule of `lbcs_ros.runtime.odometry`."""

from __future__ import annotations

import math

import pytest
from conftest import RosHarness
from goal_world import GOAL, write_world
from test_node_safety import TWIST, describe, one_line_failure, set_param, wait_line
from test_robot_odometry import SCENARIO_9_3, Robot, odometry

pytest.importorskip("rclpy")

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile, ReliabilityPolicy

from lbcs_ros.ros.processes import pipeline_params
from lbcs_ros.ros.qos import STREAM_QOS
from lbcs_ros.scenario import load_scenario

R_V = load_scenario(SCENARIO_9_3).robot_radius  # the car's protective radius


def goal(x: float, y: float, stamp_sec: int) -> PoseStamped:
    msg = PoseStamped()
    msg.header.frame_id = "odom"
    msg.header.stamp.sec = stamp_sec
    msg.pose.position.x, msg.pose.position.y = x, y
    msg.pose.orientation.w = 1.0
    return msg


def one_line(text: str) -> bool:
    return bool(text) and "\n" not in text.strip()


# --- items 1 and 2: what a robot cannot survive ----------------------------------------

@pytest.mark.parametrize(("params", "message"), [
    ({"v_max": 1e12}, "parameter v_max: must be >= 0 and <= 1, got 1e+12"),
    ({"max_speed": 2, "v_max": 3}, "parameter v_max: must be >= 0 and <= 2, got 3"),
    ({"control_point_offset": 1e6},
     f"parameter control_point_offset: must be >= {-R_V:g} and <= {R_V:g}, got 1e+06"),
], ids=["v_max", "v_max-over-max_speed", "offset"])
def test_start_up_values_a_robot_cannot_survive_are_one_line(ros: RosHarness, params: dict,
                                                             message: str) -> None:
    proc = ros.start("controller", {"scenario": str(SCENARIO_9_3), **TWIST, **params})
    assert message in one_line_failure(proc)


def test_v_max_and_the_offset_out_of_the_vehicle_are_refused_while_driving(
        ros: RosHarness) -> None:
    """Item 1: `v_max=1e12` was taken while driving (8.1e11 m/s commanded); item 2:
    `control_point_offset=1e6` drove the car away from its goal."""
    ros.start("controller", {"scenario": str(SCENARIO_9_3), **TWIST})
    det = ros.start("landmark_detector", {"scenario": str(SCENARIO_9_3)})
    robot = Robot(ros)
    ros.spin_until(robot.connected_to_controller, what="the controller")
    found = describe(ros, "controller", ["v_max", "max_speed", "control_point_offset"])
    assert found["v_max"].floating_point_range[0].to_value == 1.0  # the car's own v_max
    assert found["max_speed"].read_only
    reach = found["control_point_offset"].floating_point_range[0]
    assert -reach.from_value == reach.to_value == R_V
    for name, value in (("v_max", 1e12), ("v_max", 1e300), ("control_point_offset", 1e6),
                        ("control_point_offset", -1e300)):
        refused = set_param(ros, "controller", name, value)
        assert not refused.successful and name in refused.reason, (name, refused.reason)
        assert one_line(refused.reason), refused.reason
    refused = set_param(ros, "landmark_detector", "control_point_offset", 1e300)
    assert not refused.successful and one_line(refused.reason), refused.reason
    assert set_param(ros, "controller", "v_max", 0.5).successful
    command = robot.ask(ros, 0.0, (0.0, 0.0, 0.0), (8.0, 3.0))
    assert all(math.isfinite(v) for v in (command.linear.x, command.angular.z))
    assert abs(command.linear.x) <= 0.5
    assert det.popen.poll() is None


# --- item 3: a second odometry publisher -------------------------------------------------

def test_two_odometry_publishers_are_trusted_by_none_and_one_again_is(ros: RosHarness) -> None:
    """Item 3: a rogue publisher's pose was planned from and its stamps kept every later goal
    out of force. Now neither node acts on odometry while two publish it: the controller
    answers zero, the detector refuses a goal in one line; with one left, all goes on."""
    ctl = ros.start("controller", {"scenario": str(SCENARIO_9_3), **TWIST})
    det = ros.start("landmark_detector", {"scenario": str(SCENARIO_9_3)})
    robot = Robot(ros)
    goals = ros.node.create_publisher(PoseStamped, "goal_pose", 10)
    ros.spin_until(lambda: robot.connected_to_controller()
                   and robot.odom.get_subscription_count() >= 2
                   and goals.get_subscription_count() >= 1, what="the nodes")
    ros.spin_until(lambda: robot.ask(ros, 0.0, (0.0, 0.0, 0.0), (8.0, 3.0)).linear.x != 0.0,
                   what="a command once the action landmark is in")
    rogue = [ros.node.create_publisher(Odometry, "odom", STREAM_QOS)]
    t = [0.0]

    def tick() -> None:
        t[0] += 0.1
        robot.ask(ros, t[0], (0.0, 0.0, 0.0), (8.0, 3.0))
        for pub in rogue:
            pub.publish(odometry(t[0] + 100.0, 12.0, 12.0, 0.0))

    ros.spin_until(lambda: "odom: 2 publishers; trusting none" in ctl.text()
                   and "odom: 2 publishers; trusting none" in det.text(),
                   what="both nodes saying two publishers", resend=tick, every=0.2)
    crowded = robot.ask(ros, t[0] + 0.05, (0.0, 0.0, 0.0), (8.0, 3.0))
    assert (crowded.linear.x, crowded.angular.z) == (0.0, 0.0)
    ros.spin_until(lambda: "refused: 2 publishers on odom, none trusted" in det.text(),
                   what="the goal refused", resend=lambda: goals.publish(goal(*GOAL, 1)))
    ros.node.destroy_publisher(rogue.pop())
    ros.spin_until(lambda: "odom: one publisher again; trusting it" in ctl.text(),
                   what="one publisher again", resend=tick, every=0.2)
    ros.spin_until(lambda: robot.ask(ros, t[0] + 0.07, (0.0, 0.0, 0.0),
                                     (8.0, 3.0)).linear.x != 0.0, what="commands again",
                   resend=tick, every=0.2)
    assert all(abs(c.linear.x) <= 1.0 for c in robot.commands)
    assert ctl.popen.poll() is None and det.popen.poll() is None
    assert "Traceback" not in ctl.text() + det.text()


def test_a_restart_in_lockstep_is_answered_for_the_new_pose_not_the_old_stamps(
        ros: RosHarness) -> None:
    """Item 4, the controller's side: after a restart (stamps from 0 again) the lockstep
    controller took odom 0 for the one it had answered before the restart, and sent that
    old answer (the command for another pose) or none."""
    ctl = ros.start("controller", {"scenario": str(SCENARIO_9_3), "lockstep": True,
                                   "stamped": False})
    robot = Robot(ros)
    ros.spin_until(robot.connected_to_controller, what="the controller")
    before = robot.ask(ros, 0.0, (0.0, 0.0, 0.0), (8.0, 3.0))
    robot.ask(ros, 0.1, (0.05, 0.0, 0.0), (8.0, 3.0))
    after = robot.ask(ros, 0.0, (2.0, 1.0, 0.5), (8.0, 3.0))
    assert (after.linear.x, after.angular.z) != (before.linear.x, before.angular.z)
    assert after.linear.x != 0.0
    wait_line(ros, ctl, "odom: stamps went back from t = 0.100 s to t = 0.000 s: a restart")


# --- items 4, 5, 6: goals ------------------------------------------------------------------

@pytest.fixture
def goal_world(tmp_path):
    return write_world(tmp_path)


def detector_with_odometry(ros: RosHarness, world, **params):
    det = ros.start("landmark_detector", {"scenario": str(world), **params})
    odom = ros.node.create_publisher(Odometry, "odom", STREAM_QOS)
    goals = ros.node.create_publisher(PoseStamped, "goal_pose", 10)
    ros.spin_until(lambda: odom.get_subscription_count() and goals.get_subscription_count(),
                   what="the detector")
    return det, odom, goals


def test_an_odometry_restart_is_said_and_the_next_goal_planned_from_the_pose_after_it(
        ros: RosHarness, goal_world) -> None:
    """Item 4: after a simulator restart (stamps from 0) the next goal was planned from the
    pose before it and came into force 21.8 s later."""
    det, odom, goals = detector_with_odometry(ros, goal_world)
    ros.spin_until(lambda: "t = 21.800 s: subsystem" in det.text(), what="odom at 21.8 s",
                   resend=lambda: odom.publish(odometry(21.8, 6.0, 1.0, 0.0)))
    ros.spin_until(lambda: "stamps went back" in det.text(), what="the restart said",
                   resend=lambda: odom.publish(odometry(0.0, 0.0, 0.0, 0.0)))
    wait_line(ros, det, "odom: stamps went back from t = 21.800 s to t = 0.000 s: a restart")
    ros.spin_until(lambda: "goal_pose (0, 6): planned from" in det.text(), what="the goal",
                   resend=lambda: goals.publish(goal(*GOAL, 1)))
    assert "goal_pose (0, 6): planned from (0.000, 0.000)" in det.text(), det.text()
    ros.spin_until(lambda: "following the plan to (0, 6)" in det.text(), what="in force",
                   resend=lambda: odom.publish(odometry(0.1, 0.0, 0.0, 0.0)))
    assert "t = 0.100 s: following the plan to (0, 6)" in det.text(), det.text()


def test_the_same_goal_resent_with_the_same_stamp_is_taken_again_with_a_line(
        ros: RosHarness, goal_world) -> None:
    """Item 6: the README's way out of a local minimum, `ros2 topic pub --once` twice."""
    det, odom, goals = detector_with_odometry(ros, goal_world)
    ros.spin_until(lambda: "subsystem" in det.text(), what="odometry",
                   resend=lambda: odom.publish(odometry(0.0, 0.0, 0.0, 0.0)))
    ros.spin_until(lambda: "goal_pose (0, 6): planned from" in det.text(), what="the goal",
                   resend=lambda: goals.publish(goal(*GOAL, 1)))
    odom.publish(odometry(0.1, 0.5, 0.0, 0.0))
    ros.spin_until(lambda: "(the same goal again): planned from" in det.text(),
                   what="the goal taken again", resend=lambda: goals.publish(goal(*GOAL, 1)))


def test_a_goal_not_in_force_within_goal_timeout_says_so_in_one_line(
        ros: RosHarness, goal_world) -> None:
    """Item 5: with no odometry after it, a goal stayed 'in force from the next odom' for
    ever without a word."""
    det, odom, goals = detector_with_odometry(ros, goal_world, goal_timeout=1.0)
    ros.spin_until(lambda: "subsystem" in det.text(), what="odometry",
                   resend=lambda: odom.publish(odometry(0.0, 0.0, 0.0, 0.0)))
    ros.spin_until(lambda: "goal_pose (0, 6): planned from" in det.text(), what="the goal",
                   resend=lambda: goals.publish(goal(*GOAL, 1)))
    wait_line(ros, det, "goal_pose (0, 6): not in force after 1 s: no odometry newer than "
              "t = 0.000 s")


@pytest.mark.parametrize("lockstep", [False, True], ids=["real-time", "lockstep"])
def test_a_robot_that_arrived_takes_the_next_goal(ros: RosHarness, goal_world,
                                                  lockstep: bool) -> None:
    """Item 5: the real-time simulator stopped publishing odometry at its finish, so a later
    goal never came into force and the robot never moved again. In lockstep the goal got the
    `goal_timeout` line but never came into force; now the lockstep simulator keeps stepping
    on each paired command (Twist here, the pairing without stamps)."""
    extra = {} if lockstep else {"time_scale": 20.0}
    params = pipeline_params(goal_world, lockstep, {
        "simulator": {"exit_on_finish": False, "stamped": False, **extra},
        "controller": {"stamped": False}})
    det = ros.start("landmark_detector", params["landmark_detector"])
    ros.start("controller", params["controller"])
    sim = ros.start("simulator", params["simulator"])
    goals = ros.node.create_publisher(PoseStamped, "goal_pose", 10)
    wait_line(ros, sim, "reached the target", timeout=120.0)
    ros.spin_until(lambda: "goal_pose (0, 6): planned from" in det.text(), what="the goal",
                   resend=lambda: goals.publish(goal(*GOAL, 1)))
    wait_line(ros, sim, "moving again, to the new target")
    ros.spin_until(lambda: sim.text().count("reached the target") >= 2, timeout=120.0,
                   what="the second target reached")
    assert "distance" in sim.text().split("reached the target")[-1]
    if lockstep:
        assert "not in force" not in det.text()


# --- item 17 ---------------------------------------------------------------------------------

def test_best_effort_odom_qos_subscribes_best_effort(ros: RosHarness) -> None:
    """Item 17 (and issue 11's item 10): the controller with `odom_qos:=best_effort` matches
    a robot that publishes best effort. It is the match that is asserted, from the graph: a
    best-effort message may be dropped, so none is asserted to arrive."""
    ros.start("controller", {"scenario": str(SCENARIO_9_3), **TWIST, "odom_qos": "best_effort"})
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    odom = ros.node.create_publisher(Odometry, "odom", qos)
    # A reliable subscription never matches a best-effort publisher.
    ros.spin_until(lambda: odom.get_subscription_count() >= 1, what="the controller's match")
    infos = ros.node.get_subscriptions_info_by_topic("/odom")
    assert [i.qos_profile.reliability for i in infos] == [ReliabilityPolicy.BEST_EFFORT]
