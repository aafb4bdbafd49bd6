# SPDX-License-Identifier: Apache-2.0
"""QoS profiles <-> rosbag2's offered_qos_profiles (metadata v9 names, v8 integers)."""

from __future__ import annotations

import pytest
import yaml
from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

from lbcs_ros.bag import BagError
from lbcs_ros.bag.qos import (
    INFINITE_NS,
    dump_profiles,
    load_profiles,
    offer_for_recorded,
    qos_from_dict,
    qos_to_dict,
    request_for_offers,
)

LATCHED = QoSProfile(
    depth=3,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    deadline=Duration(seconds=2, nanoseconds=500),
    lifespan=Duration(nanoseconds=INFINITE_NS),
    liveliness=LivelinessPolicy.AUTOMATIC,
    liveliness_lease_duration=Duration(seconds=7),
)


def test_profile_to_rosbag2_names():
    d = qos_to_dict(LATCHED)
    assert d["history"] == "keep_last" and d["depth"] == 3
    assert d["reliability"] == "reliable" and d["durability"] == "transient_local"
    assert d["liveliness"] == "automatic"
    assert d["deadline"] == {"sec": 2, "nsec": 500}
    # RMW_DURATION_INFINITE as rosbag2 writes it.
    assert d["lifespan"] == {"sec": 9223372036, "nsec": 854775807}
    assert qos_to_dict(qos_profile_sensor_data)["reliability"] == "best_effort"


@pytest.mark.parametrize("profile", [LATCHED, qos_profile_sensor_data, QoSProfile(depth=7)])
def test_round_trip_through_channel_yaml(profile):
    back = qos_from_dict(load_profiles(dump_profiles([qos_to_dict(profile)]))[0])
    for attr in ("history", "depth", "reliability", "durability", "liveliness"):
        assert getattr(back, attr) == getattr(profile, attr), attr
    for attr in ("deadline", "lifespan", "liveliness_lease_duration"):
        assert getattr(back, attr).nanoseconds == getattr(profile, attr).nanoseconds, attr


def test_metadata_v8_integers_and_foxy_infinity():
    v8 = yaml.safe_dump(
        [
            {
                "history": 3,
                "depth": 0,
                "reliability": 1,
                "durability": 1,
                "deadline": {"sec": 2147483647, "nsec": 4294967295},
                "lifespan": {"sec": 0, "nsec": 0},
                "liveliness": 1,
                "liveliness_lease_duration": {"sec": 0, "nsec": 0},
                "avoid_ros_namespace_conventions": False,
            }
        ]
    )
    (p,) = load_profiles(v8)
    assert (p["history"], p["reliability"], p["durability"]) == (
        "unknown",
        "reliable",
        "transient_local",
    )
    assert p["deadline"] == {"sec": 9223372036, "nsec": 854775807}
    q = qos_from_dict(p)
    assert q.history == HistoryPolicy.KEEP_LAST and q.depth == 10  # rosbag2's default


def test_bad_profiles_are_one_line_errors():
    for bad in ("[{history: [", "just a string", "[1, 2]"):
        with pytest.raises(BagError) as err:
            load_profiles(bad, "bag/metadata.yaml: topic /x")
        assert "\n" not in str(err.value)
        assert str(err.value).startswith("bag/metadata.yaml: topic /x")
    assert load_profiles("") == [] and load_profiles(None) == []


def test_request_matches_every_publisher_like_rosbag2():
    reliable, latched = qos_to_dict(QoSProfile(depth=1)), qos_to_dict(LATCHED)
    best_effort = qos_to_dict(qos_profile_sensor_data)
    q, warnings = request_for_offers([latched, latched], depth=50)
    assert q.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert q.reliability == ReliabilityPolicy.RELIABLE and q.depth == 50 and not warnings
    q, warnings = request_for_offers([reliable, best_effort], depth=5)
    assert q.reliability == ReliabilityPolicy.BEST_EFFORT and warnings
    q, warnings = request_for_offers([reliable, latched], depth=5)
    assert q.durability == DurabilityPolicy.VOLATILE and warnings
    q, _ = request_for_offers([best_effort], depth=5, force_reliable=True)
    assert q.reliability == ReliabilityPolicy.RELIABLE


def test_offer_replays_the_recorded_profile():
    q, warning = offer_for_recorded([qos_to_dict(LATCHED)], depth=1000)
    assert q.durability == DurabilityPolicy.TRANSIENT_LOCAL and q.depth == 3 and warning is None
    q, warning = offer_for_recorded([qos_to_dict(qos_profile_sensor_data)], depth=1000)
    assert q.reliability == ReliabilityPolicy.BEST_EFFORT and q.depth == 1000
    q, warning = offer_for_recorded(
        [qos_to_dict(LATCHED), qos_to_dict(qos_profile_sensor_data)], depth=1000
    )
    assert warning and q.reliability == ReliabilityPolicy.RELIABLE
    q, warning = offer_for_recorded([], depth=1000)
    assert q.depth == 1000 and warning is None
