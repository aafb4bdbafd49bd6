# SPDX-License-Identifier: Apache-2.0
"""A lockstep bag replayed in its simulated time: /odom at 1/dt Hz of the ROS clock the
player publishes, and a controller on that clock computing the commands the bag holds.

The pacing test plays bags/example_9_4 (68.7 s of motion) at the rates in
$LBCS_REPLAY_RATES (default "10", about 7 s; "1,10" adds the full 69 s real-time replay).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import pytest
from conftest import ROOT, RosHarness

from lbcs_ros.bag import BagReader
from lbcs_ros.bag.export import read_streams
from lbcs_ros.bag.simtime import SimClock

BAG = ROOT / "bags" / "example_9_4"
RATES = [float(r) for r in os.environ.get("LBCS_REPLAY_RATES", "10").split(",") if r.strip()]


def _ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


class Arrivals:
    """/clock and /odom as this process receives them, with the middleware's stamps."""

    def __init__(self, node: Any) -> None:
        from nav_msgs.msg import Odometry
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock

        qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
        self.clocks: list[tuple[int, int]] = []  # (received, clock)
        self.odoms: list[tuple[int, int]] = []  # (received, header stamp)
        node.create_subscription(Clock, "/clock", self._clock, qos)
        node.create_subscription(Odometry, "/odom", self._odom, qos)

    def _clock(self, msg: Any, info: Any) -> None:
        self.clocks.append((info["received_timestamp"], _ns(msg.clock)))

    def _odom(self, msg: Any, info: Any) -> None:
        self.odoms.append((info["received_timestamp"], _ns(msg.header.stamp)))

    def ros_times(self) -> np.ndarray:
        """The ROS clock (the last /clock received) at each /odom's arrival."""
        clock: SimClock[None] = SimClock(memory=len(self.clocks) + 1)
        for received, value in sorted(self.clocks):
            clock.tick(received, value)
        return np.array([clock.stamp(received) for received, _ in self.odoms], dtype=np.int64)


def recorded() -> tuple[list[int], float, int]:
    """The bag's odom stamps, its dt and its duration (ns)."""
    with BagReader(BAG) as reader:
        duration = reader.info().duration_ns
    _, streams, _ = read_streams(BAG)
    stamps = [s for s, *_ in streams.odom]
    return stamps, (stamps[1] - stamps[0]) * 1e-9, duration


def play(ros: RosHarness, rate: float, timeout: float) -> Any:
    # The player starts once every topic has a subscriber; the delay lets the others (the
    # detector beside the controller on /odom) and the far end of each match catch up: a
    # full CI run once lost the detector's first 58 odoms with 0.5 s.
    proc = ros.start("player", {"bag": str(BAG), "rate": rate, "topics": ["/odom", "/clock"],
                                "wait_for_subscribers": 30.0, "delay": 3.0})
    ros.spin_until(lambda: proc.popen.poll() is not None, timeout=timeout, what="the player")
    assert proc.popen.returncode == 0, ros.logs()
    return proc


@pytest.mark.parametrize("rate", RATES, ids=[f"rate_{r:g}" for r in RATES])
def test_odom_arrives_at_one_over_dt_of_the_ros_clock_for_the_whole_run(
        ros: RosHarness, rate: float) -> None:
    stamps, dt, duration = recorded()
    assert abs(duration * 1e-9 - (stamps[-1] - stamps[0]) * 1e-9) < dt  # a lockstep bag
    arrivals = Arrivals(ros.node)
    proc = play(ros, rate, timeout=60 + 3 * duration * 1e-9 / rate)
    ros.spin_until(lambda: len(arrivals.odoms) == len(stamps), timeout=60, what="every odom")
    assert "played" in proc.text() and "the bag has /clock: playing it" in proc.text()
    assert [s for _, s in arrivals.odoms] == stamps  # the whole run, in order

    ros_times = arrivals.ros_times()
    # Odom k arrives at ROS time t_k: the player publishes the recorded /clock k first.
    late = np.abs(ros_times - np.array(stamps))
    assert late.max() <= round(dt * 1e9), late.max()
    assert np.count_nonzero(late) <= len(stamps) // 100
    hz = (len(stamps) - 1) / ((ros_times[-1] - ros_times[0]) * 1e-9)
    assert abs(hz * dt - 1.0) < 0.01, hz
    assert np.median(np.diff(ros_times)) == round(dt * 1e9)
    # Paced, not dumped: the ROS clock never ran faster than `rate` times the wall clock
    # (a loaded machine can only make it slower).
    wall = (arrivals.odoms[-1][0] - arrivals.odoms[0][0]) * 1e-9
    span = (ros_times[-1] - ros_times[0]) * 1e-9
    print(f"rate {rate:g}: {len(stamps)} odom at {hz:.4f} Hz of the ROS clock (1/dt "
          f"{1 / dt:g}), {np.count_nonzero(late)} a step off, {span:.2f} s of ROS clock in "
          f"{wall:.2f} s wall")
    assert span <= 1.1 * rate * wall


def test_controller_on_sim_time_fed_by_the_player_computes_the_recorded_commands(
        ros: RosHarness) -> None:
    """The regression check, live: detector and controller (use_sim_time) on the replay.

    The player does not wait for the nodes: on a busy machine a node more than its queue
    (100 odoms, 2 s at rate 5) behind loses the oldest. Each command is stamped with the
    odom it answers (TwistStamped) and must be the command the bag holds for that odom (the
    switching rule and the law are functions of the pose), and the last odom's command
    arrives (keep last holds the newest). The count is printed, never asserted."""
    from geometry_msgs.msg import TwistStamped
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    commands: list[tuple[int, tuple[float, float, float]]] = []  # (odom stamp, twist)
    qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
    ros.node.create_subscription(
        TwistStamped, "/cmd_vel_live",
        lambda m: commands.append((_ns(m.header.stamp), (m.twist.linear.x, m.twist.linear.y,
                                                          m.twist.angular.z))), qos)
    scenario = str(ROOT / "config" / "scenarios" / f"{BAG.name}.yaml")
    ros.start("landmark_detector", {"scenario": scenario, "use_sim_time": True})
    # lockstep: pair odom and action landmark by stamp (in real time the latest landmark
    # is used, one step behind at a switch).
    ros.start("controller", {"scenario": scenario, "use_sim_time": True, "lockstep": True,
                             "stamped": True},
              remaps={"cmd_vel": "/cmd_vel_live"})
    ros.spin_until(lambda: ros.node.count_publishers("/cmd_vel_live") >= 1
                   and ros.node.count_subscribers("/odom") >= 2
                   and ros.node.count_subscribers("/action_landmark") >= 1,
                   what="detector and controller")
    ros.spin_for(1.0)  # the far ends of those matches (what is sent before them is lost)
    _, streams, _ = read_streams(BAG)
    # a lockstep bag: command k answers odom k
    expected = {o[0]: c[1:] for o, c in zip(streams.odom, streams.commands, strict=True)}
    assert len(expected) >= 600
    last = streams.odom[-1][0]
    play(ros, 5.0, timeout=120)
    ros.spin_until(lambda: any(s == last for s, _ in commands), timeout=60,
                   what="the last odom's command")
    answered = [s for s, _ in commands]
    assert answered == sorted(set(answered)), "each odom answered once, in order"
    assert set(answered) <= set(expected), "a command for no odom of the bag"
    got = np.array([c for _, c in commands])
    want = np.array([expected[s] for s in answered])
    diff = np.abs(got - want)
    assert diff.max() <= 1e-9, (answered[int(diff.max(axis=1).argmax())], diff.max())
    print(f"{len(commands)} of {len(expected)} odoms answered, each as recorded")
