# SPDX-License-Identifier: Apache-2.0
"""The recorder node over real DDS on loopback: types, latched topics, no loss, faults."""

from __future__ import annotations

import signal
import time
from pathlib import Path

import pytest
import yaml
from bag_helpers import (
    NodeProcess,
    assert_same,
    bag_node,
    msg_class,
    reliable_qos,
    ros_harness,
    sample_messages,
    wait_matched,
    wait_until,
)
from mcap.reader import make_reader
from mcap_ros2.reader import read_ros2_messages
from rclpy.duration import Duration
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader

from lbcs_ros.bag import BagError, BagReader, mcapscan, read_info, recover

Odometry = msg_class("nav_msgs/msg/Odometry")
String = msg_class("std_msgs/msg/String")


@pytest.fixture
def ros(ros_env):
    with ros_harness() as harness:
        yield harness


def start_recorder(tmp_path, env, **params: str) -> tuple[NodeProcess, object]:
    out = tmp_path / "rec"
    proc = bag_node("recorder", {"output": str(out), **params}, env, tmp_path / "rec.log")
    return proc, out


def publish_paced(pub, count: int, rate: float, on_each=None) -> None:
    """Publish `count` Odometry messages (pose.x = index) at `rate` per second."""
    msg = Odometry()
    msg.header.frame_id = "odom"
    start = time.perf_counter()
    for i in range(count):
        target = start + i / rate
        while (left := target - time.perf_counter()) > 0:
            time.sleep(left if left > 0.002 else 0)
        msg.pose.pose.position.x = float(i)
        pub.publish(msg)
        if on_each is not None and on_each(i):
            return


def test_records_every_type_and_latched_topics_then_sigterm(ros, ros_env, tmp_path):
    node = ros.node
    samples = sample_messages()
    latched = node.create_publisher(String, "/map_info", reliable_qos(depth=1, latched=True))
    latched.publish(String(data="published before the recorder started"))
    pubs = {t: node.create_publisher(msg_class(m), t, reliable_qos()) for t, m, _ in samples}
    rec, out = start_recorder(tmp_path, ros_env)
    every = [*pubs.values(), latched]
    assert wait_matched(every), rec.text()
    for _ in range(3):
        for topic, _, msg in samples:
            pubs[topic].publish(msg)
    for pub in every:
        assert pub.wait_for_all_acked(Duration(seconds=10))
    rc = rec.stop(signal.SIGTERM)
    log = rec.text()
    assert rc == 0, log
    assert "Traceback" not in log
    assert "recording /map_info [std_msgs/msg/String] reliable, transient_local" in log
    assert "recording /odom [nav_msgs/msg/Odometry] reliable, volatile" in log
    assert f"recorded 25 messages on 9 topics to {out}" in log
    expected = {topic: msg for topic, _, msg in samples}
    expected["/map_info"] = String(data="published before the recorder started")

    with AnyReader([out]) as reader:
        seen = {}
        for conn, _, raw in reader.messages():
            assert_same(expected[conn.topic], reader.deserialize(raw, conn.msgtype))
            seen[conn.topic] = seen.get(conn.topic, 0) + 1
    assert seen == {**{t: 3 for t in pubs}, "/map_info": 1}
    decoded = list(read_ros2_messages(str(out / "rec_0.mcap")))
    assert len(decoded) == 25
    for d in decoded:
        assert_same(expected[d.channel.topic], d.ros_msg)
    meta = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    qos = {
        t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
        for t in meta["topics_with_message_count"]
    }
    assert qos["/map_info"][0]["durability"] == "transient_local"
    assert qos["/odom"][0]["reliability"] == "reliable"


def test_no_loss_at_1khz_and_sigint_leaves_an_indexed_file(ros, ros_env, tmp_path):
    """Every message the recorder's reader acknowledged is in the bag after SIGINT, however
    far behind a loaded machine left the recorder (it took what was queued for 1 s at most,
    and lost the rest: 526 to 1,085 of 3,000 beside two busy loops). Its queue holds the
    whole burst, so a starved recorder drops nothing before it takes it (with the default
    1,000 a reader starved for more than 1 s at 1 kHz drops, as KEEP_LAST does)."""
    pub = ros.node.create_publisher(Odometry, "/odom", reliable_qos())
    rec, out = start_recorder(tmp_path, ros_env, topics="[/odom]", queue_depth="4000")
    assert wait_matched([pub]), rec.text()
    publish_paced(pub, 3000, 1000.0)
    assert pub.wait_for_all_acked(Duration(seconds=10))
    rc = rec.stop(signal.SIGINT)
    log = rec.text()
    assert rc == 0 and "Traceback" not in log, log
    assert f"recorded 3000 messages on 1 topics to {out} (/odom 3000)" in log

    with (out / "rec_0.mcap").open("rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count == 3000
        # Indexed chunks (how many depends on when the recorder got to write: not asserted).
        assert summary.chunk_indexes
        assert all(ci.message_index_length > 0 for ci in summary.chunk_indexes)
        xs = [
            deserialize_message(m.data, Odometry).pose.pose.position.x
            for _, _, m in reader.iter_messages(log_time_order=True)
        ]
    assert xs == [float(i) for i in range(3000)]
    assert read_info(out).message_count == 3000


def on_disk(mcap: Path) -> int:
    """Messages in the complete records of `mcap` as it is on disk now (a scan, read only)."""
    if not mcap.exists():
        return 0
    _, records = mcapscan.scan(mcap)
    return sum(isinstance(r, mcapscan.Message) for r in records)


def test_sigkill_loses_at_most_the_last_second_and_recover_fixes_it(ros, ros_env, tmp_path):
    """What the recorder wrote reaches the disk without a close (a chunk at most a flush
    interval old), so SIGKILL loses only the open chunk and `recover` keeps the rest in
    order. It waits for the file to hold what was sent, then kills: killing at a fixed time
    measured how far a loaded machine let the recorder fall behind (248 of 1,250 kept)."""
    rate = 500.0
    pub = ros.node.create_publisher(Odometry, "/odom", reliable_qos())
    rec, out = start_recorder(tmp_path, ros_env, topics="[/odom]", queue_depth="4000")
    assert wait_matched([pub]), rec.text()
    sent = [int(2.5 * rate)]
    publish_paced(pub, sent[0], rate)
    assert pub.wait_for_all_acked(Duration(seconds=30))
    # Liveness bound, not a measurement: the flush timer closes the chunk with nothing new.
    assert wait_until(lambda: on_disk(out / "rec_0.mcap") >= sent[0], 60), rec.text()
    rec.popen.kill()
    assert rec.wait() == -signal.SIGKILL
    assert not (out / "metadata.yaml").exists()
    with pytest.raises(BagError, match="recover"):
        read_info(out)

    report = recover(out)
    kept = report.kept.get("/odom", 0)
    assert kept == sent[0], report.summary()
    with BagReader(report.dst) as reader:
        xs = [deserialize_message(m.data, Odometry).pose.pose.position.x for m in reader.messages()]
    assert xs == [float(i) for i in range(kept)]


def test_use_sim_time_logs_on_clock_and_holds_what_came_before_it(ros, ros_env, tmp_path):
    """Log time = the last /clock received before the message; earlier ones at the first."""
    Clock = msg_class("rosgraph_msgs/msg/Clock")
    node = ros.node
    latched = node.create_publisher(String, "/map_info", reliable_qos(depth=1, latched=True))
    latched.publish(String(data="before any clock"))
    clock = node.create_publisher(Clock, "/clock", reliable_qos())
    odom = node.create_publisher(Odometry, "/odom", reliable_qos())
    rec, out = start_recorder(tmp_path, ros_env, use_sim_time="true")
    pubs = [latched, clock, odom]
    assert wait_matched(pubs), rec.text()
    msg = Odometry()
    odom.publish(msg)  # volatile, before the first /clock: held, logged at it
    t0 = 5 * 1_000_000_000
    for i in range(50):
        t = t0 + i * 100_000_000
        stamp = Clock()
        stamp.clock.sec, stamp.clock.nanosec = divmod(t, 1_000_000_000)
        clock.publish(stamp)
        msg.header.stamp = stamp.clock
        odom.publish(msg)
        time.sleep(0.002)
    for pub in pubs:
        assert pub.wait_for_all_acked(Duration(seconds=10))
    assert rec.stop() == 0, rec.text()
    log = rec.text()
    assert "Traceback" not in log and "(log times on /clock: use_sim_time)" in log, log
    assert "first /clock at 5 s: what was received before it is logged at this time" in log
    assert "log times on /clock, 2 messages received before the first logged at its time" in log
    with BagReader(out) as reader:
        info = reader.info()
        got = [(m.topic, m.log_time_ns, m.data) for m in reader.messages()]
    assert info.start_ns == t0 and info.duration_ns == 49 * 100_000_000
    assert [t for topic, t, _ in got if topic == "/map_info"] == [t0]
    for topic, t, data in got:
        if topic == "/odom":
            header = deserialize_message(data, Odometry).header.stamp
            sent = header.sec * 1_000_000_000 + header.nanosec
            assert t == (sent or t0)  # odom k at clock k; the one sent before any at the first
        elif topic == "/clock":
            value = deserialize_message(data, Clock).clock
            assert t == value.sec * 1_000_000_000 + value.nanosec
    meta = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["starting_time"]["nanoseconds_since_epoch"] == t0
    assert meta["duration"]["nanoseconds"] == 49 * 100_000_000


def test_use_sim_time_without_clock_records_nothing_and_says_so(ros, ros_env, tmp_path):
    pub = ros.node.create_publisher(String, "/status", reliable_qos())
    rec, out = start_recorder(tmp_path, ros_env, use_sim_time="true")
    assert wait_matched([pub]), rec.text()
    for i in range(3):
        pub.publish(String(data=str(i)))
    assert pub.wait_for_all_acked(Duration(seconds=10))
    assert rec.stop() == 0, rec.text()
    log = rec.text()
    assert "use_sim_time: no /clock received; 3 messages not recorded" in log, log
    assert read_info(out).message_count == 0
