# SPDX-License-Identifier: Apache-2.0
"""Over real DDS: no non-finite or stale command reaches cmd_vel, every parameter
does what it says. Run-time sets go through the nodes' parameter services, as `ros2 param`."""

from __future__ import annotations

import math
import signal
from typing import Any

import pytest
from conftest import SCENARIOS, RosHarness
from refusals import refusal
from test_robot_odometry import SCENARIO_9_3, Robot, odometry

pytest.importorskip("rclpy")

from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParameters
from rclpy.parameter import Parameter, parameter_value_to_python
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Bool

from lbcs_ros.ros.poses import seconds_to_stamp
from lbcs_ros.ros.qos import LATCHED_QOS, STREAM_QOS
from lbcs_ros.scenario import load_scenario

SCENARIO_9_4 = SCENARIOS / "example_9_4.yaml"


# The test's robot speaks plain Twist; the nodes default to TwistStamped from Kilted on.
TWIST = {"stamped": False}

def set_param(ros: RosHarness, node: str, name: str, value: Any):
    client = ros.node.create_client(SetParameters, f"/{node}/set_parameters")
    request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
    return ros.call(client, request, f"{node}/set_parameters").results[0]


def get_param(ros: RosHarness, node: str, name: str) -> Any:
    client = ros.node.create_client(GetParameters, f"/{node}/get_parameters")
    values = ros.call(client, GetParameters.Request(names=[name]),
                      f"{node}/get_parameters").values
    return parameter_value_to_python(values[0])


def describe(ros: RosHarness, node: str, names: list[str]) -> dict[str, Any]:
    client = ros.node.create_client(DescribeParameters, f"/{node}/describe_parameters")
    found = ros.call(client, DescribeParameters.Request(names=names),
                     f"{node}/describe_parameters").descriptors
    return {d.name: d for d in found}


def wait_line(ros: RosHarness, proc, text: str, timeout: float = 30.0) -> None:
    ros.spin_until(lambda: text in proc.text() or proc.popen.poll() is not None,
                   timeout=timeout, what=f"'{text}' in the {proc.name} log")
    assert text in proc.text(), proc.text()


def one_line_failure(proc) -> str:
    assert proc.popen.wait(timeout=30) == 2, proc.text()
    lines = [line for line in proc.text().splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in proc.text(), proc.text()
    return lines[0]


def finite(c: Twist) -> bool:
    return all(math.isfinite(v) for v in (c.linear.x, c.linear.y, c.angular.z))


# --- start-up values ------------------------------------------------------------------------

@pytest.mark.parametrize(("params", "message"), [
    ({"v_max": math.inf}, "parameter v_max: must be finite, got inf"),
    ({"control_point_offset": math.nan}, "parameter control_point_offset: must be finite"),
    ({"v_max": "fast"}, "parameter v_max: must be a number, got string 'fast'"),
    ({"car.steerin": "feasible"}, "parameter car.steerin: no such parameter of "
     "controller (did you mean 'car.steering'?)"),
], ids=["inf", "nan", "string", "unknown"])
def test_bad_start_up_parameter_is_one_line(ros: RosHarness, params: dict,
                                            message: str) -> None:
    proc = ros.start("controller", {"scenario": str(SCENARIO_9_4), **params})
    assert message in one_line_failure(proc)


@pytest.mark.parametrize(("node", "params", "text"), [
    ("controller", {"scenario": str(SCENARIO_9_4), "v_max": math.inf},
     "parameter v_max: must be finite, got inf"),
    ("player", {"bag": "/", "rate": math.nan}, "parameter rate: must be finite, got nan"),
])
def test_a_start_up_refusal_is_the_nodes_fatal_log_line_for_control_and_bag_nodes(
        ros: RosHarness, node: str, params: dict, text: str) -> None:
    """Issue 21: a bag node said `player: ...`, a control node `[FATAL] [controller]: ...`;
    both now say rclpy's own FATAL line, `[FATAL] [time] [name]: text`."""
    assert refusal(one_line_failure(ros.start(node, params)), node) == text


def test_integers_are_doubles_and_every_schema_key_is_a_parameter(ros: RosHarness) -> None:
    """`-p time_scale:=10`, `-p v_max:=1`; car.steering (not in the file)
    is declared with its default and can be set; ranges and read-only in the descriptors."""
    sim = ros.start("simulator", {"scenario": str(SCENARIO_9_4), "time_scale": 10,
                                  "wait_for_subscribers": 5})
    ctl = ros.start("controller", {"scenario": str(SCENARIO_9_4), "v_max": 1, "max_speed": 2,
                                   "car.steering": "feasible"})
    wait_line(ros, sim, "real time x10")
    wait_line(ros, ctl, "v_max 1,")
    assert get_param(ros, "controller", "car.steering") == "feasible"
    assert get_param(ros, "simulator", "car.steering") == "paper"  # the schema's default
    assert get_param(ros, "simulator", "stall.dwell") == 5.0
    refused = set_param(ros, "controller", "v_max", -1)  # an integer: range, not type
    assert not refused.successful and "out of range" in refused.reason, refused.reason
    assert set_param(ros, "controller", "v_max", 2).successful
    assert get_param(ros, "controller", "v_max") == 2.0
    assert not set_param(ros, "controller", "v_max", math.inf).successful
    found = describe(ros, "controller", ["v_max", "odom_timeout", "lockstep", "gains.gamma"])
    assert found["v_max"].floating_point_range[0].from_value == 0.0
    assert not found["v_max"].read_only
    assert found["odom_timeout"].floating_point_range[0].to_value == 3600.0
    assert found["lockstep"].read_only and not found["gains.gamma"].read_only
    sim_found = describe(ros, "simulator", ["wait_for_subscribers", "time_scale"])
    assert sim_found["wait_for_subscribers"].integer_range[0].from_value == 0
    assert sim_found["time_scale"].floating_point_range[0].to_value == 1000.0


def test_runtime_sets_are_applied_or_refused_as_read_only(ros: RosHarness) -> None:
    """`odom_timeout` is applied (the watchdog then says 0.2 s); lockstep, stamped are
    read-only; -1, nan and an unknown name are refused."""
    ctl = ros.start("controller", {"scenario": str(SCENARIO_9_3), **TWIST})
    robot = Robot(ros)
    ros.spin_until(robot.connected_to_controller, what="the controller")
    for name, value in (("lockstep", True), ("stamped", True), ("odom_qos", "best_effort"),
                        ("model", "point_mass")):
        result = set_param(ros, "controller", name, value)
        assert not result.successful and "read-only" in result.reason, (name, result.reason)
    for value in (-1.0, math.nan):
        assert not set_param(ros, "controller", "odom_timeout", value).successful
    # An unknown name was answered "Invalid access to undeclared
    # parameter(s): []"; now as at start-up, with the name and the nearest valid one.
    unknown = set_param(ros, "controller", "odom_timout", 0.2)
    assert not unknown.successful
    assert unknown.reason.startswith("parameter odom_timout: no such parameter of controller "
                                     "(did you mean 'odom_timeout'?)"), unknown.reason
    # `ros2 param set /controller odom_timeout nan` sends a string (YAML spells NaN .nan).
    words = set_param(ros, "controller", "odom_timeout", "nan")
    assert not words.successful and "odom_timeout" in words.reason, words.reason
    assert "Wrong parameter type" not in words.reason
    assert set_param(ros, "controller", "odom_timeout", 0.2).successful
    assert set_param(ros, "controller", "control_point_offset", 2.0).successful
    robot.ask(ros, 0.0, (0.0, 0.0, 0.0), (8.0, 3.0))
    wait_line(ros, ctl, "(odom_timeout 0.2 s); commanding zero")


# --- commands -------------------------------------------------------------------------------

def test_huge_and_odd_odometry_never_kills_the_controller(ros: RosHarness) -> None:
    """(1e200, 1e200) gets a zero command and a warning; the nodes live on. Commands are
    stamped: the answer to the huge odometry is the one with its stamp (under load a late
    answer to the first question, asked again, came before it)."""
    ctl = ros.start("controller", {"scenario": str(SCENARIO_9_3), "stamped": True})
    det = ros.start("landmark_detector", {"scenario": str(SCENARIO_9_3)})
    robot = Robot(ros, stamped=True)
    ros.spin_until(lambda: robot.connected_to_controller()
                   and robot.odom.get_subscription_count() >= 2, what="the nodes")
    ros.spin_until(lambda: robot.ask(ros, 0.0, (0.0, 0.0, 0.0), (8.0, 3.0)).twist.linear.x
                   != 0.0, what="a command once the action landmark is in")
    huge = robot.ask(ros, 0.1, (1e200, 1e200, 0.0), (8.0, 3.0)).twist
    assert (huge.linear.x, huge.angular.z) == (0.0, 0.0)
    odd = odometry(0.2, 1e-320, -1e154, 0.0)
    odd.pose.pose.orientation.z, odd.pose.pose.orientation.w = 3.0, 4.0  # not unit
    n = len(robot.commands)
    ros.spin_until(lambda: len(robot.commands) > n, what="the answer to odd odometry",
                   resend=lambda: robot.odom.publish(odd))
    # Still alive and commanding (answers to the odd odometry sent again may come first).
    ros.spin_until(lambda: robot.commands[-1].twist.linear.x != 0.0, what="a command again",
                   resend=lambda: robot.odom.publish(odometry(0.3, 0.0, 0.0, 0.0)))
    assert all(abs(c.twist.linear.x) <= 1.0 for c in robot.commands)
    assert all(finite(c.twist) for c in robot.commands)
    wait_line(ros, ctl, "no finite command")
    assert ctl.popen.poll() is None and det.popen.poll() is None, ros.logs()
    assert "Traceback" not in ctl.text() + det.text()


# --- the controller -------------------------------------------------------------------------

def test_dead_clock_still_trips_the_watchdog(ros: RosHarness) -> None:
    """With use_sim_time, /clock stops with the odometry: zero, on the wall clock."""
    ros.start("controller", {"scenario": str(SCENARIO_9_3), **TWIST, "use_sim_time": True,
                             "odom_timeout": 0.3})
    robot = Robot(ros)
    clock = ros.node.create_publisher(Clock, "/clock", STREAM_QOS)
    ros.spin_until(lambda: robot.connected_to_controller() and clock.get_subscription_count(),
                   what="the controller")
    for i in range(1, 6):
        clock.publish(Clock(clock=seconds_to_stamp(0.1 * i)))
        moving = robot.ask(ros, 0.1 * i, (0.0, 0.0, 0.0), (8.0, 3.0))
    assert moving.linear.x != 0.0
    # The last command is the watchdog's zero; the answers to odometry sent again (a slow
    # answer under load) may come before it, so it is not always the next one.
    ros.spin_until(lambda: (robot.commands[-1].linear.x, robot.commands[-1].angular.z)
                   == (0.0, 0.0), what="the watchdog's zero command")


def test_stalled_is_false_from_the_start(ros: RosHarness) -> None:
    """A late subscriber can tell "not stalled" from "no controller"."""
    ctl = ros.start("controller", {"scenario": str(SCENARIO_9_3), **TWIST})
    wait_line(ros, ctl, "car laws")
    heard: list[Bool] = []
    ros.node.create_subscription(Bool, "lbcs/stalled", heard.append, LATCHED_QOS)
    ros.spin_until(lambda: heard, what="lbcs/stalled")
    assert heard[0].data is False


# --- the simulator --------------------------------------------------------------------------

def test_lone_simulator_publishes_its_start_standing_still(ros: RosHarness) -> None:
    """Nothing else running; odom of the start pose and one line on what is awaited."""
    sim = ros.start("simulator", {"scenario": str(SCENARIO_9_4)})
    heard: list[Odometry] = []
    ros.node.create_subscription(Odometry, "odom", heard.append, STREAM_QOS)
    ros.spin_until(lambda: len(heard) >= 2, what="odom from a lone simulator")
    p = heard[-1].pose.pose.position
    start = load_scenario(SCENARIO_9_4).start
    assert (p.x, p.y) == start[:2] and heard[-1].twist.twist.linear.x == 0.0
    assert sim.text().count("waiting for 2 odom subscriber(s) and a cmd_vel publisher") == 1


def test_simulator_holds_still_when_commands_stop(ros: RosHarness) -> None:
    """The last command is applied only until cmd_vel_timeout; then at rest."""
    sim = ros.start("simulator", {"scenario": str(SCENARIO_9_4), **TWIST, "wait_for_subscribers": 0,
                                  "time_scale": 5.0, "cmd_vel_timeout": 0.3})
    heard: list[Odometry] = []
    ros.node.create_subscription(Odometry, "odom", heard.append, STREAM_QOS)
    cmd = ros.node.create_publisher(Twist, "cmd_vel", STREAM_QOS)
    ros.spin_until(lambda: heard and cmd.get_subscription_count(), what="the simulator")
    go = Twist()
    go.linear.x = 0.5

    def moving() -> bool:
        return len(heard) > 2 and heard[-1].twist.twist.linear.x == 0.5

    ros.spin_until(moving, what="the simulator to move", resend=lambda: cmd.publish(go),
                   every=0.05)
    wait_line(ros, sim, "holding the vehicle still")
    rest = len(heard)
    ros.spin_until(lambda: len(heard) > rest + 5, what="odom at rest")
    still = heard[rest:]
    assert all(o.twist.twist.linear.x == 0.0 for o in still)
    assert len({o.pose.pose.position.x for o in still}) == 1
    assert heard[-1].pose.pose.position.x > 0.0
    assert sim.text().count("holding the vehicle still") == 1


# --- acceptance: fault injection in real time ---------------------------------------------

@pytest.mark.parametrize("victim", ["landmark_detector", "controller", "simulator"])
def test_sigkill_mid_run_leaves_the_vehicle_at_rest(ros: RosHarness, victim: str) -> None:
    from run_monitor import RunMonitor

    from lbcs_ros.ros.processes import pipeline_params

    system = load_scenario(SCENARIO_9_4).build_system()
    monitor = RunMonitor(context=ros.context)
    ros.executor.add_node(monitor)
    # On /clock: a killed simulator also stops the clock of the others.
    params = pipeline_params(SCENARIO_9_4, False, {
        "simulator": {"time_scale": 5.0, "wait_for_subscribers": 3, "exit_on_finish": False},
        "landmark_detector": {"use_sim_time": True}, "controller": {"use_sim_time": True}})
    procs = {name: ros.start(name, params[name]) for name in ("landmark_detector", "controller")}
    ros.spin_until(monitor.connected, what="the detector's and controller's publishers")
    procs["simulator"] = ros.start("simulator", params["simulator"])
    odom, cmds = monitor.streams.odom, monitor.streams.commands
    ros.spin_until(lambda: odom and odom[-1][0] > 5e9 and cmds and cmds[-1][1] != 0.0,
                   what="the run to be under way")
    procs[victim].popen.send_signal(signal.SIGKILL)
    procs[victim].popen.wait(timeout=30)
    if victim == "simulator":  # the last command is the controller's zero (its watchdog)
        ros.spin_until(lambda: cmds[-1][1:] == (0.0, 0.0, 0.0), what="a zero cmd_vel")
        n = len(cmds)
        ros.spin_for(1.0)
        assert all(c[1:] == (0.0, 0.0, 0.0) for c in cmds[n - 1:])
    else:  # the vehicle is at rest: odom stands still
        def resting() -> bool:
            return len(odom) > 10 and len({o[1:3] for o in odom[-10:]}) == 1

        ros.spin_until(resting, timeout=60, what="the vehicle to stop")
        if victim == "landmark_detector":
            assert cmds[-1][1:] == (0.0, 0.0, 0.0)
    assert min(system.field.clearance(o[1], o[2]) for o in odom) > 0.0
    assert "collided" not in procs["simulator"].text()
    for name, proc in procs.items():
        if name != victim:
            assert proc.popen.poll() is None, proc.text()
