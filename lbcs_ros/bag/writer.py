# SPDX-License-Identifier: Apache-2.0
"""Write rosbag2 bags in MCAP (``ros2`` profile), as ``ros2 bag record -s mcap`` does.

A target ending in ``.mcap`` is written as that one file; any other target is a bag
folder ``<dir>/<name>/`` holding ``<name>_0.mcap`` and, after `BagWriter.close`,
``metadata.yaml``. Chunks are closed (and the file flushed to the OS) whenever the open
chunk is older than `flush_interval`, so a process killed outright loses at most that
much; `recover` rebuilds an indexed bag from what was flushed.
"""

from __future__ import annotations

import contextlib
import os
import stat
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from mcap import __version__ as _mcap_version
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from .errors import BagError, Opened
from .metadata import METADATA_FILE, BagMetadata, FileMetadata, TopicMetadata, write_metadata
from .msgdefs import get_definition, type_hash
from .qos import QosDict, dump_profiles

COMPRESSIONS: dict[str, CompressionType] = {
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
    "none": CompressionType.NONE,
}


def _library() -> str:
    from lbcs_ros import __version__

    return f"lbcs_ros {__version__}; mcap-python {_mcap_version}"


@dataclass
class _Topic:
    meta: TopicMetadata
    channel_id: int


def bag_paths(target: str | Path) -> tuple[Path | None, Path]:
    """(bag folder or None, MCAP file) for a write target."""
    target = Path(target)
    if target.suffix == ".mcap":
        return None, target
    return target, target / f"{target.name}_0.mcap"


class BagWriter(Opened):
    """Writer for one rosbag2 MCAP bag; use as a context manager or call open()/close()."""

    def __init__(
        self,
        path: str | Path,
        *,
        compression: str = "zstd",
        chunk_size: int = 1024 * 1024,
        flush_interval: float = 1.0,
        ros_distro: str | None = None,
        custom_data: Mapping[str, str] | None = None,
    ) -> None:
        """Prepare a writer for `path` (a bag folder, or a file ending in ``.mcap``).

        `compression` is ``zstd``, ``lz4`` or ``none``; `flush_interval` is the most
        time, in seconds, that written messages may sit in an unflushed chunk.
        """
        if compression not in COMPRESSIONS:
            raise BagError(
                "compression", f"must be one of {', '.join(COMPRESSIONS)}, got {compression!r}"
            )
        if flush_interval <= 0:
            raise BagError("flush_interval", f"must be > 0, got {flush_interval}")
        self.folder, self.mcap_path = bag_paths(path)
        self.compression = compression
        self.chunk_size = int(chunk_size)
        self.flush_interval = float(flush_interval)
        self.ros_distro = os.environ.get("ROS_DISTRO", "") if ros_distro is None else ros_distro
        self.custom_data = dict(custom_data or {})
        self._fh: IO[bytes] | None = None
        self._mcap: McapWriter | None = None
        self._topics: dict[str, _Topic] = {}
        self._schemas: dict[str, int] = {}
        self._chunk_since: float | None = None
        self._closed = False
        self._failed = False
        self._made: list[Path] = []  # folders open() created
        self._made_file = False
        self.message_count = 0
        self.start_ns: int | None = None
        self.end_ns: int | None = None

    # -- lifecycle -------------------------------------------------------------------------

    def open(self) -> BagWriter:
        """Create the folder and MCAP file and write the MCAP header.

        Raises BagError, with nothing left behind, when the target is taken or the header
        cannot be written (a full disk): a retry finds the place as it was.
        """
        if self._mcap is not None or self._closed:
            raise BagError(str(self.mcap_path), "writer was already opened")
        where = str(self.folder or self.mcap_path)
        target = self.folder or self.mcap_path
        if target.exists() or target.is_symlink():
            problem = _taken(target, self.folder is not None)
            if problem:
                raise BagError(where, problem)
        # Folders made here are removed again if the bag cannot be started.
        self._made = [p for p in ([target] if self.folder else []) + list(target.parents)
                      if not p.exists()][::-1]
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            if self.folder is not None:
                self.folder.mkdir(exist_ok=True)
            self._fh = self.mcap_path.open("xb")
            self._made_file = True
            self._mcap = McapWriter(
                self._fh,
                chunk_size=self.chunk_size,
                compression=COMPRESSIONS[self.compression],
                enable_crcs=True,
            )
            self._mcap.start(profile="ros2", library=_library())
            self._fh.flush()
        except OSError as exc:
            self.discard()
            raise BagError(where, f"cannot write: {_reason(exc)}") from None
        return self

    def discard(self) -> None:
        """Close without finishing and remove what this writer made: the MCAP file,
        ``metadata.yaml`` and the folders it created. For output that is worth nothing
        unfinished (`recover`'s copy, a bag that could not start)."""
        fh, self._fh, self._mcap, self._closed = self._fh, None, None, True
        if fh is not None:
            with contextlib.suppress(OSError):
                fh.close()  # a full disk fails the last flush again; the fd closes anyway
        made = self._made
        leftovers = [self.mcap_path] if self._made_file else []
        if self.folder is not None and self._made_file:  # the folder was empty: all ours
            leftovers += [self.folder / METADATA_FILE, self.folder / f"{METADATA_FILE}.tmp"]
        for path in leftovers:
            with contextlib.suppress(OSError):
                path.unlink(missing_ok=True)
        for folder in reversed(made):
            with contextlib.suppress(OSError):
                folder.rmdir()

    @contextlib.contextmanager
    def _disk(self) -> Iterator[None]:
        """OSError of the file (a full disk, mostly) as a one-line BagError."""
        try:
            yield
        except OSError as exc:
            self._failed = True
            raise BagError(str(self.mcap_path), f"cannot write: {_reason(exc)}") from None

    @property
    def is_open(self) -> bool:
        """True between open() and close()."""
        return self._mcap is not None

    def _writer(self) -> McapWriter:
        if self._mcap is None:
            raise BagError(str(self.mcap_path), "writer is not open")
        return self._mcap

    # -- topics and messages ---------------------------------------------------------------

    def add_topic(
        self,
        topic: str,
        msgtype: str,
        *,
        offered_qos_profiles: Sequence[QosDict] = (),
        serialization_format: str = "cdr",
        msgdef: str | None = None,
        msgdef_encoding: str = "ros2msg",
        type_description_hash: str | None = None,
    ) -> None:
        """Register `topic` of `msgtype` (``pkg/msg/Type``); idempotent for the same type.

        The definition comes from the installed interface files unless `msgdef` (and its
        `msgdef_encoding`) is given, as when copying a bag recorded elsewhere.
        """
        writer = self._writer()
        if topic in self._topics:
            known = self._topics[topic].meta.type
            if known != msgtype:
                raise BagError(topic, f"already added with type {known}, not {msgtype}")
            return
        if msgdef is None:
            definition = get_definition(msgtype)
            msgdef, msgdef_encoding = definition.text, definition.encoding
        digest = type_hash(msgtype) if type_description_hash is None else type_description_hash
        if msgtype not in self._schemas:
            self._schemas[msgtype] = writer.register_schema(
                msgtype, msgdef_encoding, msgdef.encode("utf-8")
            )
        profiles = list(offered_qos_profiles)
        channel_id = writer.register_channel(
            topic,
            serialization_format,
            self._schemas[msgtype],
            {"offered_qos_profiles": dump_profiles(profiles), "topic_type_hash": digest},
        )
        meta = TopicMetadata(
            name=topic,
            type=msgtype,
            serialization_format=serialization_format,
            offered_qos_profiles=profiles,
            type_description_hash=digest,
        )
        self._topics[topic] = _Topic(meta=meta, channel_id=channel_id)

    def write(
        self,
        topic: str,
        data: bytes,
        log_time_ns: int,
        publish_time_ns: int | None = None,
        sequence: int = 0,
    ) -> None:
        """Append one serialized message; `log_time_ns` is the receive time."""
        writer = self._writer()
        entry = self._topics.get(topic)
        if entry is None:
            raise BagError(topic, "topic was not added to the writer")
        now = time.monotonic()
        if self._chunk_since is None:
            self._chunk_since = now
        elif now - self._chunk_since >= self.flush_interval:
            self.flush()
            self._chunk_since = now
        with self._disk():  # a full chunk goes to the file here
            writer.add_message(
                entry.channel_id,
                log_time_ns,
                data,
                log_time_ns if publish_time_ns is None else publish_time_ns,
                sequence & 0xFFFFFFFF,
            )
        entry.meta.message_count += 1
        self.message_count += 1
        if self.start_ns is None or log_time_ns < self.start_ns:
            self.start_ns = log_time_ns
        if self.end_ns is None or log_time_ns > self.end_ns:
            self.end_ns = log_time_ns

    def flush(self) -> None:
        """Close the open chunk and push everything written so far to the OS."""
        writer = self._writer()
        with self._disk():
            writer.flush()
            if self._fh is not None:
                self._fh.flush()
        self._chunk_since = None

    def maybe_flush(self) -> bool:
        """Flush if the open chunk is older than `flush_interval`; call from a timer."""
        if self._chunk_since is None or self._mcap is None:
            return False
        if time.monotonic() - self._chunk_since < self.flush_interval:
            return False
        self.flush()
        return True

    # -- summary ---------------------------------------------------------------------------

    @property
    def topics(self) -> dict[str, TopicMetadata]:
        """Topics added so far, with their message counts."""
        return {name: t.meta for name, t in self._topics.items()}

    def metadata(self) -> BagMetadata:
        """The bag's metadata as it stands now."""
        start = self.start_ns or 0
        duration = (self.end_ns - start) if self.end_ns is not None else 0
        name = self.mcap_path.name
        return BagMetadata(
            duration_ns=duration,
            starting_time_ns=start,
            message_count=self.message_count,
            topics=[t.meta for t in self._topics.values()],
            relative_file_paths=[name],
            files=[FileMetadata(name, start, duration, self.message_count)],
            custom_data=self.custom_data,
            ros_distro=self.ros_distro,
        )

    def close(self) -> None:
        """Write the summary, index and metadata; safe to call twice.

        After a write failed (BagError from `write` or `flush`) the file is only closed:
        what was flushed before stays, for `recover`.
        """
        if self._mcap is None:
            self._closed = True
            return
        writer, fh = self._mcap, self._fh
        self._mcap, self._fh, self._closed = None, None, True
        if self._failed:
            if fh is not None:
                with contextlib.suppress(OSError):
                    fh.close()
            return
        meta = self.metadata()
        try:
            with self._disk():
                try:
                    writer.flush()
                    writer.add_metadata("rosbag2",
                                        {"serialized_metadata": meta.dump(top_key=False)})
                    writer.finish()
                finally:
                    if fh is not None:
                        fh.close()
        finally:
            if fh is not None and not fh.closed:
                with contextlib.suppress(OSError):
                    fh.close()
        if self.folder is not None:
            try:
                write_metadata(self.folder / METADATA_FILE, meta)
            except OSError as exc:
                with contextlib.suppress(OSError):
                    (self.folder / f"{METADATA_FILE}.tmp").unlink(missing_ok=True)
                raise BagError(str(self.folder / METADATA_FILE),
                               f"cannot write: {_reason(exc)}") from None


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc) or type(exc).__name__


def _taken(target: Path, folder: bool) -> str:
    """Why an existing `target` cannot take a new bag (a folder one, or a .mcap file);
    "" for an empty folder, which can."""
    try:
        mode = target.stat().st_mode
    except OSError:
        mode = 0
    kind = ("a broken symlink" if not mode else "a folder" if stat.S_ISDIR(mode)
            else "a file" if stat.S_ISREG(mode) else "a character device" if stat.S_ISCHR(mode)
            else "a block device" if stat.S_ISBLK(mode) else "a FIFO" if stat.S_ISFIFO(mode)
            else "a socket")
    if folder and stat.S_ISDIR(mode):
        with contextlib.suppress(OSError):
            if not any(target.iterdir()):
                return ""
        return "the folder exists and is not empty: name a new folder"
    if folder:
        return (f"exists and is {kind}, not a folder: name a new folder, or a new file "
                "ending in .mcap")
    return f"exists ({kind}): name a new .mcap file"
