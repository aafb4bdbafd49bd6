# SPDX-License-Identifier: Apache-2.0
"""QoS profiles <-> rosbag2's ``offered_qos_profiles`` (metadata version 9, Jazzy).

Each profile is a mapping with the policy names rmw prints (``keep_last``, ``reliable``,
``transient_local``, ``automatic``; ``unknown`` where rmw has no name) and durations as
``{sec, nsec}``. In ``metadata.yaml`` the list is a YAML sequence; in an MCAP channel's
metadata it is the same list dumped to a YAML string. Older bags (metadata version <= 8)
use the integer enum values, which `load_profiles` also accepts.

Only the functions that build or take an rclpy ``QoSProfile`` import rclpy.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, TypedDict

import yaml

from lbcs_ros.io.files import parse_yaml
from lbcs_ros.runtime.stamps import NS_PER_S, ns_parts

from .errors import BagError

if TYPE_CHECKING:
    from rclpy.qos import QoSProfile


class TimeDict(TypedDict):
    """An ``rmw_time_t``."""

    sec: int
    nsec: int


class QosDict(TypedDict):
    """One offered QoS profile, as rosbag2 stores it."""

    history: str
    depth: int
    reliability: str
    durability: str
    deadline: TimeDict
    lifespan: TimeDict
    liveliness: str
    liveliness_lease_duration: TimeDict
    avoid_ros_namespace_conventions: bool


# Enum values are rmw's (and rclpy's); names are rmw_qos_*_policy_to_str().
_NAMES: dict[str, dict[int, str]] = {
    "history": {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"},
    "reliability": {
        0: "system_default", 1: "reliable", 2: "best_effort", 3: "unknown", 4: "best_available",
    },
    "durability": {
        0: "system_default", 1: "transient_local", 2: "volatile", 3: "unknown",
        4: "best_available",
    },
    "liveliness": {
        0: "system_default", 1: "automatic", 2: "manual_by_node", 3: "manual_by_topic",
        4: "unknown", 5: "best_available",
    },
}  # fmt: skip
_VALUES = {policy: {v: k for k, v in names.items()} for policy, names in _NAMES.items()}

INFINITE_NS = 2**63 - 1
# What Foxy-era RMWs reported as "infinite"; rosbag2 maps them to RMW_DURATION_INFINITE.
_FOXY_INFINITE = {(0x7FFFFFFF, 0xFFFFFFFF), (0x7FFFFFFF, 0x7FFFFFFF)}
DEFAULT_DEPTH = 10


def _time_from_ns(ns: int) -> TimeDict:
    sec, nsec = ns_parts(ns)
    return {"sec": sec, "nsec": nsec}


def time_to_ns(value: Mapping[str, Any]) -> int:
    """Nanoseconds of an ``{sec, nsec}`` mapping; Foxy's infinities become 2**63-1."""
    sec, nsec = int(value.get("sec", 0)), int(value.get("nsec", 0))
    if (sec, nsec) in _FOXY_INFINITE:
        return INFINITE_NS
    return min(sec * NS_PER_S + nsec, INFINITE_NS)


def _policy_name(policy: str, value: Any) -> str:
    if isinstance(value, str):
        name = value.strip().lower()
        return name if name in _VALUES[policy] else "unknown"
    return _NAMES[policy].get(int(value), "unknown")


def qos_to_dict(profile: Any) -> QosDict:
    """Convert an rclpy ``QoSProfile`` (duck-typed, no rclpy import) to a `QosDict`."""
    return {
        "history": _policy_name("history", int(profile.history)),
        "depth": int(profile.depth),
        "reliability": _policy_name("reliability", int(profile.reliability)),
        "durability": _policy_name("durability", int(profile.durability)),
        "deadline": _time_from_ns(int(profile.deadline.nanoseconds)),
        "lifespan": _time_from_ns(int(profile.lifespan.nanoseconds)),
        "liveliness": _policy_name("liveliness", int(profile.liveliness)),
        "liveliness_lease_duration": _time_from_ns(
            int(profile.liveliness_lease_duration.nanoseconds)
        ),
        "avoid_ros_namespace_conventions": bool(profile.avoid_ros_namespace_conventions),
    }


def normalize_profile(item: Mapping[str, Any], where: str = "offered_qos_profiles") -> QosDict:
    """A complete `QosDict` from a stored mapping (names or enum integers)."""
    if not isinstance(item, Mapping):
        raise BagError(where, f"expected a mapping per profile, got {type(item).__name__}")

    def policy(name: str) -> str:
        return _policy_name(name, item.get(name, "system_default"))

    def duration(name: str) -> TimeDict:
        return _time_from_ns(time_to_ns(item.get(name) or {}))

    try:
        return {
            "history": policy("history"),
            "depth": int(item.get("depth", 0)),
            "reliability": policy("reliability"),
            "durability": policy("durability"),
            "deadline": duration("deadline"),
            "lifespan": duration("lifespan"),
            "liveliness": policy("liveliness"),
            "liveliness_lease_duration": duration("liveliness_lease_duration"),
            "avoid_ros_namespace_conventions": bool(
                item.get("avoid_ros_namespace_conventions", False)
            ),
        }
    except (TypeError, ValueError, AttributeError, OverflowError) as exc:  # inf: Overflow
        raise BagError(where, f"bad QoS profile: {exc}") from None


@functools.lru_cache(maxsize=64)
def _parsed(text: str) -> Any:
    """The YAML of a QoS string, bounded like any YAML we are handed (no alias bombs).

    Cached: a bag's channels share a few strings, and the pure-Python parser is slow. The
    result is only read (`normalize_profile` builds new dicts).
    """
    return parse_yaml(text, "offered_qos_profiles", BagError)


def load_profiles(value: Any, where: str = "offered_qos_profiles") -> list[QosDict]:
    """Parse stored profiles: a YAML string (channel metadata, metadata v4-8) or a list."""
    if value is None or value == "":
        return []
    if isinstance(value, str):
        try:
            value = _parsed(value)
        except BagError as exc:
            raise BagError(where, exc.reason) from None
        if value is None:
            return []
    if not isinstance(value, list):
        raise BagError(where, f"expected a list of profiles, got {type(value).__name__}")
    return [normalize_profile(item, where) for item in value]


class _PlainDumper(yaml.SafeDumper):
    """Writes a value shared by two fields (one duration for deadline and lifespan) out
    twice: our readers refuse YAML aliases (`lbcs_ros.io.files`), and so may others."""

    def ignore_aliases(self, data: Any) -> bool:
        return True


def dump_yaml(data: Any) -> str:
    """Block-style YAML text without anchors or aliases, keys in the given order."""
    text: str = yaml.dump(data, Dumper=_PlainDumper, sort_keys=False,
                          default_flow_style=False)
    return text


def dump_profiles(profiles: Sequence[QosDict]) -> str:
    """The YAML string rosbag2 puts in an MCAP channel's ``offered_qos_profiles``."""
    if not profiles:
        return ""
    return dump_yaml([dict(p) for p in profiles]).rstrip("\n")


def qos_from_dict(item: Mapping[str, Any], *, depth: int | None = None) -> QoSProfile:
    """Build an rclpy ``QoSProfile`` from a stored profile.

    ``unknown`` history (what discovery reports for remote publishers) becomes KEEP_LAST;
    `depth` overrides the stored depth (a depth of 0 becomes rosbag2's default of 10).
    """
    from rclpy.duration import Duration
    from rclpy.qos import (
        DurabilityPolicy,
        HistoryPolicy,
        LivelinessPolicy,
        QoSProfile,
        ReliabilityPolicy,
    )

    p: dict[str, Any] = dict(normalize_profile(item))

    def enum(policy: str, cls: Any, fallback: Any) -> Any:
        name = p[policy]
        return fallback if name == "unknown" else cls(_VALUES[policy][name])

    history = enum("history", HistoryPolicy, HistoryPolicy.KEEP_LAST)
    if history == HistoryPolicy.SYSTEM_DEFAULT:
        history = HistoryPolicy.KEEP_LAST
    want_depth = depth if depth is not None else p["depth"]

    def dur(key: str) -> Duration:
        return Duration(nanoseconds=time_to_ns(p[key]))

    return QoSProfile(
        history=history,
        depth=want_depth if want_depth > 0 else DEFAULT_DEPTH,
        reliability=enum("reliability", ReliabilityPolicy, ReliabilityPolicy.RELIABLE),
        durability=enum("durability", DurabilityPolicy, DurabilityPolicy.VOLATILE),
        deadline=dur("deadline"),
        lifespan=dur("lifespan"),
        liveliness=enum("liveliness", LivelinessPolicy, LivelinessPolicy.SYSTEM_DEFAULT),
        liveliness_lease_duration=dur("liveliness_lease_duration"),
        avoid_ros_namespace_conventions=p["avoid_ros_namespace_conventions"],
    )


def request_for_offers(
    offers: Sequence[QosDict], *, depth: int, force_reliable: bool = False
) -> tuple[QoSProfile, list[str]]:
    """Subscription QoS that matches every offered profile, as rosbag2's recorder picks it.

    Reliable only if every publisher is reliable, transient-local only if every publisher
    is; deadline and liveliness left unspecified (always compatible). Returns the profile
    and warnings for mixed offers.
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    warnings: list[str] = []
    reliable = [p["reliability"] == "reliable" for p in offers]
    latched = [p["durability"] == "transient_local" for p in offers]
    all_reliable = bool(offers) and all(reliable)
    if force_reliable:
        if not all_reliable and any(not r for r in reliable):
            warnings.append("reliable subscription forced: best-effort publishers are not heard")
        all_reliable = True
    elif any(reliable) and not all_reliable:
        warnings.append("some publishers are best effort: subscribing best effort")
    all_latched = bool(offers) and all(latched)
    if any(latched) and not all_latched:
        warnings.append("some publishers are volatile: latched messages are not retrieved")
    profile = QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if all_reliable or not offers
        else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if all_latched
        else DurabilityPolicy.VOLATILE,
    )  # fmt: skip
    return profile, warnings


def offer_for_recorded(recorded: Sequence[QosDict], *, depth: int) -> tuple[QoSProfile, str | None]:
    """Publisher QoS to replay a topic with, as rosbag2's player picks it.

    If all recorded offers agree on the policies that decide compatibility, offer the
    first one (history KEEP_LAST, `depth`, or the recorded depth for a latched topic);
    otherwise offer the default (reliable, volatile) and return a warning.
    """
    from rclpy.qos import HistoryPolicy, QoSProfile

    if not recorded:
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth), None
    # The policies that decide whether a subscriber matches; history and lifespan do not.
    keys = ("reliability", "durability", "deadline", "liveliness", "liveliness_lease_duration")
    first = recorded[0]
    signature = [first.get(k) for k in keys]
    if all([p.get(k) for k in keys] == signature for p in recorded[1:]):
        latched = first["durability"] == "transient_local"
        use_depth = (first["depth"] or DEFAULT_DEPTH) if latched else depth
        return qos_from_dict({**first, "history": "keep_last"}, depth=use_depth), None
    return (
        QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth),
        "recorded publishers offered different QoS: replaying with the default profile",
    )
