# SPDX-License-Identifier: Apache-2.0
"""What the ``recorder`` node decides without ROS: which topics, each message's log time.

`TopicChoice` is the recorder's ``topics`` / ``exclude`` / ``include_hidden`` as a rule on
topic names; `Recording` feeds a `BagWriter` with received messages, logged at their
receive stamp or, with ``use_sim_time``, on the ROS clock (`lbcs_ros.bag.simtime`, which
holds what comes before the first ``/clock``), and says what was recorded when it closes.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from .simtime import SimClock
from .writer import BagWriter

DEFAULT_EXCLUDE = ("/rosout", "/parameter_events")
CLOCK_TOPIC = "/clock"
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"

# (topic, data, source stamp, sequence) of a message waiting for the first /clock
Held = tuple[str, bytes, int, int]


def absolute(topic: str) -> str:
    """`topic` with its leading slash (the graph lists topics that way)."""
    return topic if topic.startswith("/") else "/" + topic


def info_fields(info: Any) -> tuple[int, int, int]:
    """(received, source, sequence) of a raw message's info; now for a receive stamp the
    rmw lacks (the middleware's receive stamp is what rosbag2, Jazzy, logs)."""
    if not isinstance(info, dict):
        return time.time_ns(), 0, 0
    received = info.get("received_timestamp") or time.time_ns()
    return received, info.get("source_timestamp") or 0, info.get("publication_sequence_number") or 0


@dataclass(frozen=True)
class TopicChoice:
    """The topics a recorder takes: `wanted` (empty = every one), never `exclude`."""

    wanted: frozenset[str]
    exclude: frozenset[str]
    include_hidden: bool = False

    @classmethod
    def of(cls, topics: Iterable[str], exclude: Iterable[str],
           include_hidden: bool = False) -> TopicChoice:
        """From parameter values: names made absolute, empty ones (``['']``) dropped."""
        return cls(frozenset(absolute(t) for t in topics if t),
                   frozenset(absolute(t) for t in exclude if t), include_hidden)

    def records(self, name: str) -> bool:
        """Whether messages on `name` go into the bag (``/clock`` is followed either way)."""
        return name not in self.exclude and (not self.wanted or name in self.wanted)

    def subscribes(self, name: str, hidden: bool) -> bool:
        """Whether to subscribe to `name` when it appears; a hidden topic (a name part
        starting with ``_``) only when asked for by name or with `include_hidden`."""
        return self.records(name) and (bool(self.wanted) or self.include_hidden or not hidden)

    def never_seen(self, recorded: Iterable[str]) -> list[str]:
        """The wanted topics that were never recorded, sorted."""
        return sorted(self.wanted - set(recorded))


class Recording:
    """A `BagWriter` fed with received messages, logged at the receive stamp, or on the ROS
    clock when `sim_time` (then `clock` takes each ``/clock``)."""

    def __init__(self, writer: BagWriter, sim_time: bool = False) -> None:
        self.writer = writer
        self.sim_clock: SimClock[Held] | None = SimClock() if sim_time else None

    def message(self, topic: str, data: bytes, info: Any) -> None:
        """Write one message (or hold it: on sim time, before the first ``/clock``)."""
        received, source, sequence = info_fields(info)
        if self.sim_clock is None:
            self.writer.write(topic, data, received, source or received, sequence)
            return
        log_time = self.sim_clock.stamp(received)
        if log_time is None:
            self.sim_clock.hold((topic, data, source, sequence))
            return
        self.writer.write(topic, data, log_time, source or log_time, sequence)

    def clock(self, data: bytes, value: int, info: Any, record: bool) -> bool:
        """Take one ``/clock`` (`value` its time in ns), write what it releases, and `data`
        too when `record`; True for the first one."""
        assert self.sim_clock is not None
        received, source, sequence = info_fields(info)
        first = not self.sim_clock.started
        for topic, payload, held_source, held_sequence in self.sim_clock.tick(received, value):
            self.writer.write(topic, payload, value, held_source or value, held_sequence)
        if record:
            self.writer.write(CLOCK_TOPIC, data, value, source or value, sequence)
        return first

    def drain(self, spin_once: Callable[[float], None], limit: float = 1.0) -> None:
        """Take what the middleware already queued, until 0.1 s pass without a message."""
        deadline = time.monotonic() + limit
        quiet_since = time.monotonic()
        count = self.writer.message_count
        while time.monotonic() < deadline and time.monotonic() - quiet_since < 0.1:
            spin_once(0.02)
            if self.writer.message_count != count:
                count = self.writer.message_count
                quiet_since = time.monotonic()

    def drop_held(self) -> int:
        """Forget what still waits for a ``/clock`` that never came; how many."""
        return self.sim_clock.drop_held() if self.sim_clock is not None else 0

    @property
    def where(self) -> str:
        return str(self.writer.folder or self.writer.mcap_path)

    def summary(self, choice: TopicChoice) -> str:
        """The closing line: messages per topic, the sim-time note, wanted topics not seen."""
        writer = self.writer
        counts = ", ".join(f"{t} {m.message_count}" for t, m in sorted(writer.topics.items()))
        missing = choice.never_seen(writer.topics)
        line = (f"recorded {writer.message_count} messages on {len(writer.topics)} topics"
                f" to {self.where}")
        line += f" ({counts})" if counts else ""
        if self.sim_clock is not None and self.sim_clock.started:
            line += (f"; log times on {CLOCK_TOPIC}, {self.sim_clock.early} messages received "
                     "before the first logged at its time")
        return line + (f"; never seen: {', '.join(missing)}" if missing else "")
