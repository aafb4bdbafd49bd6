# SPDX-License-Identifier: Apache-2.0
"""The ROS clock of a recorder with ``use_sim_time``, as each message's log time.

As with ``ros2 bag record --use-sim-time``, a message's log time is the ROS clock, the last
``/clock``, when the message was received. "When" is the middleware's receive stamp: the
executor takes ready subscriptions in its own order, so a message can be taken before a
``/clock`` that arrived ahead of it, or after one that arrived behind it. Each message is
therefore stamped with the value of the latest ``/clock`` received before it (the recorder
takes every queued ``/clock`` first).

Messages received before the first ``/clock`` have no ROS time yet. rosbag2 (since Iron)
does not subscribe until the first ``/clock`` and so loses them; here they are held and
written with the first ``/clock``'s time, so latched topics and step 0 of a simulation are
kept. If no ``/clock`` ever comes, they are dropped (`drop_held`), and the recorder says so.
"""

from __future__ import annotations

from bisect import bisect_right
from typing import Generic, TypeVar

T = TypeVar("T")


class SimClock(Generic[T]):
    """Maps receive stamps (wall ns) to the ROS clock (ns) from the ``/clock`` messages taken.

    `memory` bounds the ``/clock`` history kept to look back in: a message received before
    the oldest one kept (a recorder that many ``/clock`` messages behind) gets its value.
    """

    def __init__(self, memory: int = 4096) -> None:
        self.memory = memory
        self._received: list[int] = []
        self._values: list[int] = []
        self._held: list[T] = []
        self.first_received_ns: int | None = None
        self.first_ns: int | None = None
        self.early = 0  # messages received before the first /clock, logged at its time

    @property
    def started(self) -> bool:
        """A ``/clock`` has been taken."""
        return self.first_ns is not None

    @property
    def now_ns(self) -> int | None:
        """The latest ``/clock`` value taken, None before the first."""
        return self._values[-1] if self._values else None

    def tick(self, received_ns: int, clock_ns: int) -> list[T]:
        """Take one ``/clock`` message; returns what was held for the first one."""
        if self._received and received_ns < self._received[-1]:
            received_ns = self._received[-1]  # one reader's stamps never run backwards
        self._received.append(received_ns)
        self._values.append(clock_ns)
        if len(self._received) > 2 * self.memory:
            del self._received[: self.memory]
            del self._values[: self.memory]
        if self.first_ns is not None:
            return []
        self.first_received_ns, self.first_ns = received_ns, clock_ns
        held, self._held = self._held, []
        return held

    def stamp(self, received_ns: int) -> int | None:
        """The ROS clock at `received_ns`; None before the first ``/clock`` (then `hold`)."""
        if self.first_ns is None or self.first_received_ns is None:
            return None
        if received_ns < self.first_received_ns:
            self.early += 1
            return self.first_ns
        i = bisect_right(self._received, received_ns) - 1
        return self._values[max(i, 0)]

    def hold(self, item: T) -> None:
        """Keep `item` (received before any ``/clock``) until the first ``/clock``."""
        self._held.append(item)
        self.early += 1

    def drop_held(self) -> int:
        """Forget what is still held (no ``/clock`` came); returns how many."""
        count = len(self._held)
        self._held = []
        self.early -= count
        return count
