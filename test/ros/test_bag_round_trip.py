# SPDX-License-Identifier: Apache-2.0
"""A lockstep run recorded, played and recorded again; an odom sent again is one step."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

from conftest import SCENARIOS, RosHarness

from lbcs_ros.bag import BagReader


def contents(bag: Path) -> tuple[dict[str, str], dict[str, list[bytes]], list[int]]:
    with BagReader(bag) as reader:
        types = {t.name: t.msgtype for t in reader.topics.values()}
        data: dict[str, list[bytes]] = {}
        for m in reader.messages():
            data.setdefault(m.topic, []).append(m.data)
        times = [m.log_time_ns for m in reader.messages(["/odom"])]
    return types, data, times


def test_lockstep_run_record_play_record_round_trip(ros: RosHarness, tmp_path: Path) -> None:
    """Record a lockstep run (lbcs demo), play it back, record the playback."""
    first = tmp_path / "first"
    demo = subprocess.run([sys.executable, "-m", "lbcs_ros.cli.main", "demo",
                           str(SCENARIOS / "example_9_2.yaml"), "--record", str(first),
                           "--logs", str(tmp_path / "logs")],
                          env=ros.env, capture_output=True, text=True, timeout=120)
    assert demo.returncode == 0, demo.stdout + demo.stderr
    assert f"bag              {first}" in demo.stdout and "reached the target" in demo.stdout
    second = tmp_path / "second"
    rec = ros.start("recorder", {"output": str(second), "use_sim_time": True})
    ros.spin_until(lambda: "recording to" in rec.text(), what="the recorder")
    play = ros.start("player", {"bag": str(first), "wait_for_subscribers": 30.0, "rate": 10.0})
    ros.spin_until(lambda: play.popen.poll() is not None, timeout=120, what="the player")
    assert play.popen.returncode == 0, play.text()
    ros.spin_for(1.0)
    rec.popen.send_signal(signal.SIGINT)
    assert rec.popen.wait(timeout=30) == 0, rec.text()
    types1, data1, times1 = contents(first)
    types2, data2, times2 = contents(second)
    assert types2 == types1
    assert {t: len(v) for t, v in data2.items()} == {t: len(v) for t, v in data1.items()}
    assert data2 == data1  # the same payload bytes, in the same order per topic
    # The demo records in simulated time; recorded again on the player's /clock, each odom
    # keeps its log time (to a step, should one arrive behind the next /clock).
    dt = 100_000_000
    assert times1[0] == 0 and times1[-1] == 606 * dt  # Example 9.2 ends at t = 60.6 s
    assert max(abs(a - b) for a, b in zip(times1, times2, strict=True)) <= dt


def test_an_odom_sent_again_is_one_step(tmp_path: Path) -> None:
    """The simulator's lockstep_resend repeats odom k; the export counts step k once."""
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message

    from lbcs_ros.bag import BagWriter
    from lbcs_ros.bag.export import read_streams

    bag = tmp_path / "resent"
    with BagWriter(bag) as writer:
        writer.add_topic("/odom", "nav_msgs/msg/Odometry")
        for k in (0, 0, 1, 2, 2):
            msg = Odometry()
            msg.header.stamp.nanosec = k * 100_000_000
            msg.pose.pose.position.x = float(k)
            writer.write("/odom", serialize_message(msg), k * 100_000_000)
    _, streams, _ = read_streams(bag)
    assert [(s, x) for s, x, _, _ in streams.odom] == [(0, 0.0), (10**8, 1.0), (2 * 10**8, 2.0)]
