# SPDX-License-Identifier: Apache-2.0
"""Message stamps as integer nanoseconds: the one conversion, for nodes and bags alike.

A stamp is anything with `sec` and `nanosec` (builtin_interfaces/Time as a node receives it
or as a bag's decoder gives it); stamps key the pairing of odom, landmark and plan stamp.
"""

from __future__ import annotations

from typing import Any

NS_PER_S = 1_000_000_000


def stamp_ns(stamp: Any) -> int:
    """A stamp's time in ns."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def ns_parts(ns: int) -> tuple[int, int]:
    """(sec, nanosec) of a time in ns."""
    sec, nanosec = divmod(int(ns), NS_PER_S)
    return sec, nanosec


def seconds_ns(t: float) -> int:
    """A time in seconds as ns, rounded to the nearest."""
    return round(t * 1e9)
