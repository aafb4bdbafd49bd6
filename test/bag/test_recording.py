# SPDX-License-Identifier: Apache-2.0
"""The recorder's ROS-free part: which topics it takes, and each message's log time."""

from __future__ import annotations

from pathlib import Path

import pytest

from lbcs_ros.bag import BagReader, BagWriter
from lbcs_ros.bag.recording import (
    CLOCK_TOPIC,
    CLOCK_TYPE,
    DEFAULT_EXCLUDE,
    Recording,
    TopicChoice,
    info_fields,
)

pytestmark = pytest.mark.ros_free

S = 1_000_000_000


def info(received: int, source: int = 0, sequence: int = 0) -> dict[str, int]:
    return {"received_timestamp": received, "source_timestamp": source,
            "publication_sequence_number": sequence}


def writer(tmp_path: Path, *topics: str) -> BagWriter:
    out = BagWriter(tmp_path / "bag", compression="none")
    out.open()
    for topic in topics:
        out.add_topic(topic, CLOCK_TYPE if topic == CLOCK_TOPIC else "std_msgs/msg/String",
                      msgdef="string data", type_description_hash="")
    return out


def logged(tmp_path: Path) -> list[tuple[str, bytes, int, int]]:
    reader = BagReader(tmp_path / "bag").open()
    return [(m.topic, m.data, m.log_time_ns, m.publish_time_ns)
            for m in reader.messages(list(reader.topics))]


def test_every_topic_but_the_excluded_and_hidden_ones_by_default() -> None:
    choice = TopicChoice.of([], DEFAULT_EXCLUDE)
    assert choice.subscribes("/odom", hidden=False)
    assert not choice.subscribes("/rosout", hidden=False)
    assert not choice.subscribes("/_private", hidden=True)
    assert TopicChoice.of([], DEFAULT_EXCLUDE, include_hidden=True).subscribes(
        "/_private", hidden=True)
    assert choice.never_seen(["/odom"]) == []


def test_named_topics_are_absolute_and_taken_even_when_hidden() -> None:
    choice = TopicChoice.of(["odom", "/_debug", ""], ["", "scan"])
    assert choice.wanted == {"/odom", "/_debug"} and choice.exclude == {"/scan"}
    assert choice.subscribes("/_debug", hidden=True)
    assert not choice.subscribes("/cmd_vel", hidden=False)
    assert choice.records("/odom") and not choice.records(CLOCK_TOPIC)
    assert TopicChoice.of(["/scan"], ["/scan"]).records("/scan") is False  # exclude wins
    assert choice.never_seen(["/odom"]) == ["/_debug"]


def test_an_rmw_without_stamps_gets_now_and_zeros() -> None:
    received, source, sequence = info_fields(None)
    assert received > 0 and (source, sequence) == (0, 0)
    assert info_fields(info(5, 0, 3))[1:] == (0, 3)
    assert info_fields(info(5, 4, 3)) == (5, 4, 3)


def test_wall_time_logs_the_receive_stamp_and_the_source_stamp_or_it(tmp_path: Path) -> None:
    recording = Recording(writer(tmp_path, "/a"))
    recording.message("/a", b"one", info(10, 7, 1))
    recording.message("/a", b"two", info(20))
    assert recording.drop_held() == 0
    recording.writer.close()
    assert logged(tmp_path) == [("/a", b"one", 10, 7), ("/a", b"two", 20, 20)]
    assert recording.summary(TopicChoice.of(["/a", "/b"], [])) == (
        f"recorded 2 messages on 1 topics to {tmp_path / 'bag'} (/a 2); never seen: /b")


def test_sim_time_holds_what_comes_before_the_first_clock_and_logs_it_at_its_time(
        tmp_path: Path) -> None:
    recording = Recording(writer(tmp_path, "/a", CLOCK_TOPIC), sim_time=True)
    recording.message("/a", b"latched", info(10, 3))
    recording.message("/a", b"early", info(15))
    assert logged_count(recording) == 0
    assert recording.clock(b"c1", 5 * S, info(20, 19), record=True) is True
    recording.message("/a", b"late", info(30, 29))
    assert recording.clock(b"c2", 6 * S, info(40), record=False) is False
    recording.message("/a", b"taken late", info(35))  # received before c2: c1's time
    recording.message("/a", b"after", info(45))
    recording.writer.close()
    assert logged(tmp_path) == [
        ("/a", b"latched", 5 * S, 3), ("/a", b"early", 5 * S, 5 * S),
        (CLOCK_TOPIC, b"c1", 5 * S, 19), ("/a", b"late", 5 * S, 29),
        ("/a", b"taken late", 5 * S, 5 * S), ("/a", b"after", 6 * S, 6 * S)]
    assert recording.summary(TopicChoice.of([], [])).endswith(
        f"; log times on {CLOCK_TOPIC}, 2 messages received before the first logged at its time")


def test_sim_time_without_a_clock_drops_what_it_held(tmp_path: Path) -> None:
    recording = Recording(writer(tmp_path, "/a"), sim_time=True)
    recording.message("/a", b"x", info(10))
    recording.message("/a", b"y", info(11))
    assert recording.drop_held() == 2
    recording.writer.close()
    assert logged(tmp_path) == []
    assert recording.summary(TopicChoice.of([], [])) == (
        f"recorded 0 messages on 1 topics to {tmp_path / 'bag'} (/a 0)")


def test_drain_spins_until_quiet(tmp_path: Path) -> None:
    recording = Recording(writer(tmp_path, "/a"))
    calls: list[float] = []

    def spin_once(timeout: float) -> None:
        calls.append(timeout)
        if len(calls) <= 3:
            recording.message("/a", b"queued", info(len(calls)))

    recording.drain(spin_once, limit=30.0)
    assert recording.writer.message_count == 3 and len(calls) > 3


def logged_count(recording: Recording) -> int:
    return recording.writer.message_count
