# SPDX-License-Identifier: Apache-2.0
"""The player node over real DDS on loopback: foreign bags, round trip, faults."""

from __future__ import annotations

import signal
import threading
from pathlib import Path

import pytest
from bag_helpers import (
    NodeProcess,
    bag_node,
    msg_class,
    reliable_qos,
    ros_harness,
    wait_matched,
    wait_until,
)
from mcap.reader import make_reader
from mcap_ros2.writer import Writer as Ros2Writer
from rclpy.duration import Duration
from rclpy.serialization import serialize_message
from refusals import refusal

from lbcs_ros.bag import BagReader, BagWriter, message_definition

String = msg_class("std_msgs/msg/String")
PointStamped = msg_class("geometry_msgs/msg/PointStamped")
Odometry = msg_class("nav_msgs/msg/Odometry")
Clock = msg_class("rosgraph_msgs/msg/Clock")
T0 = 1_700_000_000_000_000_000


@pytest.fixture
def ros(ros_env):
    with ros_harness() as harness:
        yield harness


class Inbox:
    """Collects what a subscription hears (callbacks run on the harness thread)."""

    def __init__(self, node, cls, topic: str, qos=None) -> None:
        self.items: list = []
        self._lock = threading.Lock()
        self.sub = node.create_subscription(cls, topic, self._take, qos or reliable_qos())

    def _take(self, msg) -> None:
        with self._lock:
            self.items.append(msg)

    def __len__(self) -> int:
        with self._lock:
            return len(self.items)


def player(tmp_path: Path, env, bag: Path, name: str = "player", **params: str) -> NodeProcess:
    if "wait_for_subscribers" in params:  # and let this end of each match catch up
        params.setdefault("delay", "0.5")
    return bag_node("player", {"bag": str(bag), **params}, env, tmp_path / f"{name}.log")


def test_plays_a_bag_written_by_mcap_ros2_with_remap_and_clock(ros, ros_env, tmp_path):
    path = tmp_path / "foreign.mcap"
    with path.open("wb") as fh:
        writer = Ros2Writer(fh)
        s_schema = writer.register_msgdef("std_msgs/msg/String", "string data")
        p_schema = writer.register_msgdef(
            "geometry_msgs/msg/PointStamped", message_definition("geometry_msgs/msg/PointStamped")
        )
        for i in range(40):
            t = T0 + i * 5_000_000
            writer.write_message("/chatter", s_schema, {"data": f"hello {i}"}, t, t)
            point = {"header": {"stamp": {"sec": i, "nanosec": 7}, "frame_id": "map"},
                     "point": {"x": i * 0.5, "y": -1.0, "z": 2.0}}  # fmt: skip
            writer.write_message("/point", p_schema, point, t + 1, t + 1)
        writer.finish()
    talk = Inbox(ros.node, String, "/talk")
    points = Inbox(ros.node, PointStamped, "/point")
    clock = Inbox(ros.node, Clock, "/clock")
    proc = player(tmp_path, ros_env, path, remap="['/chatter:=/talk']", wait_for_subscribers="20.0")
    rc = proc.wait(60)
    log = proc.text()
    assert rc == 0 and "Traceback" not in log, log
    assert "played 80 messages" in log
    assert wait_until(lambda: len(talk) == 40 and len(points) == 40, 10)
    assert [m.data for m in talk.items] == [f"hello {i}" for i in range(40)]
    assert [(p.header.stamp.sec, p.point.x) for p in points.items] == [
        (i, i * 0.5) for i in range(40)
    ]
    assert points.items[3].header.frame_id == "map"
    stamps = [c.clock.sec * 1_000_000_000 + c.clock.nanosec for c in clock.items]
    assert stamps and stamps == sorted(stamps)
    assert T0 <= stamps[0] and stamps[-1] <= T0 + 39 * 5_000_000 + 1


def test_clock_never_runs_past_the_message_to_come_when_playing_fast(ros, ros_env, tmp_path):
    """With /clock due on every pass of the play loop, the tick that finds a message due is
    always late for it: /clock must still never pass the message to come (nor run backwards
    when the last one is played)."""
    path = tmp_path / "fast.mcap"
    with path.open("wb") as fh:
        writer = Ros2Writer(fh)
        schema = writer.register_msgdef("std_msgs/msg/String", "string data")
        for i in range(400):
            t = T0 + i * 1_000_000
            writer.write_message("/chatter", schema, {"data": str(i)}, t, t)
        writer.finish()
    talk = Inbox(ros.node, String, "/chatter")
    clock = Inbox(ros.node, Clock, "/clock")
    proc = player(tmp_path, ros_env, path, rate="20.0", clock_frequency="1e6",
                  wait_for_subscribers="20.0")
    assert proc.wait(60) == 0, proc.text()
    assert wait_until(lambda: len(talk) == 400, 10)
    last = T0 + 399 * 1_000_000
    assert wait_until(lambda: clock.items and stamp_of(clock.items[-1]) == last, 10)
    stamps = [stamp_of(c) for c in clock.items]
    assert stamps == sorted(stamps), "/clock ran backwards"
    assert T0 <= stamps[0] and stamps[-1] == last


def stamp_of(clock) -> int:
    return clock.clock.sec * 1_000_000_000 + clock.clock.nanosec


def test_round_trip_record_play_record_keeps_topics_counts_and_bytes(ros, ros_env, tmp_path):
    node = ros.node
    odom = node.create_publisher(Odometry, "/odom", reliable_qos())
    status = node.create_publisher(String, "/status", reliable_qos())
    latched = node.create_publisher(String, "/map_info", reliable_qos(depth=1, latched=True))
    latched.publish(String(data="map v3"))
    topics = "[/odom,/status,/map_info]"
    first = tmp_path / "first"
    rec1 = bag_node("recorder", {"output": str(first), "topics": topics}, ros_env,
                       tmp_path / "rec1.log")  # fmt: skip
    pubs = [odom, status, latched]
    assert wait_matched(pubs), rec1.text()
    msg = Odometry()
    for i in range(150):
        msg.pose.pose.position.x = float(i)
        odom.publish(msg)
        if i % 10 == 0:
            status.publish(String(data=f"step {i}"))
        threading.Event().wait(0.004)
    for pub in pubs:
        assert pub.wait_for_all_acked(Duration(seconds=10))
    assert rec1.stop() == 0, rec1.text()
    node.destroy_publisher(odom)
    node.destroy_publisher(status)
    node.destroy_publisher(latched)

    second = tmp_path / "second"
    rec2 = bag_node("recorder", {"output": str(second), "topics": topics}, ros_env,
                       tmp_path / "rec2.log")  # fmt: skip
    play = player(tmp_path, ros_env, first, wait_for_subscribers="30.0")
    assert play.wait(60) == 0, play.text()
    assert rec2.stop() == 0, rec2.text()

    def contents(bag: Path) -> tuple[dict, dict, list[int]]:
        with BagReader(bag) as reader:
            types = {t.name: t.msgtype for t in reader.topics.values()}
            data: dict[str, list[bytes]] = {}
            for m in reader.messages():
                data.setdefault(m.topic, []).append(m.data)
            odom_times = [m.log_time_ns for m in reader.messages(["/odom"])]
        return types, data, odom_times

    types1, data1, times1 = contents(first)
    types2, data2, times2 = contents(second)
    assert (
        types1
        == types2
        == {
            "/odom": "nav_msgs/msg/Odometry",
            "/status": "std_msgs/msg/String",
            "/map_info": "std_msgs/msg/String",
        }
    )
    assert {t: len(v) for t, v in data1.items()} == {"/odom": 150, "/status": 15, "/map_info": 1}
    assert data2 == data1
    # Original timing is kept, not dumped at once: the replay spans a comparable time.
    assert times2[-1] - times2[0] > 0.5 * (times1[-1] - times1[0]) > 0


def chunked(path: Path, chunks: int, per_chunk: int) -> None:
    with BagWriter(path) as w:
        w.add_topic("/s", "std_msgs/msg/String")
        for c in range(chunks):
            for i in range(per_chunk):
                n = c * per_chunk + i
                w.write("/s", serialize_message(String(data=f"m{n}")), T0 + n * 4_000_000)
            w.flush()


def test_truncated_bag_plays_its_readable_part_after_one_warning(ros, ros_env, tmp_path):
    full = tmp_path / "full.mcap"
    chunked(full, 4, 25)
    with full.open("rb") as fh:
        last = make_reader(fh).get_summary().chunk_indexes[-1]
    cut = tmp_path / "cut.mcap"  # the recorder died while writing its last chunk
    cut.write_bytes(full.read_bytes()[: last.chunk_start_offset + last.chunk_length // 2])
    with BagReader(cut, tolerant=True) as reader:
        readable = [m.data for m in reader.messages()]
    assert len(readable) == 75
    inbox = Inbox(ros.node, String, "/s")
    proc = player(tmp_path, ros_env, cut, wait_for_subscribers="20.0", clock="false")
    assert proc.wait(60) == 0, proc.text()
    log = proc.text()
    warnings = [line for line in log.splitlines() if "WARN" in line]
    assert len(warnings) == 1 and str(cut) in warnings[0], log
    assert "Traceback" not in log
    assert wait_until(lambda: len(inbox) == len(readable), 10)
    assert [serialize_message(m) for m in inbox.items] == readable


@pytest.mark.parametrize(
    ("params", "expected"),
    [
        ({"bag": "/nonexistent/bag"}, "/nonexistent/bag: no such file or directory"),
        ({}, "bag: parameter is required"),
        ({"bag": "NOTE"}, "NOTE: not a bag folder or an .mcap file"),
        ({"bag": "/", "rate": "0.0"}, "parameter rate: must be > 0 and <= 1e+06, got 0"),
        ({"bag": "/", "delay": "-1.0"},
         "parameter delay: must be >= 0 and <= 3600, got -1"),
        # Issue 21, items 9, 11 and 16: a traceback, a player that plays nothing for ever,
        # and values taken without a word.
        ({"bag": "/", "start_offset": ".nan"}, "parameter start_offset: must be finite"),
        ({"bag": "/", "rate": ".nan"}, "parameter rate: must be finite, got nan"),
        ({"bag": "/", "queue_depth": "-1"},
         "parameter queue_depth: must be >= 1 and <= 1e+06, got -1"),
        ({"bag": "/", "rat": "2.0"}, "parameter rat: no such parameter of player "
         "(did you mean 'rate'?)"),
    ],
    ids=["missing", "no-bag", "not-a-bag", "rate-0", "delay", "start-offset-nan", "rate-nan",
         "queue-depth", "unknown"],
)
def test_bad_bag_is_one_line_and_exit_2(ros_env, tmp_path, params, expected):
    note = tmp_path / "note.txt"
    note.write_text("not a bag")
    params = {k: v.replace("NOTE", str(note)) for k, v in params.items()}
    expected = expected.replace("NOTE", str(note))
    proc = bag_node("player", params, ros_env, tmp_path / "bad.log")
    assert proc.wait(30) == 2
    lines = proc.text().splitlines()
    assert len(lines) == 1 and refusal(lines[0], "player").startswith(expected), lines


def test_a_remap_to_a_bad_topic_name_is_one_line_and_exit_2(ros_env, tmp_path):
    """Issue 21, item 9: `remap:=['/odom:=/9bad name']` was an InvalidTopicNameException."""
    bag = tmp_path / "odom_bag"
    with BagWriter(bag) as writer:
        writer.add_topic("/odom", "nav_msgs/msg/Odometry")
        writer.write("/odom", serialize_message(Odometry()), T0)
    proc = bag_node("player", {"bag": str(bag), "remap": "['/odom:=/9bad name']"},
                    ros_env, tmp_path / "remap.log")
    assert proc.wait(30) == 2
    lines = proc.text().splitlines()
    assert len(lines) == 1 and refusal(lines[0], "player").startswith(
        "remap /odom:=/9bad name: not a valid topic name"), lines


def test_sigint_stops_a_looping_player_cleanly(ros, ros_env, tmp_path):
    bag = tmp_path / "slow"
    with BagWriter(bag) as w:
        w.add_topic("/s", "std_msgs/msg/String")
        for i in range(3):
            w.write("/s", serialize_message(String(data=str(i))), T0 + i * 10_000_000_000)
    heard = Inbox(ros.node, String, "/s")
    proc = player(tmp_path, ros_env, bag, loop="true", wait_for_subscribers="30.0")
    # Playing: the first message is out and the next is 10 s away. (A fixed 1.5 s was not
    # enough on a loaded machine: the SIGINT came during the imports, before any handler.)
    assert wait_until(lambda: len(heard) or proc.popen.poll() is not None, 60), proc.text()
    assert proc.popen.poll() is None and [m.data for m in heard.items] == ["0"], proc.text()
    assert proc.stop(signal.SIGINT, timeout=30) == 0
    log = proc.text()
    assert "Traceback" not in log and "played 1 messages" in log, log


def test_start_offset_rate_and_topic_filter(ros, ros_env, tmp_path):
    bag = tmp_path / "two"
    with BagWriter(bag) as w:
        w.add_topic("/keep", "std_msgs/msg/String")
        w.add_topic("/drop", "std_msgs/msg/String")
        for i in range(20):  # 50 ms apart: 0.95 s of bag
            t = T0 + i * 50_000_000
            w.write("/keep", serialize_message(String(data=f"k{i}")), t)
            w.write("/drop", serialize_message(String(data=f"d{i}")), t + 1)
    keep = Inbox(ros.node, String, "/keep")
    drop = Inbox(ros.node, String, "/drop")
    proc = player(
        tmp_path, ros_env, bag, topics="['/keep']", start_offset="0.5", rate="4.0",
        wait_for_subscribers="20.0", clock="false",
    )  # fmt: skip
    assert proc.wait(60) == 0, proc.text()
    assert "played 10 messages" in proc.text()
    assert wait_until(lambda: len(keep) == 10, 10)
    assert [m.data for m in keep.items] == [f"k{i}" for i in range(10, 20)]
    assert len(drop) == 0
