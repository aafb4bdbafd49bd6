# SPDX-License-Identifier: Apache-2.0
"""Issue 21's run-time fuzz family: random values for every declared parameter of every node
(simulator, landmark_detector, controller, recorder, player) while it runs, with odometry
from a second publisher part of the time (a rogue's: random stamps and poses, NaN and huge
ones too). The nodes stay up, every command is finite and within the vehicle's speed limit
(`max_speed`, which `v_max` never exceeds), and every refusal is one line.

Bounded: a fixed number of examples (hypothesis, no shrinking: a case near a limit would cost
minutes of it), and every wait is a liveness bound, not a measurement.
"""

from __future__ import annotations

import math
from typing import Any

import pytest
from bag_helpers import msg_class
from conftest import RosHarness
from test_robot_odometry import SCENARIO_9_3, odometry

pytest.importorskip("rclpy")

from geometry_msgs.msg import Twist
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import (
    DescribeParameters,
    GetParameters,
    ListParameters,
    SetParameters,
)
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message

from lbcs_ros.bag import BagWriter
from lbcs_ros.ros.processes import pipeline_params
from lbcs_ros.ros.qos import STREAM_QOS

# Our own parameter and odometry checks, fuzzed: the same on each distro,
# so CI runs it on Jazzy only (docs/development.md).
pytestmark = pytest.mark.one_distro

NODES = ("simulator", "landmark_detector", "controller", "recorder", "player")
# A parameter whose purpose is to end the node: set, the node ends as asked.
ENDS_THE_NODE = {("simulator", "exit_on_finish")}
EXAMPLES = 30


def anything() -> st.SearchStrategy[Any]:
    """A value of any parameter type: the wrong type must be refused in one line too."""
    return st.one_of(
        st.floats(allow_nan=True, allow_infinity=True),
        st.floats(min_value=-1e3, max_value=1e3),
        st.integers(min_value=-(2**63), max_value=2**63 - 1),
        st.booleans(),
        st.text(max_size=12),
        st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=4),
        st.lists(st.text(max_size=8), max_size=3))


def in_range(descriptor: Any) -> st.SearchStrategy[Any]:
    """Values a parameter's descriptor allows, and its edges: most should be taken."""
    if descriptor.floating_point_range:
        r = descriptor.floating_point_range[0]
        return st.one_of(st.floats(min_value=r.from_value, max_value=r.to_value),
                         st.sampled_from([r.from_value, r.to_value]))
    if descriptor.integer_range:
        r = descriptor.integer_range[0]
        return st.integers(min_value=r.from_value, max_value=r.to_value)
    if descriptor.type == ParameterType.PARAMETER_BOOL:
        return st.booleans()
    return anything()


class Fleet:
    """The five nodes, their declared parameters, the commands they sent, a rogue odom."""

    def __init__(self, ros: RosHarness, tmp_path: Any) -> None:
        self.ros = ros
        bag = tmp_path / "chatter"
        string = msg_class("std_msgs/msg/String")
        with BagWriter(bag) as writer:
            writer.add_topic("/fuzz_chatter", "std_msgs/msg/String")
            for i in range(20):
                writer.write("/fuzz_chatter", serialize_message(string(data=str(i))),
                             1_700_000_000_000_000_000 + i * 50_000_000)
        params = pipeline_params(SCENARIO_9_3, False, {
            "simulator": {"exit_on_finish": False, "stamped": False, "time_scale": 5.0},
            "controller": {"stamped": False}})
        self.procs = {name: ros.start(name, params[name]) for name in NODES[:3]}
        self.procs["recorder"] = ros.start("recorder", {"output": str(tmp_path / "rec"),
                                                        "topics": ["/cmd_vel"]})
        self.procs["player"] = ros.start("player", {"bag": str(bag), "loop": True,
                                                    "clock": False})
        self.commands: list[Twist] = []
        ros.node.create_subscription(Twist, "cmd_vel", self.commands.append, STREAM_QOS)
        self.rogue: list[Any] = []
        self.clients = {n: ros.node.create_client(SetParameters, f"/{n}/set_parameters")
                        for n in NODES}
        self.declared: dict[str, dict[str, Any]] = {}
        for node in NODES:
            names = ros.call(ros.node.create_client(ListParameters, f"/{node}/list_parameters"),
                             ListParameters.Request(), f"{node}/list_parameters").result.names
            found = ros.call(ros.node.create_client(DescribeParameters,
                                                    f"/{node}/describe_parameters"),
                             DescribeParameters.Request(names=list(names)),
                             f"{node}/describe_parameters").descriptors
            self.declared[node] = {d.name: d for d in found
                                   if (node, d.name) not in ENDS_THE_NODE}

    def set(self, node: str, name: str, value: Any) -> Any:
        try:
            param = Parameter(name, value=value)
        except TypeError:
            return None  # no ROS parameter type holds it (a list of mixed types)
        request = SetParameters.Request(parameters=[param.to_parameter_msg()])
        return self.ros.call(self.clients[node], request, f"{node}/set_parameters").results[0]

    def two_publishers(self, on: bool) -> None:
        if on and not self.rogue:
            self.rogue.append(self.ros.node.create_publisher(Odometry, "odom", STREAM_QOS))
        elif not on and self.rogue:
            self.ros.node.destroy_publisher(self.rogue.pop())

    def alive(self) -> list[str]:
        return [n for n, p in self.procs.items() if p.popen.poll() is not None]


@st.composite
def cases(draw: st.DrawFn, fleet: Fleet) -> tuple[bool, list[tuple[str, str, Any]],
                                                   list[tuple[float, float, float]]]:
    sets = []
    for _ in range(draw(st.integers(min_value=1, max_value=6))):
        node = draw(st.sampled_from(NODES))
        name = draw(st.sampled_from(sorted(fleet.declared[node])))
        descriptor = fleet.declared[node][name]
        value = draw(st.one_of(in_range(descriptor), anything()))
        sets.append((node, name, value))
    odoms = draw(st.lists(st.tuples(
        st.floats(min_value=-1e3, max_value=1e3),
        st.one_of(st.floats(min_value=-50.0, max_value=50.0), st.just(math.nan),
                  st.just(1e200)),
        st.floats(min_value=-50.0, max_value=50.0)), max_size=5))
    return draw(st.booleans()), sets, odoms


def test_random_parameters_and_a_second_odometry_publisher_while_the_nodes_run(
        ros: RosHarness, tmp_path: Any) -> None:
    fleet = Fleet(ros, tmp_path)
    max_speed = fleet.declared["controller"]["max_speed"]
    limit = ros.call(ros.node.create_client(GetParameters, "/controller/get_parameters"),
                     GetParameters.Request(names=["max_speed"]),
                     "controller/get_parameters").values[0].double_value
    assert max_speed.read_only and math.isfinite(limit)
    numeric = (ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_INTEGER)
    for node, declared in fleet.declared.items():  # every number has a finite range
        for name, d in declared.items():
            if d.type not in numeric or name == "use_sim_time":
                continue
            ranges = list(d.floating_point_range) + list(d.integer_range)
            assert ranges and all(math.isfinite(r.from_value) and math.isfinite(r.to_value)
                                  for r in ranges), (node, name)
    ros.spin_until(lambda: len(fleet.commands) > 0, timeout=60.0, what="the first command")
    refusals: list[str] = []

    @settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
              phases=(Phase.generate,), suppress_health_check=list(HealthCheck))
    @given(st.data())
    def example(data: st.DataObject) -> None:
        rogue, sets, odoms = data.draw(cases(fleet))
        fleet.two_publishers(rogue)
        for node, name, value in sets:
            result = fleet.set(node, name, value)
            if result is not None and not result.successful:
                refusals.append(result.reason)
                assert result.reason and "\n" not in result.reason.strip(), (node, name, value,
                                                                          result.reason)
        for i, (t, x, y) in enumerate(odoms):
            for pub in fleet.rogue:
                pub.publish(odometry(t, x, y, 0.1 * i))
        ros.spin_for(0.05)
        assert not fleet.alive(), (fleet.alive(), ros.logs())

    example()
    fleet.two_publishers(False)
    ros.spin_for(1.0)
    assert not fleet.alive(), (fleet.alive(), ros.logs())
    assert refusals  # the strategies reach refusals, not only accepted values
    speeds = [(c.linear.x, c.linear.y, c.angular.z) for c in fleet.commands]
    assert speeds and all(all(math.isfinite(v) for v in s) for s in speeds)
    assert all(math.hypot(s[0], s[1]) <= limit * (1 + 1e-12) for s in speeds), max(
        math.hypot(s[0], s[1]) for s in speeds)
    assert "Traceback" not in ros.logs()
