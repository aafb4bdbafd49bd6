# SPDX-License-Identifier: Apache-2.0
"""SimClock: log times on the ROS clock of a use_sim_time recorder, without DDS."""

from __future__ import annotations

from lbcs_ros.bag.simtime import SimClock

S = 1_000_000_000


def test_messages_get_the_last_clock_received_before_them_whatever_the_take_order() -> None:
    clock: SimClock[str] = SimClock()
    assert clock.tick(100, 0) == []
    assert clock.tick(200, 1 * S) == []
    assert clock.stamp(150) == 0  # taken after the clock at 200 was: still the one before it
    assert clock.stamp(200) == 1 * S
    assert clock.stamp(250) == 1 * S
    assert clock.now_ns == 1 * S


def test_before_the_first_clock_messages_are_held_then_logged_at_its_time() -> None:
    clock: SimClock[str] = SimClock()
    assert not clock.started and clock.stamp(10) is None
    clock.hold("latched map")
    clock.hold("odom 0")
    assert clock.tick(50, 7 * S) == ["latched map", "odom 0"]
    assert clock.started and clock.early == 2
    assert clock.stamp(40) == 7 * S  # received before the first clock, taken after it
    assert clock.early == 3
    assert clock.tick(60, 8 * S) == []  # released once only


def test_nothing_held_is_written_when_no_clock_comes() -> None:
    clock: SimClock[int] = SimClock()
    for i in range(3):
        clock.hold(i)
    assert clock.drop_held() == 3 and clock.drop_held() == 0 and clock.early == 0


def test_a_clock_running_backwards_is_followed_and_old_history_is_trimmed() -> None:
    clock: SimClock[str] = SimClock(memory=4)
    for i in range(20):
        clock.tick(1000 + i, (20 - i) * S)  # a looping player restarts its clock
    assert clock.stamp(1019) == 1 * S and clock.stamp(1018) == 2 * S
    assert clock.stamp(1001) is not None  # older than the memory: the oldest value kept
    clock.tick(900, 99 * S)  # a receive stamp out of order counts as the latest
    assert clock.stamp(1018) == 2 * S and clock.stamp(1019) == clock.stamp(5000) == 99 * S
