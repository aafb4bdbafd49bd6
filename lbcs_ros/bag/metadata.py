# SPDX-License-Identifier: Apache-2.0
"""rosbag2 ``metadata.yaml`` (version 9, as ``ros2 bag record -s mcap`` writes it on Jazzy)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lbcs_ros.io.files import read_yaml

from .errors import BagError
from .qos import QosDict, dump_yaml, load_profiles

METADATA_FILE = "metadata.yaml"
VERSION = 9
TOP_KEY = "rosbag2_bagfile_information"


@dataclass
class TopicMetadata:
    """One topic of a bag, as the metadata describes it."""

    name: str
    type: str
    serialization_format: str = "cdr"
    offered_qos_profiles: list[QosDict] = field(default_factory=list)
    type_description_hash: str = ""
    message_count: int = 0


@dataclass
class FileMetadata:
    """One storage file of a bag."""

    path: str
    starting_time_ns: int
    duration_ns: int
    message_count: int


@dataclass
class BagMetadata:
    """The contents of a ``metadata.yaml``."""

    version: int = VERSION
    storage_identifier: str = "mcap"
    duration_ns: int = 0
    starting_time_ns: int = 0
    message_count: int = 0
    topics: list[TopicMetadata] = field(default_factory=list)
    compression_format: str = ""
    compression_mode: str = ""
    relative_file_paths: list[str] = field(default_factory=list)
    files: list[FileMetadata] = field(default_factory=list)
    custom_data: dict[str, str] = field(default_factory=dict)
    ros_distro: str = ""

    def to_dict(self) -> dict[str, Any]:
        """The mapping under ``rosbag2_bagfile_information``, in rosbag2's key order."""
        return {
            "version": self.version,
            "storage_identifier": self.storage_identifier,
            "duration": {"nanoseconds": self.duration_ns},
            "starting_time": {"nanoseconds_since_epoch": self.starting_time_ns},
            "message_count": self.message_count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.name,
                        "type": t.type,
                        "serialization_format": t.serialization_format,
                        "offered_qos_profiles": [dict(q) for q in t.offered_qos_profiles],
                        "type_description_hash": t.type_description_hash,
                    },
                    "message_count": t.message_count,
                }
                for t in self.topics
            ],
            "compression_format": self.compression_format,
            "compression_mode": self.compression_mode,
            "relative_file_paths": list(self.relative_file_paths),
            "files": [
                {
                    "path": f.path,
                    "starting_time": {"nanoseconds_since_epoch": f.starting_time_ns},
                    "duration": {"nanoseconds": f.duration_ns},
                    "message_count": f.message_count,
                }
                for f in self.files
            ],
            "custom_data": dict(self.custom_data) or None,
            "ros_distro": self.ros_distro,
        }

    def dump(self, *, top_key: bool = True) -> str:
        """YAML text: the whole ``metadata.yaml``, or without the top key (for MCAP)."""
        data: Any = {TOP_KEY: self.to_dict()} if top_key else self.to_dict()
        return dump_yaml(data)


def _field(where: str, key: str) -> str:
    """``<file>: a.b`` for field `key` under `where` (a file, or a file and a field)."""
    return f"{where}.{key}" if ": " in where else f"{where}: {key}"


def _get(node: Mapping[str, Any], key: str, where: str, kind: type | tuple[type, ...]) -> Any:
    if key not in node:
        raise BagError(where, f"missing field {key!r}")
    value = node[key]
    if not isinstance(value, kind):
        raise BagError(_field(where, key), f"expected {getattr(kind, '__name__', kind)}, "
                       f"got {type(value).__name__}")
    return value


def _optional(node: Mapping[str, Any], key: str, where: str, kind: type, default: Any) -> Any:
    """`node[key]` if it is there and not null (it must be a `kind`), else `default`."""
    if node.get(key) is None:
        return default
    return _get(node, key, where, kind)


def _count(node: Mapping[str, Any], key: str, where: str) -> int:
    value = int(_optional(node, key, where, int, 0))
    if value < 0:
        raise BagError(_field(where, key), f"must be >= 0, got {value}")
    return value


def _ns(node: Mapping[str, Any], key: str, sub: str, where: str) -> int:
    value = _get(node, key, where, dict)
    return int(_get(value, sub, _field(where, key), int))


def _strings(node: Mapping[str, Any], key: str, where: str) -> list[str]:
    items = _get(node, key, where, list)
    for i, item in enumerate(items):
        if not isinstance(item, str):
            raise BagError(f"{_field(where, key)}[{i}]", f"expected a file name, got "
                           f"{type(item).__name__}")
    return list(items)


def parse_metadata(data: Any, where: str) -> BagMetadata:
    """Validate and convert a loaded ``metadata.yaml`` (any version 1-9).

    Every field is checked for its type: a bad one is a BagError naming the file and the
    field, never a TypeError.
    """
    if not isinstance(data, Mapping) or not isinstance(data.get(TOP_KEY), Mapping):
        raise BagError(where, f"no {TOP_KEY!r} mapping")
    node = data[TOP_KEY]
    version = int(_get(node, "version", where, int))
    custom = _optional(node, "custom_data", where, dict, {})
    meta = BagMetadata(
        version=version,
        storage_identifier=str(_get(node, "storage_identifier", where, str)),
        duration_ns=_ns(node, "duration", "nanoseconds", where),
        starting_time_ns=_ns(node, "starting_time", "nanoseconds_since_epoch", where),
        message_count=_count(node, "message_count", where),
        relative_file_paths=_strings(node, "relative_file_paths", where),
        compression_format=str(node.get("compression_format") or ""),
        compression_mode=str(node.get("compression_mode") or ""),
        custom_data={str(k): str(v) for k, v in custom.items()},
        ros_distro=str(node.get("ros_distro") or ""),
    )
    topics = _get(node, "topics_with_message_count", where, list)
    for i, item in enumerate(topics):
        twhere = f"{where}: topics_with_message_count[{i}]"
        if not isinstance(item, Mapping):
            raise BagError(twhere, "expected a mapping")
        tm = _get(item, "topic_metadata", twhere, dict)
        name = str(_get(tm, "name", twhere, str))
        meta.topics.append(
            TopicMetadata(
                name=name,
                type=str(_get(tm, "type", twhere, str)),
                serialization_format=str(tm.get("serialization_format") or "cdr"),
                offered_qos_profiles=load_profiles(
                    tm.get("offered_qos_profiles"), f"{where}: topic {name} offered_qos_profiles"
                ),
                type_description_hash=str(tm.get("type_description_hash") or ""),
                message_count=_count(item, "message_count", twhere),
            )
        )
    for i, item in enumerate(_optional(node, "files", where, list, [])):
        fwhere = f"{where}: files[{i}]"
        if not isinstance(item, Mapping):
            raise BagError(fwhere, "expected a mapping")
        meta.files.append(
            FileMetadata(
                path=str(_get(item, "path", fwhere, str)),
                starting_time_ns=_ns(item, "starting_time", "nanoseconds_since_epoch", fwhere),
                duration_ns=_ns(item, "duration", "nanoseconds", fwhere),
                message_count=_count(item, "message_count", fwhere),
            )
        )
    return meta


def read_metadata(path: Path) -> BagMetadata:
    """Load and validate the ``metadata.yaml`` at `path`."""
    return parse_metadata(read_yaml(path, BagError), str(path))


def write_metadata(path: Path, meta: BagMetadata) -> None:
    """Write `meta` to `path` atomically (a reader never sees half a file)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(meta.dump(), encoding="utf-8")
    tmp.replace(path)


def topics_from(entries: Sequence[TopicMetadata]) -> dict[str, TopicMetadata]:
    """Index topic metadata by topic name."""
    return {t.name: t for t in entries}
