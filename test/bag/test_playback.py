# SPDX-License-Identifier: Apache-2.0
"""The player's ROS-free part: topic renames, and the order of messages and ``/clock``."""

from __future__ import annotations

import pytest

from lbcs_ros.bag import BagError, BagMessage
from lbcs_ros.bag.playback import parse_remaps, play_once, sleep_unless

pytestmark = pytest.mark.ros_free

S = 1_000_000_000


class Stop:
    """True once `after` checks have been made (a signal arriving mid-play)."""

    def __init__(self, after: int) -> None:
        self.after = after

    def __bool__(self) -> bool:
        self.after -= 1
        return self.after < 0


def msg(topic: str, log_ns: int) -> BagMessage:
    return BagMessage(topic, "std_msgs/msg/String", bytearray(topic.encode()), log_ns, log_ns)


def test_remaps_are_from_to_pairs_and_a_bad_one_is_named() -> None:
    assert parse_remaps(["/a:=/b", "", " c := d "]) == {"/a": "/b", "c": "d"}
    for bad in ("/a", ":=/b", "/a:= "):
        with pytest.raises(BagError, match="remap: expected from:=to"):
            parse_remaps([bad])


def test_messages_from_begin_in_order_with_a_clock_that_never_passes_them() -> None:
    bag = [msg("/a", 1 * S), msg("/b", 2 * S), msg("/a", 2 * S + 5), msg("/b", 3 * S)]
    events: list[tuple[str, int]] = []

    def publish(topic: str, data: bytes) -> None:
        assert isinstance(data, bytes) and data == topic.encode()
        events.append((topic, -1))

    def clock(ns: int) -> None:
        events.append(("/clock", ns))

    count = play_once(iter(bag), 2 * S, 1e6, Stop(10**9), publish, clock, clock_period=0.0)
    assert count == 3
    assert [e for e in events if e[0] != "/clock"] == [("/b", -1), ("/a", -1), ("/b", -1)]
    clocks = [ns for topic, ns in events if topic == "/clock"]
    assert clocks == sorted(clocks) and clocks[0] >= 2 * S and clocks[-1] == 3 * S
    upcoming = iter([m.log_time_ns for m in bag[2:]])
    next_ns = 2 * S
    for topic, ns in events:  # /clock never ahead of the message still to come
        if topic == "/clock":
            assert ns <= next_ns
        else:
            next_ns = next(upcoming, 3 * S)


def test_without_a_clock_nothing_but_the_messages() -> None:
    sent: list[str] = []
    assert play_once([msg("/a", 0), msg("/a", 1)], 0, 1e6, False,
                     lambda topic, data: sent.append(topic)) == 2
    assert sent == ["/a", "/a"]


def test_a_stop_ends_the_play_at_once_without_a_last_clock() -> None:
    clocks: list[int] = []
    assert play_once([msg("/a", 0), msg("/a", 1)], 0, 1e6, Stop(0),
                     lambda topic, data: None, clocks.append) == 0
    assert clocks == []
    assert sleep_unless(3600.0, Stop(0)) is False
    assert sleep_unless(0.0, False) is True
