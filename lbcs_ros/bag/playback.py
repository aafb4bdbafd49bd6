# SPDX-License-Identifier: Apache-2.0
"""What the ``player`` node decides without ROS: topic renames, pacing and the bag's clock.

`play_once` paces a bag's messages by their log times scaled by the rate, and says when to
publish ``/clock`` and with which time; the node hands it its publishers as callables.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable

from .errors import BagError
from .reader import BagMessage


def parse_remaps(items: list[str]) -> dict[str, str]:
    """``["/a:=/b", ...]`` to ``{"/a": "/b"}``; raises BagError naming a bad entry."""
    out: dict[str, str] = {}
    for item in items:
        if not item:
            continue
        src, sep, dst = item.partition(":=")
        if not sep or not src.strip() or not dst.strip():
            raise BagError("remap", f"expected from:=to, got {item!r}")
        out[src.strip()] = dst.strip()
    return out


def sleep_unless(seconds: float, stop: object) -> bool:
    """Sleep `seconds` in slices, waking for `stop` (anything true once stopped); True if
    the whole time passed."""
    end = time.monotonic() + seconds
    while not stop and (left := end - time.monotonic()) > 0:
        time.sleep(min(left, 0.05))
    return not stop


def play_once(messages: Iterable[BagMessage], begin: int, rate: float, stop: object,
              publish: Callable[[str, bytes], None],
              clock: Callable[[int], None] | None = None, clock_period: float = 0.01) -> int:
    """Publish the messages logged from `begin` (ns) on, each when its log time comes on
    the monotonic clock, scaled by `rate`; returns how many. With `clock`, it is called
    every `clock_period` s with the bag time, and at the end with the last message's."""
    t0 = time.monotonic()
    next_clock = t0
    scale = 1e-9 / rate
    last_ns = begin
    count = 0
    for msg in messages:
        if msg.log_time_ns < begin:
            continue
        due = t0 + (msg.log_time_ns - begin) * scale
        while True:
            if stop:
                return count
            now = time.monotonic()
            if clock is not None and now >= next_clock:
                # Never past the message still to come (a late wake-up would put it
                # ahead), so /clock never runs backwards when the message is played.
                clock_ns = begin + int((now - t0) * rate * 1e9)
                clock(min(clock_ns, msg.log_time_ns))
                next_clock = now + clock_period
            if now >= due:
                break
            wake = min(due, next_clock) if clock is not None else due
            time.sleep(max(0.0, min(wake - now, 0.05)))
        publish(msg.topic, msg.data if isinstance(msg.data, bytes) else bytes(msg.data))
        count += 1
        last_ns = msg.log_time_ns
    if clock is not None:
        clock(max(last_ns, begin))
    return count
