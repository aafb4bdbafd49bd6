# SPDX-License-Identifier: Apache-2.0
"""The detector and controller against odometry the test makes itself (a 'real robot')."""

from __future__ import annotations

import math
import signal

import pytest
from conftest import SCENARIOS, RosHarness

from lbcs_ros.core.controllers import STEERING_LAW, LawData
from lbcs_ros.core.frames import command_to_body, yaw_to_quaternion
from lbcs_ros.core.integration import plant_rk4
from lbcs_ros.scenario import load_scenario

pytest.importorskip("rclpy")

from geometry_msgs.msg import PointStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from lbcs_ros.ros.poses import seconds_to_stamp
from lbcs_ros.ros.qos import STREAM_QOS
from lbcs_ros.runtime.stamps import stamp_ns

# (41) with eta = 0 is the rear axle of the bicycle: it moves at v with yaw rate w.
REAR_AXLE = LawData(STEERING_LAW, 1.0, 1.0, 0.0, 1.0, 1.0, 1.0, math.inf)

SCENARIO_9_3 = SCENARIOS / "example_9_3.yaml"


def odometry(t: float, x: float, y: float, yaw: float) -> Odometry:
    msg = Odometry()
    msg.header.stamp = seconds_to_stamp(t)
    msg.header.frame_id = "odom"
    msg.child_frame_id = "base_link"
    msg.pose.pose.position.x, msg.pose.pose.position.y = x, y
    o = msg.pose.pose.orientation
    o.x, o.y, o.z, o.w = yaw_to_quaternion(yaw)
    return msg


def landmark(t: float, x: float, y: float) -> PointStamped:
    msg = PointStamped()
    msg.header.stamp = seconds_to_stamp(t)
    msg.header.frame_id = "odom"
    msg.point.x, msg.point.y = x, y
    return msg


class Robot:
    """Publishers and a cmd_vel listener in the test's own node."""

    def __init__(self, ros: RosHarness, stamped: bool = False, listen: bool = True) -> None:
        node = self.node = ros.node
        self.stamped = stamped
        self.odom = node.create_publisher(Odometry, "odom", STREAM_QOS)
        self.landmark = node.create_publisher(PointStamped, "action_landmark", STREAM_QOS)
        self.commands: list = []
        self.landmarks: list = []
        if listen:
            self.listen()
        self.lm_sub = node.create_subscription(PointStamped, "action_landmark",
                                               self.landmarks.append, STREAM_QOS)

    def listen(self) -> None:
        self.cmd_sub = self.node.create_subscription(
            TwistStamped if self.stamped else Twist, "cmd_vel", self.commands.append, STREAM_QOS)

    def ask(self, ros: RosHarness, t: float, pose: tuple[float, float, float],
            action_landmark: tuple[float, float] | None = None) -> Twist | TwistStamped:
        """Publish odometry (and the action landmark) at t; return the command they bring.

        They are sent again while no command comes: the controller answers a repeated stamp
        only when its first answer reached nobody (or is stamped), so the list stays in step.
        Stamped commands are picked by stamp: under load an earlier question's late answer
        may come first.
        """
        n = len(self.commands)
        stamp = seconds_to_stamp(t)

        def send() -> None:
            if action_landmark is not None:
                self.landmark.publish(landmark(t, *action_landmark))
            self.odom.publish(odometry(t, *pose))

        def answers() -> list:
            new = self.commands[n:]
            return [c for c in new if c.header.stamp == stamp] if self.stamped else new

        send()
        ros.spin_until(lambda: bool(answers()), what=f"the command at t = {t:g}", resend=send)
        return answers()[0]

    def connected_to_controller(self) -> bool:
        return (self.odom.get_subscription_count() > 0
                and self.landmark.get_subscription_count() > 0
                and self.cmd_sub.get_publisher_count() > 0)


def test_controller_alone_drives_a_rear_axle_robot_to_the_target(ros: RosHarness) -> None:
    """The test simulates a bicycle whose odometry is at the rear axle; the controller,
    told the offset eta/2, drives the vehicle's centre (the paper's (x, y)) to the target.
    The test also plays the detector: the hierarchical rule on the true centre."""
    scenario = load_scenario(SCENARIO_9_3)
    system = scenario.build_system()
    eta, dt = scenario.car.eta, scenario.integration.dt
    ctl = ros.start("controller", {"scenario": str(SCENARIO_9_3), "lockstep": True,
                                   "control_point_offset": eta / 2, "stamped": False})
    robot = Robot(ros)
    ros.spin_until(robot.connected_to_controller, what="the controller")
    x0, y0, th0 = scenario.start
    rear = (x0 - eta / 2 * math.cos(th0), y0 - eta / 2 * math.sin(th0), th0)

    def centre(s):
        return s[0] + eta / 2 * math.cos(s[2]), s[1] + eta / 2 * math.sin(s[2]), s[2]

    steps = round(scenario.integration.t_final / dt)
    for k in range(steps):
        t = k * dt
        c = centre(rear)
        if system.in_target(c):
            break
        sub = system.select(c)
        cmd = robot.ask(ros, t, rear, (sub.xl, sub.yl))
        v, w = cmd.linear.x, cmd.angular.z

        rear = plant_rk4(system.field.data, REAR_AXLE, *rear, v, 0.0, w, dt)
        assert system.field.clearance(*centre(rear)[:2]) > 0.0
    assert system.in_target(centre(rear)), f"centre {centre(rear)} after {k * dt:g} s"
    assert k * dt < 100.0  # about the 55.6 s of the simulated example
    assert ctl.popen.poll() is None


def test_lockstep_answers_again_a_subscriber_that_came_after_the_answer(ros: RosHarness) -> None:
    """The first answer can go out before the controller's cmd_vel writer has matched the
    simulator (each end of a topic matches the other on its own): the simulator sends odom
    again, and the controller must answer it then, but not again to a listener it reached
    unless odom 0 comes twice more (that answer was lost; `nodes.lockstep`). Each odom is at
    a pose of its own, so a Twist (no stamp) tells which odom it answers."""
    scenario = load_scenario(SCENARIO_9_3)
    system = scenario.build_system()
    system.v_max = scenario.car.v_max  # the controller's default v_max
    goal = system.subsystem_at_point(8.0, 3.0)

    def pose(i: int) -> tuple[float, float, float]:
        return 0.01 * i, 0.0, 0.0

    def answers(i: int) -> int:
        want = command_to_body(system.controller_output(pose(i), goal), 0.0, system.model)
        return sum((c.linear.x, c.linear.y, c.angular.z) == pytest.approx(want, rel=1e-12)
                   for c in robot.commands)

    ros.start("controller", {"scenario": str(SCENARIO_9_3), "lockstep": True, "stamped": False})
    robot = Robot(ros, listen=False)
    heard: list[Float64] = []
    ros.node.create_subscription(Float64, "lbcs/lyapunov", heard.append, STREAM_QOS)
    sent = [0]

    def send(i: int) -> None:
        robot.landmark.publish(landmark(0.1 * i, 8.0, 3.0))
        robot.odom.publish(odometry(0.1 * i, *pose(i)))

    def send_next() -> None:
        sent.append(sent[-1] + 1)
        send(sent[-1])

    ros.spin_until(lambda: robot.odom.get_subscription_count()
                   and robot.landmark.get_subscription_count(), what="the controller")
    send(0)
    # lbcs/lyapunov shows odom 0 was answered (in order, so before anything heard), and on
    # cmd_vel to nobody; new odoms (not 0 again) until that topic too is matched.
    ros.spin_until(lambda: heard, what="lbcs/lyapunov", resend=send_next)
    robot.listen()
    ros.spin_until(lambda: robot.cmd_sub.get_publisher_count(), what="cmd_vel")
    ros.spin_until(lambda: answers(0), what="odom 0 answered again", resend=lambda: send(0))

    def all_answered() -> None:  # a new odom's answer: every odom before it was handled
        send_next()
        ros.spin_until(lambda: answers(sent[-1]), what=f"odom {sent[-1]} answered")

    all_answered()
    last = sent[-1]
    before = answers(last)
    # The newest odom twice more (a simulator sends its step's odom again, never an older
    # one: an earlier stamp is a restart, `runtime.odometry`): the second of the two is the
    # third copy since its answer went out (that answer was lost) and is answered; the first
    # is not (a Twist has no stamp: an answer too many shifts the lockstep by a step).
    for _ in range(2):
        send(last)
    all_answered()  # the next odom's answer: both copies were handled (one writer, in order)
    assert answers(last) == before + 1
    assert robot.commands[0].linear.x != 0.0


def test_lockstep_repeats_a_stamped_answer_when_asked_again(ros: RosHarness) -> None:
    ros.start("controller", {"scenario": str(SCENARIO_9_3), "lockstep": True, "stamped": True})
    robot = Robot(ros, stamped=True)
    ros.spin_until(robot.connected_to_controller, what="the controller")
    first = robot.ask(ros, 0.5, (0.0, 0.0, 0.0), (8.0, 3.0))
    again = robot.ask(ros, 0.5, (0.0, 0.0, 0.0), (8.0, 3.0))
    assert stamp_ns(first.header.stamp) == stamp_ns(again.header.stamp) == 500_000_000
    assert again.twist == first.twist


def set_parameter(ros: RosHarness, node_name: str, name: str, value: float | str):
    client = ros.node.create_client(SetParameters, f"/{node_name}/set_parameters")
    if isinstance(value, str):
        pv = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    else:
        pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(value))
    request = SetParameters.Request(parameters=[ParameterMsg(name=name, value=pv)])
    return ros.call(client, request, f"{node_name}/set_parameters").results[0]


def test_runtime_parameters_are_validated_and_applied(ros: RosHarness) -> None:
    ros.start("controller", {"scenario": str(SCENARIO_9_3), "lockstep": True, "stamped": False})
    robot = Robot(ros)
    ros.spin_until(robot.connected_to_controller, what="the controller")

    refused = set_parameter(ros, "controller", "gains.gamma", -1.0)
    assert not refused.successful
    # rclpy checks the descriptor's range first: "Parameter gains.gamma out of range ..."
    assert "gains.gamma" in refused.reason and "range" in refused.reason
    assert set_parameter(ros, "controller", "gains.gamma", 0.0).reason.startswith(
        "gains.gamma: must be > 0")  # the edge of the range, open
    assert not set_parameter(ros, "controller", "v_max", -0.5).successful
    assert not set_parameter(ros, "controller", "model", "point_mass").successful  # start-up only

    def command_at(t: float, v_max: float | None = None) -> Twist:
        if v_max is not None:
            assert set_parameter(ros, "controller", "v_max", v_max).successful
        return robot.ask(ros, t, (0.0, 0.0, 0.0), (8.0, 3.0))

    fast = command_at(0.0)
    slow = command_at(0.1, v_max=0.25)
    assert abs(slow.linear.x) <= 0.25 + 1e-12
    assert slow.linear.x == pytest.approx(fast.linear.x * 0.25, rel=1e-9)
    assert set_parameter(ros, "controller", "gains.gamma", 0.1).successful
    assert command_at(0.2).linear.x != pytest.approx(slow.linear.x, rel=1e-6)


def test_watchdog_commands_zero_within_timeout_plus_one_period(ros: RosHarness) -> None:
    """On simulated time, so the bound is exact: the test is the clock."""
    timeout, period = 0.5, 0.1  # the controller's watchdog ticks at min(timeout / 5, 0.1)
    ros.start("controller", {"scenario": str(SCENARIO_9_3), "use_sim_time": True,
                             "stamped": True, "odom_timeout": timeout})
    robot = Robot(ros, stamped=True)
    clock = ros.node.create_publisher(Clock, "/clock", STREAM_QOS)
    ros.spin_until(lambda: robot.connected_to_controller() and clock.get_subscription_count(),
                   what="the controller")
    step = 0.01
    last_odom = 0.0
    for i in range(1, 301):
        t = i * step
        clock.publish(Clock(clock=seconds_to_stamp(t)))
        if t <= 1.5 and i % 5 == 0:
            # A sync point: the controller has handled this odom before time moves on, so
            # its clock at receipt is within a tick of t however loaded the machine is.
            robot.ask(ros, t, (0.0, 0.0, 0.0), (8.0, 3.0))
            last_odom = t
        ros.spin_for(0.01)
    moving = [c for c in robot.commands if stamp_ns(c.header.stamp) <= last_odom * 1e9 + 1]
    # Moving up to the last odometry (the first may precede the first action landmark).
    assert len(moving) > 20 and moving[-1].twist.linear.x != 0.0
    zeros = [c for c in robot.commands if stamp_ns(c.header.stamp) > last_odom * 1e9 + 1]
    assert len(zeros) == 1, "one zero command, logged once"
    assert zeros[0].twist.linear.x == 0.0 and zeros[0].twist.angular.z == 0.0
    waited = stamp_ns(zeros[0].header.stamp) * 1e-9 - last_odom
    assert timeout - step < waited <= timeout + period + 2 * step
    assert ros.started[0].text().count("odom: none for") == 1  # the watchdog logs once


def test_nan_odometry_never_reaches_cmd_vel(ros: RosHarness) -> None:
    ros.start("controller", {"scenario": str(SCENARIO_9_3), "stamped": False})
    ros.start("landmark_detector", {"scenario": str(SCENARIO_9_3)})
    robot = Robot(ros)
    ros.spin_until(lambda: robot.connected_to_controller()
                   and robot.odom.get_subscription_count() >= 2, what="the nodes")
    robot.landmark.publish(landmark(0.0, 8.0, 3.0))
    ros.spin_for(0.2)
    before = len(robot.landmarks)
    for bad in (odometry(0.1, math.nan, 0.0, 0.0), odometry(0.2, 0.0, math.inf, 0.0)):
        robot.odom.publish(bad)
    bad_q = odometry(0.3, 0.0, 0.0, 0.0)
    bad_q.pose.pose.orientation.z = math.nan
    robot.odom.publish(bad_q)
    ros.spin_for(1.0)
    assert robot.commands == []
    assert len(robot.landmarks) == before  # the detector ignored them too
    c = robot.ask(ros, 0.4, (0.0, 0.0, 0.0))
    assert all(math.isfinite(v) for v in (c.linear.x, c.linear.y, c.angular.z))
    assert "NaN or inf" in ros.started[0].text()


def test_restarted_detector_resumes_the_subsystem_it_had(ros: RosHarness) -> None:
    """x(t0) is the scenario's start, not the first odometry the detector sees."""
    robot = Robot(ros)
    here = (16.0, 13.0)  # 20.6 from the start: subsystem 3, landmark (22, 18)
    answers = []
    for run in range(2):
        det = ros.start("landmark_detector", {"scenario": str(SCENARIO_9_3)},
                        name=f"landmark_detector_{run}")
        # Until the new process answers this run's odom (stamped t = run s): a landmark the
        # old one sent for its last odom can still be on its way (seen under load: the new
        # one was signalled while it was importing numpy).
        def this_runs(run: int = run) -> list[PointStamped]:
            return [m for m in robot.landmarks if (m.header.stamp.sec, m.header.stamp.nanosec)
                    == (run, 0)]

        for _ in range(150):
            robot.odom.publish(odometry(run, *here, 0.0))
            ros.spin_for(0.2)
            if this_runs():
                break
        assert this_runs(), det.text()
        p = this_runs()[-1].point
        answers.append((p.x, p.y))
        det.popen.send_signal(signal.SIGINT)
        assert det.popen.wait(timeout=60) == 0
        assert "Traceback" not in det.text()
    assert answers == [(22.0, 18.0), (22.0, 18.0)]
