# SPDX-License-Identifier: Apache-2.0
"""MCAP bag I/O in the rosbag2 layout: write, read, recover; QoS and message definitions.

Nothing here needs rclpy except the QoSProfile helpers in `lbcs_ros.bag.qos`.
"""

from .errors import BagError
from .metadata import BagMetadata, TopicMetadata
from .msgdefs import MessageDefinition, get_definition, message_definition, type_hash
from .reader import BagInfo, BagMessage, BagReader, TopicInfo, read_info
from .recover import RecoverReport, default_destination, recover
from .writer import BagWriter

__all__ = [
    "BagError",
    "BagInfo",
    "BagMessage",
    "BagMetadata",
    "BagReader",
    "BagWriter",
    "MessageDefinition",
    "RecoverReport",
    "TopicInfo",
    "TopicMetadata",
    "default_destination",
    "get_definition",
    "message_definition",
    "read_info",
    "recover",
    "type_hash",
]
