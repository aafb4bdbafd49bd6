# SPDX-License-Identifier: Apache-2.0
"""The simulator node's rclpy side: its parameters, and its outputs (odom, /clock, /tf and
the world markers; scan and map through `lbcs_ros.ros.sim_sensors`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from visualization_msgs.msg import Marker, MarkerArray

from lbcs_ros.core.frames import yaw_to_quaternion
from lbcs_ros.core.vehicles import State
from lbcs_ros.ros import markers
from lbcs_ros.ros.cmd_vel import declare_stamped
from lbcs_ros.ros.params import NodeParameters
from lbcs_ros.ros.poses import seconds_to_stamp
from lbcs_ros.ros.qos import LATCHED_QOS, STREAM_QOS
from lbcs_ros.ros.runner import wait_for_acknowledgements
from lbcs_ros.ros.scenario_params import ScenarioParameters
from lbcs_ros.ros.sim_sensors import SimSensors
from lbcs_ros.ros.tf import TfBroadcaster
from lbcs_ros.runtime.safety import CommandHold, Twist3
from lbcs_ros.runtime.sim_world import SimulatedScan, moving_disks, own_obstacles
from lbcs_ros.runtime.start import PipelineStart

if TYPE_CHECKING:
    from lbcs_ros.ros.nodes.simulator import Simulator
    from lbcs_ros.runtime.plant import Plant
    from lbcs_ros.scenario import Scenario
    from lbcs_ros.scenario.model import CarParams

# exit_on_finish: wall s to wait for the subscribers to acknowledge the final state.
EXIT_ACK_TIMEOUT = 5.0


def declare_simulator(node: Simulator) -> tuple[bool, float]:
    """Declare the simulator's parameters onto `node` (the scenario's, then its own);
    returns (cmd_vel stamped, marker_rate)."""
    params = node.node_params = NodeParameters(node)
    node.params = ScenarioParameters(params)
    scenario = node.scenario = node.params.scenario
    rate = params.declare("rate", 1.0 / scenario.integration.dt,
                          "steps per second of simulated time (default 1 / integration.dt)",
                          lo=0.0, hi=1e6, lo_open=True)
    node.dt = 1.0 / rate
    node.lockstep = bool(params.declare(
        "lockstep", False, "integrate step k only after the command for odom k"))
    node.time_scale = params.declare(
        "time_scale", 1.0, "real-time mode: simulated s per wall s", lo=0.0, hi=1000.0,
        lo_open=True, on_change=node.set_time_scale)
    node.publish_clock = bool(params.declare(
        "publish_clock", True, "publish /clock",
        on_change=lambda v: setattr(node, "publish_clock", v)))
    # Start-up only: odom, /tf and the markers are all stamped with these frames.
    node.frame_id = params.declare("frame_id", "odom", "odometry frame (REP 105)")
    node.child_frame_id = params.declare("child_frame_id", "base_link", "body frame")
    stamped = declare_stamped(node)
    peers = params.declare(
        "wait_for_subscribers", 2, "odom subscribers (and a cmd_vel publisher) to wait for "
        "before step 0; 0 starts at once", lo=0, hi=1000)
    clock_peers = params.declare(
        "wait_for_clock_subscribers", 0, "/clock subscribers (e.g. a recorder) to wait "
        "for too", lo=0, hi=1000)
    # DDS matches the two ends of a topic separately: the far end of a link that looks
    # connected from here can lag, and what is sent before it catches up is lost.
    start_delay = params.declare(
        "start_delay", 0.5, "s from the pipeline looking connected to step 0", lo=0.0,
        hi=3600.0)
    node.gate = PipelineStart(peers, clock_peers, start_delay, node.lockstep)
    node.resend_after = params.declare(
        "lockstep_resend", 1.0, "lockstep: republish odom k if no command after this (s)",
        lo=0.0, hi=3600.0, lo_open=True, on_change=lambda v: setattr(node, "resend_after", v))
    node.hold = CommandHold(
        params.declare("cmd_vel_timeout", 0.5, "real time: hold the vehicle still when "
                       "the newest cmd_vel is older than this (wall s; 0 = never)",
                       lo=0.0, hi=3600.0,
                       on_change=lambda v: setattr(node.hold, "timeout", v)),
        params.declare("command_wait", 0.2, "real time: a step waits up to this long "
                       "(wall s) for the command answering the odom before it; 0 = a "
                       "free-running clock", lo=0.0, hi=60.0,
                       on_change=lambda v: setattr(node.hold, "wait", v)))
    node.exit_on_finish = bool(params.declare(
        "exit_on_finish", False, "exit once t_final or the target is reached",
        on_change=lambda v: setattr(node, "exit_on_finish", v)))
    marker_rate = params.declare(
        "marker_rate", 5.0, "world marker updates per wall s (Hz)", lo=0.0, hi=1000.0,
        lo_open=True, on_change=node.set_marker_rate)
    node.tf = declare_tf(node, params)
    params.refuse_unknown_overrides()
    return stamped, marker_rate


def declare_tf(node: Simulator, params: NodeParameters) -> TfBroadcaster | None:
    # Declared whatever the first says, so that an override of another is not unknown.
    publish = params.declare("publish_tf", True, "broadcast frame_id -> child_frame_id on /tf")
    node.map_frame = params.declare("map_frame_id", "map", "map frame (REP 105)")
    with_map = params.declare(
        "publish_map_odom_tf", node.scenario.world_map is not None, "also map_frame_id -> "
        "frame_id (map_odom; default whether the scenario has a map): on /tf_static, on "
        "/tf when it drifts; a map_odom that is not the identity is always published")
    sensors = node.sensors = SimSensors(node, params, node.scenario)
    if not publish:
        return None
    with_map = with_map or not sensors.map_odom.identity
    return TfBroadcaster(node, node.frame_id, node.child_frame_id,
                         node.map_frame if with_map else None, sensors.map_odom,
                         sensors.mounting)


class SimulatorOutputs:
    """odom (one message, refilled: building an Odometry costs ~50 us), /clock, /tf and the
    world markers (latched)."""

    def __init__(self, node: Node, frame_id: str, child_frame_id: str,
                 tf: TfBroadcaster | None) -> None:
        self.node = node
        self.frame_id = frame_id
        self.tf = tf
        self.world: list[Marker] = []
        self.odom = node.create_publisher(Odometry, "odom", STREAM_QOS)
        self.msg = Odometry()
        self.msg.header.frame_id = frame_id
        self.msg.child_frame_id = child_frame_id
        self.clock = node.create_publisher(Clock, "/clock", STREAM_QOS)
        self.markers = node.create_publisher(MarkerArray, "lbcs/world_markers", LATCHED_QOS)
        self.sensors: SimSensors = node.sensors  # type: ignore[attr-defined]
        self.sensors.publish_map(node.map_frame)  # type: ignore[attr-defined]

    def publish_scans(self, scans: list[SimulatedScan]) -> None:
        """The scans a step finished, before the odometry of its end (which covers their
        last beams, so a consumer that waits for it places them at once)."""
        if scans:
            self.sensors.publish_scans(scans)

    def publish_odom(self, t: float, state: State, twist: Twist3, car: CarParams | None,
                     publish_clock: bool) -> None:
        """The pose at `t` and, as the twist of base_link in base_link, the held command;
        for the car the centre moves at (v, eta w / 2) in the body frame, by (41)."""
        x, y, yaw = state
        stamp = seconds_to_stamp(t)
        msg = self.msg
        msg.header.stamp = stamp
        msg.pose.pose.position.x = x
        msg.pose.pose.position.y = y
        q = yaw_to_quaternion(yaw)
        o = msg.pose.pose.orientation
        o.x, o.y, o.z, o.w = q
        lx, ly, wz = twist
        if car is not None:
            ly = 0.5 * car.eta * wz
        msg.twist.twist.linear.x, msg.twist.twist.linear.y = lx, ly
        msg.twist.twist.angular.z = wz
        if publish_clock:
            self.clock.publish(Clock(clock=stamp))
        if self.tf is not None:  # before odom: a user of odom k finds its transform
            self.tf.publish(stamp, x, y, q, t)
        self.odom.publish(msg)

    def set_world(self, scenario: Scenario, t: float) -> None:
        """The world's markers (obstacles, landmarks, target) of `scenario`, stamped `t`.
        Not the disks covering a map (thousands: 170 ms to send, 3.7 MB, on depot): the
        map itself is on `map`."""
        self.world = markers.world_markers(scenario, seconds_to_stamp(t), self.frame_id,
                                           self.sensors.unknown, own_obstacles(scenario))

    def publish_markers(self, scenario: Scenario, plant: Plant) -> None:
        """The world's markers, the vehicle's, and the moving obstacles where they are at
        the plant's time (each publish moves them)."""
        stamp = seconds_to_stamp(plant.t)
        vehicle = markers.vehicle_markers(scenario, plant.state, stamp, plant.trajectory,
                                          self.frame_id)
        if scenario.moving_obstacles:
            disks = moving_disks(scenario.moving_obstacles, np.array([plant.t]))[0]
            vehicle += markers.moving_markers(disks, scenario.robot_radius, stamp,
                                              self.frame_id)
        self.markers.publish(markers.as_array(self.world + vehicle))

    def exit(self, code: int) -> None:
        """exit_on_finish: the final odom is the run's result, so it must reach every
        subscriber before the process, and with it the writer that would resend it, is gone."""
        late = wait_for_acknowledgements(
            [self.odom, self.clock, self.markers, None if self.tf is None else self.tf.pub,
             getattr(self.sensors, "scan_pub", None)],
            EXIT_ACK_TIMEOUT)
        if late:
            self.node.get_logger().warning(
                f"exiting with the last {', '.join(late)} not acknowledged by every "
                f"subscriber within {EXIT_ACK_TIMEOUT:g} s")
        raise SystemExit(code)
