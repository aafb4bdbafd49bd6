# SPDX-License-Identifier: Apache-2.0
"""Rebuild a valid, indexed bag from an MCAP file that was cut short.

A recorder killed outright leaves an MCAP file without summary, index or footer, and
no ``metadata.yaml``. `recover` scans it record by record, keeps every complete chunk
(and every complete message outside chunks), and writes them as a new bag with the
original schemas, channels, QoS and timestamps.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from . import mcapscan
from .errors import BagError
from .qos import load_profiles
from .reader import resolve_bag
from .writer import BagWriter


@dataclass
class RecoverReport:
    """What `recover` kept and what it had to drop."""

    src: Path
    dst: Path
    kept: dict[str, int] = field(default_factory=dict)
    bytes_total: int = 0
    bytes_kept: int = 0
    problems: list[str] = field(default_factory=list)

    @property
    def messages_kept(self) -> int:
        """Messages written to the new bag, all topics."""
        return sum(self.kept.values())

    @property
    def bytes_dropped(self) -> int:
        """Bytes of the source that could not be used (an incomplete tail chunk, say)."""
        return self.bytes_total - self.bytes_kept

    def summary(self) -> str:
        """One line for a CLI."""
        line = (
            f"recovered {self.messages_kept} messages on {len(self.kept)} topics into "
            f"{self.dst}; dropped {self.bytes_dropped} of {self.bytes_total} bytes"
        )
        return line + (f" ({'; '.join(self.problems)})" if self.problems else "")


def default_destination(src: str | Path) -> Path:
    """``<bag>_recovered`` beside the source (``.mcap`` kept for a bare file)."""
    src = Path(src)
    if src.suffix == ".mcap" and not src.is_dir():
        return src.with_name(f"{src.stem}_recovered.mcap")
    return src.with_name(f"{src.name}_recovered")


def recover(
    src: str | Path, dst: str | Path | None = None, *, compression: str = "zstd"
) -> RecoverReport:
    """Scan `src` (bag folder or ``.mcap``) and write what is readable to `dst`.

    `dst` is a bag folder, or a ``.mcap`` file; by default `default_destination(src)`.
    Raises BagError if `src` holds nothing readable (then nothing is written) or `dst`
    already exists.
    """
    bag, _meta, files = resolve_bag(src)
    if not files:
        raise BagError(str(bag), "no .mcap files to recover")
    target = Path(dst) if dst is not None else default_destination(bag)
    report = RecoverReport(src=bag, dst=target)
    writer = BagWriter(target, compression=compression)
    writer.open()  # a taken target or a full disk: BagError, nothing made
    empty: BagError | None = None
    try:
        _copy(files, writer, report)
        if not report.kept and report.bytes_kept <= len(mcapscan.MAGIC):
            # An empty bag would only stand in the way of a retry with another source.
            problems = f" ({'; '.join(report.problems)})" if report.problems else ""
            empty = BagError(str(bag), f"nothing readable{problems}; no bag written")
            raise empty
        writer.close()
    except BaseException as exc:
        # Half a copy is worth nothing and would block the retry: remove it.
        writer.discard()
        if exc is empty:
            raise
        if isinstance(exc, BagError):
            ours = exc.where.startswith(str(target))
            raise BagError(str(target), f"{exc.reason if ours else exc}; "
                           "removed the unfinished copy") from None
        raise
    return report


def _copy(files: list[Path], writer: BagWriter, report: RecoverReport) -> None:
    """Scan each of `files` and write every complete message to `writer`."""
    schemas: dict[tuple[int, int], mcapscan.Schema] = {}
    channels: dict[tuple[int, int], mcapscan.Channel] = {}
    distro = ""
    for index, path in enumerate(files):
        result, records = mcapscan.scan(path)
        try:
            for record in records:
                if isinstance(record, mcapscan.Message):
                    channel = channels.get((index, record.channel_id))
                    if channel is None:
                        continue
                    writer.write(
                        channel.topic,
                        record.data,
                        record.log_time,
                        record.publish_time,
                        record.sequence,
                    )
                    report.kept[channel.topic] = report.kept.get(channel.topic, 0) + 1
                elif isinstance(record, mcapscan.Schema):
                    schemas[(index, record.id)] = record
                elif isinstance(record, mcapscan.Channel):
                    channels[(index, record.id)] = record
                    _add_channel(writer, record, schemas.get((index, record.schema_id)))
                elif isinstance(record, mcapscan.Metadata) and record.name == "rosbag2":
                    distro = distro or record.metadata.get("ROS_DISTRO", "")
        except OSError as exc:  # reading the source (the writer raises BagError)
            raise BagError(str(path), exc.strerror or str(exc)) from None
        report.bytes_total += result.size
        report.bytes_kept += result.good_until
        if result.problem:
            report.problems.append(f"{path.name}: {result.problem}")
    if distro:
        writer.ros_distro = distro


def _add_channel(
    writer: BagWriter, channel: mcapscan.Channel, schema: mcapscan.Schema | None
) -> None:
    where = f"{channel.topic} offered_qos_profiles"
    try:
        qos = load_profiles(channel.metadata.get("offered_qos_profiles", ""), where)
    except BagError:
        qos = []  # a damaged QoS string should not cost the messages
    writer.add_topic(
        channel.topic,
        schema.name if schema else "",
        offered_qos_profiles=qos,
        serialization_format=channel.message_encoding,
        msgdef=schema.data.decode("utf-8", "replace") if schema else "",
        msgdef_encoding=schema.encoding if schema else "",
        type_description_hash=channel.metadata.get("topic_type_hash", ""),
    )
