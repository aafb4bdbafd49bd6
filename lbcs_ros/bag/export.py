# SPDX-License-Identifier: Apache-2.0
"""A recorded run back as a `Run`, and the recorded commands checked against the code.

Needs no rclpy: messages are decoded from CDR with the message definitions stored in the
bag (mcap_ros2's decoder). The scenario comes from the bag's `lbcs/scenario` topic (the
landmark detector publishes it, latched) unless one is given. A run that took goals is read
in the plans it recorded (`lbcs/plan`, `lbcs/plan_stamp`: `lbcs_ros.runtime.goals`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

from lbcs_ros.bag.errors import BagError
from lbcs_ros.bag.reader import BagReader
from lbcs_ros.bag.streams import Streams, assemble_run
from lbcs_ros.core import Run, ScenarioError
from lbcs_ros.core.frames import body_to_command, command_to_body, quaternion_to_yaw
from lbcs_ros.runtime.goals import follow_plan, obstacles_inputs, plan_inputs
from lbcs_ros.runtime.map_frame import NO_DISKS
from lbcs_ros.runtime.pairing import PlanFollower, PlanParts
from lbcs_ros.runtime.safety import CommandGuard, CommandRamp
from lbcs_ros.runtime.stamps import stamp_ns
from lbcs_ros.scenario import Scenario, parse_scenario


@dataclass(frozen=True)
class Topics:
    """Where the run's messages are in the bag (remapped runs: give the names used)."""

    odom: str = "/odom"
    cmd_vel: str = "/cmd_vel"
    action_landmark: str = "/action_landmark"
    subsystem: str = "/lbcs/subsystem"
    lyapunov: str = "/lbcs/lyapunov"
    guard_scale: str = "/lbcs/guard_scale"
    scenario: str = "/lbcs/scenario"
    plan: str = "/lbcs/plan"
    plan_stamp: str = "/lbcs/plan_stamp"
    obstacles: str = "/lbcs/obstacles"


def decoded(reader: BagReader, topics: set[str]) -> Iterator[tuple[str, Any]]:
    """(topic, message) in log-time order, decoded with the bag's own definitions."""
    factory = DecoderFactory()
    decoders: dict[str, Callable[[bytes], Any]] = {}
    for ident, name in enumerate(sorted(topics & set(reader.topics)), start=1):
        info = reader.topics[name]
        # The factory caches decoders by schema id: one id per topic.
        schema = Schema(id=ident, name=info.msgtype, encoding=info.msgdef_encoding or "ros2msg",
                        data=info.msgdef.encode())
        try:
            decoder = factory.decoder_for(info.serialization_format or "cdr", schema)
        except Exception as exc:  # a damaged definition: mcap_ros2's parser raises anything
            raise BagError(name, f"cannot decode {info.msgtype}: its definition is not valid "
                           f"({type(exc).__name__})") from None
        if decoder is None:
            raise BagError(name, f"cannot decode {info.msgtype} ({info.msgdef_encoding})")
        decoders[name] = decoder
    for msg in reader.messages(set(decoders)):
        try:
            yield msg.topic, decoders[msg.topic](msg.data)
        except Exception as exc:  # a corrupt payload: one line, naming the topic
            raise BagError(msg.topic, f"undecodable message at {msg.log_time_ns} ns: "
                           f"{type(exc).__name__}") from None


Source = str | Path | BagReader  # a bag, or a reader of it already open


@contextmanager
def _opened(source: Source, tolerant: bool) -> Iterator[BagReader]:
    """`source` itself if it is an open reader (a bag is read, or scanned, once), else a
    reader of it for the `with` block."""
    if isinstance(source, BagReader):
        yield source
        return
    with BagReader(source, tolerant=tolerant) as reader:
        yield reader


def read_streams(path: Source, topics: Topics = Topics(),
                 tolerant: bool = False) -> tuple[dict[str, Any] | None, Streams, list[str]]:
    """The scenario mapping (or None), the run's messages as `Streams`, and warnings."""
    streams = Streams()
    scenario: dict[str, Any] | None = None
    wanted = {topics.odom, topics.cmd_vel, topics.action_landmark, topics.subsystem,
              topics.lyapunov, topics.guard_scale, topics.scenario}
    with _opened(path, tolerant) as reader:
        if topics.odom not in reader.topics:
            raise BagError(str(path), f"no {topics.odom} topic (a run records nav_msgs/Odometry)")
        for topic, m in decoded(reader, wanted):
            try:
                found = _take(streams, topics, topic, m)
            except (AttributeError, TypeError, ValueError, OverflowError, RecursionError) as exc:
                # A topic of another type than a run records, or a scenario that is no JSON.
                what = ("not JSON" if topic == topics.scenario else
                        f"{reader.topics[topic].msgtype} is not what a run records here")
                raise BagError(topic, f"{what} ({type(exc).__name__}: {exc})") from None
            if scenario is None and found is not None:
                scenario = found
        warnings = list(reader.warnings)
    return scenario, streams, warnings


def _take(streams: Streams, topics: Topics, topic: str, m: Any) -> Any:
    """Add message `m` of `topic` to `streams`; the scenario mapping for its topic."""
    if topic == topics.odom:
        stamp = stamp_ns(m.header.stamp)
        if streams.odom and streams.odom[-1][0] == stamp:
            return None  # sent again (the simulator's lockstep_resend): the same step
        p, q = m.pose.pose.position, m.pose.pose.orientation
        streams.odom.append((stamp, float(p.x), float(p.y),
                             quaternion_to_yaw(q.x, q.y, q.z, q.w)))
    elif topic == topics.cmd_vel:
        twist = m.twist if hasattr(m, "header") else m
        stamp = stamp_ns(m.header.stamp) if hasattr(m, "header") else None
        streams.commands.append((stamp, float(twist.linear.x), float(twist.linear.y),
                                 float(twist.angular.z)))
    elif topic == topics.action_landmark:
        streams.landmarks.append((stamp_ns(m.header.stamp), float(m.point.x), float(m.point.y)))
    elif topic == topics.subsystem:
        streams.subsystems.append(int(m.data))
    elif topic == topics.lyapunov:
        streams.lyapunov.append(float(m.data))
    elif topic == topics.guard_scale:
        streams.guard_scales.append(float(m.data))
    elif topic == topics.scenario:
        return json.loads(m.data)  # ValueError (not JSON) and RecursionError: the caller
    return None


def plan_follower(path: Source, scenario: Scenario, topics: Topics = Topics(),
                  tolerant: bool = False) -> PlanFollower:
    """The recorded plans as the controller followed them (each among its lbcs/obstacles,
    paired by the plan's id; a bag without that topic: none beyond the scenario's); with no
    plans, the scenario's own."""
    follower = PlanFollower(lambda inputs: scenario.build_system() if inputs is None
                            else follow_plan(scenario, inputs).build_system())
    with _opened(path, tolerant) as reader:
        parts = PlanParts() if topics.obstacles in reader.topics else None
        for topic, m in decoded(reader, {topics.plan, topics.plan_stamp, topics.obstacles}):
            whole = None
            try:
                if topic == topics.plan_stamp:
                    follower.add_stamp(stamp_ns(m.header.stamp), stamp_ns(m.time_ref))
                    continue
                if topic == topics.obstacles:
                    if parts is not None:
                        ident, disks = obstacles_inputs(m)
                        whole = parts.obstacles(ident, disks)
                else:
                    inputs = plan_inputs(m)
                    if inputs is not None:
                        ident, start, goal, radius = inputs
                        whole = ((ident, start, goal, NO_DISKS, radius) if parts is None
                                 else parts.path(*inputs))
            except (AttributeError, TypeError, ValueError, OverflowError) as exc:
                raise BagError(topic, f"{reader.topics[topic].msgtype} is not what a run "
                               f"records here ({type(exc).__name__}: {exc})") from None
            if whole is not None:
                try:
                    follower.add_plan(*whole)
                except ScenarioError as exc:
                    raise BagError(topics.plan, f"plan of {whole[0]} ns: {exc}") from None
    return follower


def scenario_of(path: str | Path, recorded: dict[str, Any] | None,
                scenario: Scenario | None, overrides: Mapping[str, Any] | None) -> Scenario:
    """The given scenario, else the recorded one (with `overrides`)."""
    if scenario is not None:
        return scenario
    if recorded is None:
        raise BagError(str(path), "no /lbcs/scenario in the bag: give the scenario file")
    try:
        return parse_scenario(recorded, overrides, source=f"{path} (lbcs/scenario)")
    except ScenarioError as exc:
        raise BagError(f"{path} (lbcs/scenario)", str(exc)) from None


def run_status(reached: bool, t_end: float, t_final: float, dt: float, damaged: bool) -> str:
    """What the recorded run came to, as far as the bag shows.

    ``reached`` (the last odometry is in the target), ``timeout`` (the run went on to
    ``t_final`` without reaching it), ``truncated`` (a damaged bag read with ``tolerant``
    stops before either: the rest of the run is lost) or ``incomplete`` (an intact bag whose
    recording stopped before the run ended). Odom stamps are the simulator's run time.
    """
    if reached:
        return "reached"
    if t_end >= t_final - 0.5 * dt:
        return "timeout"
    return "truncated" if damaged else "incomplete"


def bag_to_run(path: str | Path, scenario: Scenario | None = None,
               topics: Topics = Topics(), tolerant: bool = False) -> Run:
    """The recorded run as a `Run`: the same table `lbcs simulate` writes.

    Its status is `run_status`'s: a cut-short bag read with `tolerant` is ``truncated``, not
    a ``timeout``.
    """
    with BagReader(path, tolerant=tolerant) as reader:
        recorded, streams, damage = read_streams(reader, topics)
        sc = scenario_of(path, recorded, scenario, None)
        system = sc.build_system()
        if not streams.odom:
            raise BagError(str(path), f"no messages on {topics.odom}")
        # The target is the last goal's, if the run took goals.
        follower = plan_follower(reader, sc, topics)
    stamp, x, y, yaw = streams.odom[-1]
    last = follower.systems[follower.stamps.get(stamp, max(follower.systems))]
    status = run_status(last.in_target((x, y, yaw)), stamp * 1e-9, sc.integration.t_final,
                        sc.integration.dt, bool(damage))
    run = assemble_run(system, streams, status, "recorded", sc.world())
    run.notes["source"] = str(path)
    return run


@dataclass(frozen=True)
class ControllerCheck:
    """Recorded cmd_vel against the current controller on the recorded inputs."""

    steps: int
    worst_step: int
    worst_difference: float
    tolerance: float

    @property
    def passed(self) -> bool:
        return self.worst_difference <= self.tolerance


def check_controller(path: str | Path, scenario: Scenario | None = None,
                     overrides: Mapping[str, Any] | None = None, tolerance: float = 1e-9,
                     topics: Topics = Topics()) -> ControllerCheck:
    """Feed every recorded odom and its action landmark to the controller of this code.

    Commands pair with the odom they answer as in `assemble_run` (by stamp when stamped,
    else in order of the odom stamps, which is exact for lockstep recordings). Each action
    landmark is read in the plan it was selected with (`plan_follower`). The difference of a step is
    the largest absolute difference over linear.x, linear.y and angular.z. With the scenario's
    acceleration `limits`, each command is limited from the recorded command before it over
    the difference of their odom stamps (the controller's lockstep timing; the first from
    rest), as the controller does (`CommandRamp`), then through the held-command guard
    (`CommandGuard`, the scenario's `guard`).
    """
    with BagReader(path) as reader:
        recorded, streams, _ = read_streams(reader, topics)
        sc = scenario_of(path, recorded, scenario, overrides)
        if sc.lidar is not None:  # the controller took those moving disks as tracks only
            sc = sc.without_moving()
        follower = plan_follower(reader, sc, topics)
    ramp = CommandRamp()
    guard = CommandGuard(sc.guard, sc.integration.dt)
    landmarks = {s: (x, y) for s, x, y in streams.landmarks}
    by_stamp = {c[0]: c for c in streams.commands if c[0] is not None}
    read: dict[int, Any] = {}  # stamp -> its landmark read in its plan (odom comes again)
    worst, worst_step, steps = 0.0, -1, 0
    # An odom sent again (lockstep_resend) got no second Twist, unless its answer was lost
    # (`nodes.lockstep`; the run then waited for it): pair each stamp once.
    odom = list({o[0]: o for o in streams.odom}.values())
    for i, (stamp, x, y, yaw) in enumerate(odom):
        cmd = by_stamp.get(stamp) if by_stamp else (
            streams.commands[i] if i < len(streams.commands) else None)
        point = landmarks.get(stamp)
        if cmd is None or point is None:
            continue
        if stamp not in read:
            ready = follower.add_landmark(stamp, *point)
            if not ready:
                continue  # its plan stamp was not recorded (the recorder came late)
            read[stamp] = ready[0]
        sub, system = read[stamp].sub, read[stamp].system
        if sub is None:
            raise BagError(topics.action_landmark, f"step {i}: ({point[0]:g}, {point[1]:g}) "
                           "is no landmark of the scenario or its plans")
        pose = (x, y, yaw)
        t = stamp * 1e-9
        system.place_moving(t)  # the moving disks where the controller had them
        control = system.controller_output(pose, sub)
        if not system.in_target(pose):  # the target's zero is not limited
            control = ramp.limited(control, t, sc.limits, system.model, sc.integration.dt,
                                   lambda c, s=system, p=pose, t=t: guard.scaled(s, p, c, t))
        ours = command_to_body(control, yaw, system.model)
        ramp.previous, ramp.time = body_to_command(*cmd[1:], yaw, system.model), t
        diff = max(abs(a - b) for a, b in zip(ours, cmd[1:], strict=True))
        if math.isnan(diff) or diff > worst:
            worst, worst_step = (math.inf if math.isnan(diff) else diff), i
        steps += 1
    if steps == 0:
        raise BagError(str(path), "no odom with its command and action landmark to compare")
    return ControllerCheck(steps, worst_step, worst, tolerance)
