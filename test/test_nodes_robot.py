"""The detector and controller against odometry the test makes itself (a 'real robot')."""

from __future__ import annotations

import math
import signal

import pytest
from conftest import SCENARIOS, RosHarness

from lbcs_ros.core import load_scenario
from lbcs_ros.core.frames import yaw_to_quaternion
from lbcs_ros.core.integration import rk4_step

pytest.importorskip("rclpy")

from geometry_msgs.msg import PointStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rosgraph_msgs.msg import Clock

from lbcs_ros.nodes.common import STREAM_QOS, seconds_to_stamp, stamp_ns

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

    def __init__(self, ros: RosHarness, stamped: bool = False) -> None:
        node = ros.node
        self.odom = node.create_publisher(Odometry, "odom", STREAM_QOS)
        self.landmark = node.create_publisher(PointStamped, "action_landmark", STREAM_QOS)
        self.commands: list = []
        self.landmarks: list = []
        self.cmd_sub = node.create_subscription(TwistStamped if stamped else Twist, "cmd_vel",
                                                self.commands.append, STREAM_QOS)
        self.lm_sub = node.create_subscription(PointStamped, "action_landmark",
                                               self.landmarks.append, STREAM_QOS)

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
                                   "control_point_offset": eta / 2})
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
        robot.landmark.publish(landmark(t, sub.xl, sub.yl))
        robot.odom.publish(odometry(t, rear[0], rear[1], rear[2]))
        ros.spin_until(lambda k=k: len(robot.commands) > k, timeout=10, what=f"command {k}")
        v, w = robot.commands[k].linear.x, robot.commands[k].angular.z

        def bicycle(s, v=v, w=w):  # rear axle moves at v with yaw rate w
            return v * math.cos(s[2]), v * math.sin(s[2]), w

        rear = rk4_step(bicycle, rear, dt)
        assert system.field.clearance(*centre(rear)[:2]) > 0.0
    assert system.in_target(centre(rear)), f"centre {centre(rear)} after {k * dt:g} s"
    assert k * dt < 100.0  # about the 55.6 s of the simulated example
    assert ctl.popen.poll() is None


def set_parameter(ros: RosHarness, node_name: str, name: str, value: float | str):
    client = ros.node.create_client(SetParameters, f"/{node_name}/set_parameters")
    if isinstance(value, str):
        pv = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    else:
        pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(value))
    request = SetParameters.Request(parameters=[ParameterMsg(name=name, value=pv)])
    return ros.call(client, request, f"{node_name}/set_parameters").results[0]


def test_runtime_parameters_are_validated_and_applied(ros: RosHarness) -> None:
    ros.start("controller", {"scenario": str(SCENARIO_9_3), "lockstep": True})
    robot = Robot(ros)
    ros.spin_until(robot.connected_to_controller, what="the controller")

    refused = set_parameter(ros, "controller", "gains.gamma", -1.0)
    assert not refused.successful
    assert refused.reason.startswith("gains.gamma: must be > 0")
    assert not set_parameter(ros, "controller", "v_max", -0.5).successful
    assert not set_parameter(ros, "controller", "model", "point_mass").successful  # start-up only

    def command_at(t: float, v_max: float | None = None) -> Twist:
        if v_max is not None:
            assert set_parameter(ros, "controller", "v_max", v_max).successful
        n = len(robot.commands)
        robot.landmark.publish(landmark(t, 8.0, 3.0))
        robot.odom.publish(odometry(t, 0.0, 0.0, 0.0))
        ros.spin_until(lambda: len(robot.commands) > n, what="a command")
        return robot.commands[-1]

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
            robot.landmark.publish(landmark(t, 8.0, 3.0))
            robot.odom.publish(odometry(t, 0.0, 0.0, 0.0))
            last_odom = t
            # A sync point: the controller has handled this odom before time moves on, so
            # its clock at receipt is within a tick of t however loaded the machine is.
            n = len(robot.commands)
            ros.spin_until(lambda n=n: len(robot.commands) > n, what=f"the command at {t:g}")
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
    ros.start("controller", {"scenario": str(SCENARIO_9_3)})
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
    robot.odom.publish(odometry(0.4, 0.0, 0.0, 0.0))
    ros.spin_until(lambda: robot.commands, what="a command from valid odometry")
    c = robot.commands[-1]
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
        n = len(robot.landmarks)
        # Until the new process is matched (the old one lingers in discovery for a while).
        for _ in range(150):
            robot.odom.publish(odometry(run, *here, 0.0))
            ros.spin_for(0.2)
            if len(robot.landmarks) > n:
                break
        assert len(robot.landmarks) > n, det.text()
        p = robot.landmarks[-1].point
        answers.append((p.x, p.y))
        det.popen.send_signal(signal.SIGINT)
        assert det.popen.wait(timeout=20) == 0
        assert "Traceback" not in det.text()
    assert answers == [(22.0, 18.0), (22.0, 18.0)]
