# SPDX-License-Identifier: Apache-2.0
"""Read rosbag2 MCAP bags: a bag folder (``metadata.yaml`` or its ``*.mcap`` files) or a
bare ``.mcap`` file, written by us, by ``ros2 bag record -s mcap`` or by ``mcap_ros2``.

Files with a valid footer and summary are read through their index (``mcap`` library);
files without one (a recorder killed mid-run) are scanned record by record. A damaged
file raises `BagError`, or with ``tolerant=True`` yields what is readable and adds a
one-line warning to `BagReader.warnings`.
"""

from __future__ import annotations

import heapq
import struct
import time
import zlib
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path, PurePosixPath
from typing import Any, NamedTuple

from mcap.exceptions import McapError
from mcap.reader import SeekingReader

from lbcs_ros.io.files import parse_yaml

from . import mcapscan
from .errors import BagError, Opened
from .metadata import METADATA_FILE, BagMetadata, read_metadata
from .qos import QosDict, load_profiles

_FOOTER_LEN = 1 + 8 + 8 + 8 + 4


class BagMessage(NamedTuple):
    """One message as stored: CDR bytes plus its receive (log) and publish times."""

    topic: str
    msgtype: str
    data: bytes
    log_time_ns: int
    publish_time_ns: int


@dataclass
class TopicInfo:
    """A topic of the bag."""

    name: str
    msgtype: str
    message_count: int = 0
    serialization_format: str = "cdr"
    offered_qos_profiles: list[QosDict] = field(default_factory=list)
    type_description_hash: str = ""
    msgdef: str = ""
    msgdef_encoding: str = ""


def _fmt_size(size: int) -> str:
    value = float(size)
    units = ["B", "KiB", "MiB", "GiB", "TiB"]
    index = 0
    while value >= 1024 and index < len(units) - 1:
        value /= 1024
        index += 1
    return f"{value:.0f} {units[index]}" if index == 0 else f"{value:.1f} {units[index]}"


def _fmt_time(ns: int) -> str:
    secs, ms = divmod(ns // 1_000_000, 1000)
    stamp = time.strftime("%b %e %Y %H:%M:%S", time.localtime(secs))
    return f"{stamp}.{ms:03d} ({secs}.{ms:03d})"


@dataclass
class BagInfo:
    """What ``ros2 bag info`` shows about a bag."""

    path: Path
    files: list[Path]
    size: int
    storage_identifier: str
    ros_distro: str
    message_count: int
    start_ns: int
    end_ns: int
    topics: list[TopicInfo]
    compression: list[str]
    warnings: list[str] = field(default_factory=list)

    @property
    def duration_ns(self) -> int:
        """End minus start (0 for an empty bag)."""
        return max(0, self.end_ns - self.start_ns)

    def format(self) -> str:
        """Multi-line text laid out like ``ros2 bag info``."""
        pad = " " * 19
        names = [f.name for f in self.files] or [""]
        secs, ms = divmod(self.duration_ns // 1_000_000, 1000)
        lines = [
            "",
            "Files:             " + names[0],
            *(pad + n for n in names[1:]),
            "Bag size:          " + _fmt_size(self.size),
            "Storage id:        " + self.storage_identifier,
            "ROS Distro:        " + (self.ros_distro or "unknown"),
            f"Duration:          {secs}.{ms:03d}s",
            "Start:             " + _fmt_time(self.start_ns),
            "End:               " + _fmt_time(self.end_ns),
            f"Messages:          {self.message_count}",
            "Compression:       " + (", ".join(self.compression) or "none"),
        ]
        topic_lines = [
            f"Topic: {t.name} | Type: {t.msgtype} | Count: {t.message_count} | "
            f"Serialization Format: {t.serialization_format}"
            for t in self.topics
        ] or [""]
        lines.append("Topic information: " + topic_lines[0])
        lines.extend(pad + line for line in topic_lines[1:])
        lines.extend(f"Warning:           {w}" for w in self.warnings)
        return "\n".join(lines)


def bag_file(folder: Path, name: str, where: str) -> Path:
    """The file `name` of the bag `folder`: a name in the folder, never a path out of it.

    rosbag2 lists its files by name relative to the bag folder (up to metadata version 4
    with the folder's own name in front, which is taken off). Anything else that holds a
    separator or ``..``, an absolute path, or a symlink that leaves the folder is refused
    with a BagError at `where` (the field that named it): a crafted ``metadata.yaml`` must
    not make ``lbcs bag`` or the player open ``/etc/passwd``. Only regular files are read.
    """
    parts = PurePosixPath(name).parts if name and "\0" not in name else ()
    if len(parts) == 2 and parts[0] == folder.name:
        parts = parts[1:]
    if len(parts) != 1 or parts[0] in ("/", ".", ".."):
        raise BagError(where, f"{name!r} is not a file name in the bag folder "
                       "(only files inside it are read)")
    path = folder / parts[0]
    try:
        real = path.resolve(strict=True)
        inside = real.parent == folder.resolve(strict=True)
        regular = real.is_file()
    except FileNotFoundError:
        raise BagError(str(path), f"missing (named by {where})") from None
    except (OSError, RuntimeError) as exc:  # RuntimeError: a symlink loop
        raise BagError(str(path), getattr(exc, "strerror", None) or str(exc)) from None
    if not inside:
        raise BagError(where, f"{name!r} links out of the bag folder (to {real}); "
                       "only files inside it are read")
    if not regular:
        raise BagError(str(path), "not a regular file")
    return path


def resolve_bag(path: str | Path) -> tuple[Path, Path | None, list[Path]]:
    """(bag path, metadata.yaml or None, MCAP files) for a folder or ``.mcap`` file.

    In a folder every file is checked by `bag_file`: none is read through a link out of it.
    """
    bag = Path(path)
    if not bag.exists():
        raise BagError(str(bag), "no such file or directory")
    if bag.is_dir():
        meta: Path | None = bag / METADATA_FILE
        if not (meta.exists() or meta.is_symlink()):
            meta = None
        else:
            meta = bag_file(bag, METADATA_FILE, str(meta))
        mcaps = [bag_file(bag, p.name, str(p)) for p in sorted(bag.glob("*.mcap"))]
        if meta is None and not mcaps:
            raise BagError(str(bag), "not a bag: no metadata.yaml and no .mcap files")
        return bag, meta, mcaps
    if not bag.is_file():
        raise BagError(str(bag), "not a bag folder or a regular .mcap file")
    try:
        with bag.open("rb") as fh:
            magic = fh.read(len(mcapscan.MAGIC))
    except OSError as exc:
        raise BagError(str(bag), exc.strerror or str(exc)) from None
    if magic != mcapscan.MAGIC:
        if bag.suffix == ".mcap":
            raise BagError(str(bag), "not an MCAP file (bad magic at start)")
        raise BagError(str(bag), "not a bag folder or an .mcap file")
    return bag, None, [bag]


def _footer_problem(path: Path) -> str | None:
    """Why the file's footer/summary cannot be trusted, or None if it can."""
    with path.open("rb") as fh:
        size = fh.seek(0, 2)
        if size < 2 * len(mcapscan.MAGIC) + _FOOTER_LEN:
            return f"file is too short ({size} bytes) to hold an MCAP footer"
        fh.seek(size - len(mcapscan.MAGIC) - _FOOTER_LEN)
        tail = fh.read()
        if tail[_FOOTER_LEN:] != mcapscan.MAGIC:
            return "file does not end with the MCAP magic (cut short or still being written)"
        op, length, summary_start, _offsets, crc = struct.unpack("<BQQQI", tail[:_FOOTER_LEN])
        footer_pos = size - len(mcapscan.MAGIC) - _FOOTER_LEN
        if op != mcapscan.OP_FOOTER or length != 20:
            return "no MCAP footer record before the closing magic"
        if summary_start and not (len(mcapscan.MAGIC) <= summary_start < footer_pos):
            return f"footer points to a summary at byte {summary_start}, outside the file"
        if summary_start and crc:
            fh.seek(summary_start)
            covered = fh.read(footer_pos - summary_start) + tail[: _FOOTER_LEN - 4]
            if zlib.crc32(covered) != crc:
                return "summary section fails its CRC check"
    return None


class _File:
    """One MCAP file of a bag, indexed or scanned."""

    def __init__(self, path: Path, tolerant: bool) -> None:
        self.path = path
        self.tolerant = tolerant
        self.size = path.stat().st_size
        self.topics: dict[str, TopicInfo] = {}
        self.start_ns = 0
        self.end_ns = 0
        self.message_count = 0
        self.compression: set[str] = set()
        self.ros_distro = ""
        self.warning = ""
        self._scanned: list[BagMessage] | None = None
        # Why the index cannot be used; None when the file simply has no summary.
        damage = _footer_problem(path)
        if damage is None:
            try:
                if self._open_indexed():
                    return
            except (McapError, OSError, ValueError, KeyError, struct.error, EOFError) as exc:
                damage = f"unreadable summary ({type(exc).__name__}: {exc})"
        self.topics = {}
        self._open_scanned(damage)

    def _open_indexed(self) -> bool:
        """Take topics and counts from the summary; False if the file has none."""
        with self.path.open("rb") as fh:
            reader = SeekingReader(fh, validate_crcs=True)
            summary = reader.get_summary()
            if summary is None or summary.statistics is None:
                return False
            stats = summary.statistics
            for channel in summary.channels.values():
                self._add_channel(channel, summary.schemas.get(channel.schema_id),
                                  stats.channel_message_counts.get(channel.id, 0))
            self.message_count = stats.message_count
            self.start_ns = stats.message_start_time
            self.end_ns = stats.message_end_time
            self.compression = {c.compression or "none" for c in summary.chunk_indexes}
            for record in reader.iter_metadata():
                self._take_metadata(record.name, record.metadata)
        return True

    def _open_scanned(self, damage: str | None) -> None:
        result, records = mcapscan.scan(self.path)
        schemas: dict[int, mcapscan.Schema] = {}
        channels: dict[int, mcapscan.Channel] = {}
        messages: list[BagMessage] = []
        counts: dict[str, int] = {}
        for record in records:
            if isinstance(record, mcapscan.Message):
                channel = channels.get(record.channel_id)
                if channel is None:
                    continue  # a message without its channel cannot be replayed
                schema = schemas.get(channel.schema_id)
                messages.append(
                    BagMessage(
                        channel.topic,
                        schema.name if schema else "",
                        record.data,
                        record.log_time,
                        record.publish_time,
                    )
                )
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
            elif isinstance(record, mcapscan.Channel):
                channels[record.id] = record
            elif isinstance(record, mcapscan.Schema):
                schemas[record.id] = record
            elif isinstance(record, mcapscan.Metadata):
                self._take_metadata(record.name, record.metadata)
        if not result.complete:
            if not self.tolerant:
                raise BagError(
                    str(self.path),
                    f"{result.problem}; `lbcs bag recover` rebuilds what is readable",
                )
            self.warning = result.warning()
        elif damage:  # the data section is whole: read it, but say the index was bad
            self.warning = f"{self.path}: {damage}; read by scanning the data section"
        for channel in channels.values():
            self._add_channel(channel, schemas.get(channel.schema_id),
                              counts.get(channel.topic, 0))
        messages.sort(key=lambda m: m.log_time_ns)
        self._scanned = messages
        self.message_count = len(messages)
        if messages:
            self.start_ns = messages[0].log_time_ns
            self.end_ns = messages[-1].log_time_ns
        self.compression = set(result.compressions)

    def _add_channel(self, channel: Any, schema: Any, count: int) -> None:
        """`_add_topic` for an MCAP channel and its schema (None when it has none)."""
        self._add_topic(
            channel.topic,
            schema.name if schema else "",
            channel.message_encoding,
            channel.metadata,
            schema.data.decode("utf-8", "replace") if schema else "",
            schema.encoding if schema else "",
            count,
        )

    def _add_topic(
        self,
        topic: str,
        msgtype: str,
        encoding: str,
        metadata: dict[str, str],
        msgdef: str,
        msgdef_encoding: str,
        count: int,
    ) -> None:
        where = f"{self.path}: topic {topic} offered_qos_profiles"
        try:
            qos = load_profiles(metadata.get("offered_qos_profiles", ""), where)
        except BagError:
            if not self.tolerant:
                raise
            qos = []
        info = self.topics.get(topic)
        if info is None:
            self.topics[topic] = TopicInfo(
                name=topic,
                msgtype=msgtype,
                message_count=count,
                serialization_format=encoding,
                offered_qos_profiles=qos,
                type_description_hash=metadata.get("topic_type_hash", ""),
                msgdef=msgdef,
                msgdef_encoding=msgdef_encoding,
            )
        else:  # one topic on several channels (rosbag2 can write that)
            info.message_count += count
            info.offered_qos_profiles.extend(q for q in qos if q not in info.offered_qos_profiles)

    def _take_metadata(self, name: str, data: dict[str, str]) -> None:
        if name != "rosbag2":
            return
        if data.get("ROS_DISTRO"):
            self.ros_distro = data["ROS_DISTRO"]
            return  # the same as in the serialized metadata, which costs a YAML parse
        try:  # bounded: the text comes from the file (an alias bomb would eat the memory)
            serialized = parse_yaml(data.get("serialized_metadata", "") or "null",
                                    f"{self.path}: rosbag2 metadata record", BagError)
        except BagError:
            return
        if isinstance(serialized, dict) and serialized.get("ros_distro"):
            self.ros_distro = str(serialized["ros_distro"])

    def messages(self, topics: set[str] | None) -> Iterator[BagMessage]:
        if self._scanned is not None:
            for msg in self._scanned:
                if topics is None or msg.topic in topics:
                    yield msg
            return
        try:
            with self.path.open("rb") as fh:
                reader = SeekingReader(fh, validate_crcs=True)
                wanted = None if topics is None else sorted(topics)
                for schema, channel, message in reader.iter_messages(
                    topics=wanted, log_time_order=True
                ):
                    yield BagMessage(
                        channel.topic,
                        schema.name if schema else "",
                        message.data,
                        message.log_time,
                        message.publish_time,
                    )
        except (McapError, OSError, ValueError, KeyError, struct.error, EOFError) as exc:
            reason = f"damaged data section ({type(exc).__name__}: {exc})"
            if not self.tolerant:
                raise BagError(str(self.path), reason) from None
            self.warning = f"{self.path}: {reason}; stopped reading this file there"
        except Exception as exc:  # zstd/lz4 decompression errors have their own types
            reason = f"damaged chunk ({type(exc).__name__}: {exc})"
            if not self.tolerant:
                raise BagError(str(self.path), reason) from None
            self.warning = f"{self.path}: {reason}; stopped reading this file there"


class BagReader(Opened):
    """Reader for one bag; use as a context manager or call open()/close()."""

    def __init__(self, path: str | Path, *, tolerant: bool = False) -> None:
        """Prepare to read `path` (bag folder or ``.mcap``); see the module docstring."""
        self.path = Path(path)
        self.tolerant = tolerant
        self.metadata: BagMetadata | None = None
        self.files: list[Path] = []
        self.topics: dict[str, TopicInfo] = {}
        self._files: list[_File] = []
        self._metadata_warning = ""

    def open(self) -> BagReader:
        """Resolve the bag, read its metadata and each file's summary (or scan it)."""
        bag, meta_path, mcaps = resolve_bag(self.path)
        self.path = bag
        files = mcaps
        if meta_path is not None:
            try:
                self.metadata = read_metadata(meta_path)
            except BagError as exc:
                if not self.tolerant or not mcaps:
                    raise
                self._metadata_warning = f"{exc}; using the .mcap files in the folder"
            if self.metadata is not None:
                if self.metadata.storage_identifier != "mcap":
                    raise BagError(
                        str(meta_path),
                        f"storage {self.metadata.storage_identifier!r} is not supported "
                        "(only mcap)",
                    )
                files = [
                    bag_file(bag, rel, f"{meta_path}: relative_file_paths[{i}]")
                    for i, rel in enumerate(self.metadata.relative_file_paths)
                ]
        if not files:
            raise BagError(str(bag), "bag lists no storage files")
        self.files = files
        try:
            self._files = [_File(f, self.tolerant) for f in files]
        except OSError as exc:
            raise BagError(str(exc.filename or bag), exc.strerror or str(exc)) from None
        self._merge_topics()
        return self

    def _merge_topics(self) -> None:
        recorded = {t.name: t for t in self.metadata.topics} if self.metadata else {}
        for f in self._files:
            for name, info in f.topics.items():
                known = self.topics.get(name)
                if known is None:
                    known = replace(info, offered_qos_profiles=list(info.offered_qos_profiles))
                    self.topics[name] = known
                else:
                    known.message_count += info.message_count
                meta = recorded.get(name)
                if meta is not None:
                    known.msgtype = known.msgtype or meta.type
                    if meta.offered_qos_profiles:
                        known.offered_qos_profiles = list(meta.offered_qos_profiles)
                    known.type_description_hash = (
                        known.type_description_hash or meta.type_description_hash
                    )

    def close(self) -> None:
        """Release the files (nothing is held open between reads)."""
        self._files = []

    @property
    def warnings(self) -> list[str]:
        """One line per problem met so far: damage read around (tolerant mode only), or
        a damaged index worked around by scanning an intact data section."""
        out = [self._metadata_warning] if self._metadata_warning else []
        return out + [f.warning for f in self._files if f.warning]

    @property
    def message_count(self) -> int:
        """Messages in the bag (for a damaged file: the readable ones)."""
        return sum(f.message_count for f in self._files)

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
        """Messages in log-time order, optionally only those on `topics`."""
        if not self._files:
            raise BagError(str(self.path), "reader is not open")
        wanted = None if topics is None else set(topics)
        streams = [f.messages(wanted) for f in self._files]
        if len(streams) == 1:
            yield from streams[0]
        else:
            yield from heapq.merge(*streams, key=lambda m: m.log_time_ns)

    def info(self) -> BagInfo:
        """Summary of the bag, like ``ros2 bag info``."""
        if not self._files:
            raise BagError(str(self.path), "reader is not open")
        starts = [f.start_ns for f in self._files if f.message_count]
        ends = [f.end_ns for f in self._files if f.message_count]
        distro = self.metadata.ros_distro if self.metadata else ""
        distro = distro or next((f.ros_distro for f in self._files if f.ros_distro), "")
        compression: set[str] = set()
        for f in self._files:
            compression |= f.compression
        return BagInfo(
            path=self.path,
            files=list(self.files),
            size=sum(f.size for f in self._files),
            storage_identifier="mcap",
            ros_distro=distro,
            message_count=self.message_count,
            start_ns=min(starts) if starts else 0,
            end_ns=max(ends) if ends else 0,
            topics=sorted(self.topics.values(), key=lambda t: t.name),
            compression=sorted(compression),
            warnings=self.warnings,
        )


def read_info(path: str | Path, *, tolerant: bool = False) -> BagInfo:
    """Open `path` and return its `BagInfo`."""
    with BagReader(path, tolerant=tolerant) as reader:
        return reader.info()
