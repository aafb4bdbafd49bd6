# SPDX-License-Identifier: Apache-2.0
"""Goals at run time through the three nodes in lockstep, over DDS on loopback."""

from __future__ import annotations

import dataclasses
import signal

import numpy as np
import pytest
from conftest import SCENARIOS, RosHarness
from goal_world import ENCLOSED, GOAL, INSIDE, write_world

from lbcs_ros.bag.export import bag_to_run, check_controller
from lbcs_ros.planning.landmarks import plan_scenario
from lbcs_ros.ros.processes import pipeline_params
from lbcs_ros.scenario import load_scenario

pytest.importorskip("rclpy")

from geometry_msgs.msg import PointStamped, PoseStamped
from nav_msgs.msg import Path
from run_monitor import RunMonitor

from lbcs_ros.ros.plan_messages import PLAN_QOS
from lbcs_ros.ros.qos import STREAM_QOS
from lbcs_ros.runtime.goals import plan_inputs
from lbcs_ros.runtime.stamps import stamp_ns

# Our own goal handling; test_node_faults covers goals on both: the same on each distro,
# so CI runs it on Jazzy only (docs/development.md).
pytestmark = pytest.mark.one_distro

DT = 0.1


def goal_message(x: float, y: float, frame: str, stamp_sec: int) -> PoseStamped:
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.header.stamp.sec = stamp_sec  # one goal, one stamp: a resend is the same goal
    msg.pose.position.x, msg.pose.position.y = x, y
    msg.pose.orientation.w = 1.0
    return msg


class Gate:
    """The detector's action landmarks, passed on to the controller (remapped to
    relay/action_landmark) except from stamp `at` on while closed: the lockstep pipeline
    waits at that step, however fast or loaded the machine, until the gate opens."""

    def __init__(self, ros: RosHarness) -> None:
        self.pub = ros.node.create_publisher(PointStamped, "relay/action_landmark", STREAM_QOS)
        ros.node.create_subscription(PointStamped, "action_landmark", self.on_landmark,
                                     STREAM_QOS)
        self.at: int | None = None
        self.held: list[PointStamped] = []

    def close(self, step: int) -> None:
        self.at = round(step * DT * 1e9)

    def on_landmark(self, msg: PointStamped) -> None:
        if self.at is not None and stamp_ns(msg.header.stamp) >= self.at:
            self.held.append(msg)
        else:
            self.pub.publish(msg)

    def waiting(self) -> bool:
        return bool(self.held)

    def open(self, until: int | None = None) -> None:
        """Pass the held landmarks on, and close again at step `until`."""
        self.at = None
        if until is not None:
            self.close(until)
        for msg in self.held:
            self.pub.publish(msg)
        self.held.clear()


RECORDED = ("/lbcs/plan", "/lbcs/plan_stamp", "/lbcs/scenario", "/action_landmark", "/cmd_vel")


def start_pipeline(ros: RosHarness, world, bag=None) -> RunMonitor:
    """Detector, controller (through the gate), simulator; and a recorder to `bag`."""
    monitor = RunMonitor(context=ros.context)
    ros.executor.add_node(monitor)
    # The simulator waits for the detector, controller, monitor (and recorder) on odom.
    sim = {"wait_for_subscribers": 3} if bag is None else {"wait_for_subscribers": 4,
                                                             "wait_for_clock_subscribers": 1}
    params = pipeline_params(world, True, {"simulator": sim})
    if bag is not None:
        recorder = ros.start("recorder", {"output": str(bag)})
    ros.start("landmark_detector", params["landmark_detector"])
    ros.start("controller", params["controller"],
              remaps={"action_landmark": "relay/action_landmark"})
    ros.spin_until(monitor.connected, what="the detector's and controller's publishers")
    if bag is not None:
        ros.spin_until(lambda: all(f"recording {t} " in recorder.text() for t in RECORDED),
                       timeout=60, what="the recorder on the nodes' topics")
    ros.start("simulator", params["simulator"])
    return monitor


def test_goals_mid_run_reached_refused_ones_keep_it_and_a_late_reader_gets_the_plan(
        ros: RosHarness, tmp_path) -> None:
    world = write_world(tmp_path)
    scenario = load_scenario(world)
    plans: list[Path] = []
    ros.node.create_subscription(Path, "lbcs/plan", plans.append, PLAN_QOS)
    goals = ros.node.create_publisher(PoseStamped, "goal_pose", 10)
    gate = Gate(ros)
    gate.close(30)
    bag = tmp_path / "bag"
    monitor = start_pipeline(ros, world, bag)
    recorder, detector, _, sim = ros.started
    odom = monitor.streams.odom  # (stamp, x, y, yaw); odom sent again comes twice

    def ident(msg: Path) -> int:
        return stamp_ns(msg.header.stamp)

    # Mid-run (the pipeline held at step 30): a goal, planned from odom 30, in force from 31.
    ros.spin_until(gate.waiting, timeout=90, what="step 30 of the first leg")
    ros.spin_until(lambda: "planned from" in detector.text(), what="the goal planned",
                   resend=lambda: goals.publish(goal_message(*GOAL, "odom", 1)))
    gate.open(until=80)
    ros.spin_until(lambda: any(ident(p) > 0 for p in plans), what="the goal's plan")
    assert ident(plans[0]) == 0  # the start-up plan of the file (planning enabled)
    (new,) = [p for p in plans if ident(p) > 0]
    s, start, target, _ = plan_inputs(new)
    assert s == round(31 * DT * 1e9) and target == GOAL

    # At step 80, on the way to it: goals that are refused.
    ros.spin_until(gate.waiting, timeout=90, what="step 80")
    refusals = {"frame 'base_link' is neither the odom frame 'odom' nor the map frame 'map'":
                goal_message(*GOAL, "base_link", 2),
                "inside obstacles[0]": goal_message(*INSIDE, "odom", 3),
                "unreachable: the target is enclosed": goal_message(*ENCLOSED, "", 4)}
    for reason, msg in refusals.items():
        ros.spin_until(lambda reason=reason: reason in detector.text(),
                       what=f"the refusal '{reason}'", resend=lambda msg=msg: goals.publish(msg))
    gate.open()

    ros.spin_until(lambda: sim.popen.poll() is not None, timeout=120, what="the simulator")
    assert sim.popen.returncode == 0 and "reached the target" in sim.text(), ros.logs()
    log = detector.text()
    for reason in refusals:
        lines = [line for line in log.splitlines() if reason in line]
        assert len(lines) == 1 and "refused" in lines[0] and "keeping the goal (0, 6)" in lines[0]
    assert len([p for p in plans if ident(p) > 0]) == 1  # refused goals planned nothing

    # Planned from odom 30, in force from 31: the run from there is the core's sampled run
    # of that plan, step for step (no command paired with another plan, and the refused
    # goals disturbed nothing).
    odom = list({o[0]: o for o in odom}.values())
    stamps = [o[0] for o in odom]
    k = stamps.index(s)
    assert odom[k - 1][1:3] == start[:2]
    planned = plan_scenario(scenario, start, GOAL)
    expected = dataclasses.replace(planned, start=tuple(odom[k][1:])).run(mode="sampled")
    got = np.array([o[1:] for o in odom[k:]])
    assert expected.status == "reached" and len(got) == len(expected), ros.logs()
    assert np.max(np.abs(got[:, 0] - expected["x"])) <= 1e-9
    assert np.max(np.abs(got[:, 1] - expected["y"])) <= 1e-9
    assert np.hypot(got[-1, 0] - GOAL[0], got[-1, 1] - GOAL[1]) <= scenario.target_radius

    # A reader that joins now still gets the plan in force (transient local).
    late: list[Path] = []
    ros.node.create_subscription(Path, "lbcs/plan", late.append, PLAN_QOS)
    ros.spin_until(lambda: any(ident(p) == s for p in late), what="lbcs/plan, joined late")
    assert ident(late[-1]) == s and len(late[-1].poses) >= 2

    # The bag holds both plans, and the bag tools read the run in them: every recorded
    # command is the controller's on the recorded inputs, and the goal was reached.
    recorder.popen.send_signal(signal.SIGINT)
    assert recorder.popen.wait(timeout=30) == 0, recorder.text()
    check = check_controller(bag)
    assert check.passed and check.worst_difference == 0.0 and check.steps >= len(odom) - 1
    assert bag_to_run(bag).status == "reached"


def test_a_recorded_planned_run_holds_its_plan(ros: RosHarness, tmp_path) -> None:
    """The recorder on a lockstep run planned at start-up: lbcs/plan is in the bag (the path
    the nodes planned, stamp 0), and lbcs/plan_stamp names it for every odom."""
    from lbcs_ros.bag import BagReader
    from lbcs_ros.bag.export import decoded

    world = write_world(tmp_path)
    bag = tmp_path / "bag"
    params = pipeline_params(world, True, {"simulator": {"wait_for_subscribers": 3,
                                                         "wait_for_clock_subscribers": 1}})
    recorder = ros.start("recorder", {"output": str(bag)})
    for node in ("landmark_detector", "controller"):
        ros.start(node, params[node])
    # The simulator waits for the recorder on odom and /clock before step 0.
    topics = ("/lbcs/plan", "/lbcs/plan_stamp", "/lbcs/scenario", "/action_landmark")
    ros.spin_until(lambda: all(f"recording {t} " in recorder.text() for t in topics),
                   timeout=60, what="the recorder on the nodes' topics")
    sim = ros.start("simulator", params["simulator"])
    ros.spin_until(lambda: sim.popen.poll() is not None, timeout=120, what="the simulator")
    assert sim.popen.returncode == 0, ros.logs()
    ros.spin_for(0.5)
    recorder.popen.send_signal(signal.SIGINT)
    assert recorder.popen.wait(timeout=30) == 0, recorder.text()
    with BagReader(bag) as reader:
        assert reader.topics["/lbcs/plan"].msgtype == "nav_msgs/msg/Path"
        got: dict[str, list] = {}
        for topic, msg in decoded(reader, {"/lbcs/plan", "/lbcs/plan_stamp", "/odom"}):
            got.setdefault(topic, []).append(msg)
    (plan,) = got["/lbcs/plan"]
    planned = load_scenario(world).plan
    points = np.array([(p.pose.position.x, p.pose.position.y) for p in plan.poses])
    assert np.array_equal(points, planned.polyline(0.1))
    assert stamp_ns(plan.header.stamp) == 0 and plan.header.frame_id == "odom"
    stamps = got["/lbcs/plan_stamp"]
    # Every recorded odom has its plan stamp (the recorder may miss the last odoms when the
    # simulator ends; the detector answered each odom it got).
    assert {stamp_ns(m.header.stamp) for m in got["/odom"]} <= {
        stamp_ns(m.header.stamp) for m in stamps}
    assert len(got["/odom"]) >= 100
    assert {stamp_ns(m.time_ref) for m in stamps} == {0}


def test_a_goal_while_stalled_replans_and_the_robot_gets_there(ros: RosHarness) -> None:
    """local_minimum (no planning): the robot stalls in front of the wall; the same target
    sent as a goal is planned from where it stands, round the wall, and reached."""
    from lbcs_ros.ros.processes import NODES

    world = SCENARIOS / "local_minimum.yaml"
    quicker = {"gains.mu": 0.3, "gains.varphi": 0.3, "integration.dt": 0.1}
    params = pipeline_params(world, True, {node: dict(quicker) for node in NODES})
    params["simulator"]["wait_for_subscribers"] = 3
    monitor = RunMonitor(context=ros.context)
    ros.executor.add_node(monitor)
    gate = Gate(ros)
    gate.close(130)  # the core's run of these gains stalls at step 124
    detector = ros.start("landmark_detector", params["landmark_detector"])
    controller = ros.start("controller", params["controller"],
                           remaps={"action_landmark": "relay/action_landmark"})
    ros.spin_until(monitor.connected, what="the detector's and controller's publishers")
    sim = ros.start("simulator", params["simulator"])
    goals = ros.node.create_publisher(PoseStamped, "goal_pose", 10)
    ros.spin_until(gate.waiting, timeout=90, what="step 130")
    ros.spin_until(lambda: "stalled at (6.893, 0.000)" in controller.text(),
                   what="the controller's stall")
    ros.spin_until(lambda: "planned from (6.893, 0.000)" in detector.text(),
                   what="the goal planned", resend=lambda: goals.publish(
                       goal_message(20.0, 0.0, "", 1)))
    gate.open()
    ros.spin_until(lambda: sim.popen.poll() is not None, timeout=120, what="the simulator")
    assert sim.popen.returncode == 0 and "reached the target" in sim.text(), ros.logs()
    assert "moving again" in controller.text()
    ys = [o[2] for o in monitor.streams.odom]
    assert max(abs(y) for y in ys) > 3.0  # round the wall, not through it
