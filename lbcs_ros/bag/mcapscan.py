# SPDX-License-Identifier: Apache-2.0
"""A forgiving linear scan of an MCAP file, record by record.

Used where the file's summary cannot be trusted or is missing: a recorder that was killed,
a file cut short, a chunk that fails its CRC. The scan stops at the first record that is
incomplete or invalid and says where and why; everything before it is usable. A chunk's
contents are given only when the whole chunk is present, decompresses and checks out.
"""

from __future__ import annotations

import mmap
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

MAGIC = b"\x89MCAP0\r\n"

OP_HEADER = 0x01
OP_FOOTER = 0x02
OP_SCHEMA = 0x03
OP_CHANNEL = 0x04
OP_MESSAGE = 0x05
OP_CHUNK = 0x06
OP_METADATA = 0x0C
OP_DATA_END = 0x0F

_U16 = struct.Struct("<H")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_RECORD = struct.Struct("<BQ")
_MESSAGE = struct.Struct("<HIQQ")
_CHUNK = struct.Struct("<QQQI")


class Schema(NamedTuple):
    """An MCAP Schema record."""

    id: int
    name: str
    encoding: str
    data: bytes


class Channel(NamedTuple):
    """An MCAP Channel record."""

    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str]


class Message(NamedTuple):
    """An MCAP Message record."""

    channel_id: int
    sequence: int
    log_time: int
    publish_time: int
    data: bytes


class Metadata(NamedTuple):
    """An MCAP Metadata record."""

    name: str
    metadata: dict[str, str]


Record = Schema | Channel | Message | Metadata


class _Bad(Exception):
    pass


@dataclass
class ScanResult:
    """How far a scan got.

    `good_until` is the byte offset just past the last complete record (or chunk) kept;
    `problem` is None when the file ended properly (footer and closing magic).
    """

    path: Path
    size: int = 0
    good_until: int = 0
    problem: str | None = None
    profile: str = ""
    library: str = ""
    chunks: int = 0
    messages: int = 0
    compressions: set[str] = field(default_factory=set)

    @property
    def complete(self) -> bool:
        """True when the file ended with a footer and the closing magic."""
        return self.problem is None

    def warning(self) -> str:
        """One line describing what was lost, or "" for a complete file."""
        if self.problem is None:
            return ""
        lost = self.size - self.good_until
        return (
            f"{self.path}: {self.problem}; read {self.messages} messages up to byte "
            f"{self.good_until} of {self.size} ({lost} bytes unreadable)"
        )


def _string(buf: memoryview, pos: int) -> tuple[str, int]:
    (length,) = _U32.unpack_from(buf, pos)
    pos += 4
    if pos + length > len(buf):
        raise _Bad("string runs past its record")
    try:
        return str(buf[pos : pos + length], "utf-8"), pos + length
    except UnicodeDecodeError:
        raise _Bad("string is not UTF-8") from None


def _map(buf: memoryview, pos: int) -> tuple[dict[str, str], int]:
    (length,) = _U32.unpack_from(buf, pos)
    pos += 4
    end = pos + length
    if end > len(buf):
        raise _Bad("map runs past its record")
    out: dict[str, str] = {}
    while pos < end:
        key, pos = _string(buf, pos)
        value, pos = _string(buf, pos)
        out[key] = value
    return out, pos


def _parse(op: int, body: memoryview) -> Record | None:
    try:
        if op == OP_MESSAGE:
            channel_id, sequence, log_time, publish_time = _MESSAGE.unpack_from(body, 0)
            return Message(channel_id, sequence, log_time, publish_time, bytes(body[22:]))
        if op == OP_SCHEMA:
            (schema_id,) = _U16.unpack_from(body, 0)
            name, pos = _string(body, 2)
            encoding, pos = _string(body, pos)
            (length,) = _U32.unpack_from(body, pos)
            if pos + 4 + length > len(body):
                raise _Bad("schema data runs past its record")
            return Schema(schema_id, name, encoding, bytes(body[pos + 4 : pos + 4 + length]))
        if op == OP_CHANNEL:
            channel_id, schema_id = struct.unpack_from("<HH", body, 0)
            topic, pos = _string(body, 4)
            encoding, pos = _string(body, pos)
            meta, pos = _map(body, pos)
            return Channel(channel_id, schema_id, topic, encoding, meta)
        if op == OP_METADATA:
            name, pos = _string(body, 0)
            meta, pos = _map(body, pos)
            return Metadata(name, meta)
    except struct.error:
        raise _Bad(f"record 0x{op:02x} is too short") from None
    return None


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == "":
        return data
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        return bytes(lz4.frame.decompress(data))
    raise _Bad(f"unsupported chunk compression {compression!r}")


def _chunk_records(body: memoryview, result: ScanResult) -> list[Record]:
    try:
        _start, _end, size, crc = _CHUNK.unpack_from(body, 0)
        compression, pos = _string(body, _CHUNK.size)
        (length,) = _U64.unpack_from(body, pos)
    except struct.error:
        raise _Bad("chunk header is too short") from None
    pos += 8
    if pos + length > len(body):
        raise _Bad("chunk data runs past its record")
    try:
        data = _decompress(compression, bytes(body[pos : pos + length]), size)
    except _Bad:
        raise
    except Exception as exc:  # zstd/lz4 raise their own types
        raise _Bad(f"chunk does not decompress ({compression}: {exc})") from None
    if len(data) != size:
        raise _Bad(f"chunk decompresses to {len(data)} bytes, header says {size}")
    if crc and zlib.crc32(data) != crc:
        raise _Bad("chunk fails its CRC check")
    result.compressions.add(compression or "none")
    inner = memoryview(data)
    records: list[Record] = []
    pos = 0
    while pos < len(inner):
        if pos + 9 > len(inner):
            raise _Bad("chunk ends inside a record header")
        op, rlen = _RECORD.unpack_from(inner, pos)
        if pos + 9 + rlen > len(inner):
            raise _Bad("chunk ends inside a record")
        record = _parse(op, inner[pos + 9 : pos + 9 + rlen])
        if record is not None:
            records.append(record)
        pos += 9 + rlen
    return records


def scan(path: str | Path) -> tuple[ScanResult, Iterator[Record]]:
    """Scan `path`; returns the result (filled in as the iterator runs) and the records.

    The iterator yields Schema, Channel, Message and Metadata records in file order.
    Consume it fully before trusting `ScanResult.good_until` and `problem`.
    """
    path = Path(path)
    result = ScanResult(path=path)
    return result, _records(path, result)


def _records(path: Path, result: ScanResult) -> Iterator[Record]:
    with path.open("rb") as fh:
        size = fh.seek(0, 2)
        result.size = size
        if size < len(MAGIC) or fh.seek(0) != 0 or fh.read(len(MAGIC)) != MAGIC:
            result.problem = "not an MCAP file (bad magic)"
            return
        result.good_until = len(MAGIC)
        with mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
            buf = memoryview(mm)
            try:
                yield from _walk(buf, result)
            finally:
                buf.release()


def _walk(buf: memoryview, result: ScanResult) -> Iterator[Record]:
    pos = len(MAGIC)
    size = len(buf)
    in_summary = False  # after DataEnd: copies of what the data section already gave
    while True:
        if pos == size:
            result.problem = "file ends without a footer (cut short)"
            return
        if pos + 9 > size:
            result.problem = f"file ends inside a record header at byte {pos}"
            return
        op, length = _RECORD.unpack_from(buf, pos)
        end = pos + 9 + length
        if end > size:
            result.problem = (
                f"record 0x{op:02x} at byte {pos} runs past the end of the file "
                "(cut short or corrupt)"
            )
            return
        body = buf[pos + 9 : end]
        try:
            if op == OP_CHUNK:
                records = _chunk_records(body, result)
                result.chunks += 1
            elif op == OP_HEADER:
                result.profile, sub = _string(body, 0)
                result.library, _ = _string(body, sub)
                records = []
            elif op == OP_FOOTER:
                result.good_until = end
                if buf[end:] == MAGIC:
                    return  # complete: problem stays None
                result.problem = f"footer at byte {pos} is not followed by the closing magic"
                return
            elif op == 0:
                raise _Bad(f"invalid opcode 0x{op:02x}")
            elif op == OP_DATA_END or in_summary:
                in_summary = True
                records = []
            else:
                record = _parse(op, body)
                records = [record] if record is not None else []
        except _Bad as exc:
            result.problem = f"{exc} (record at byte {pos})"
            return
        for record in records:
            if isinstance(record, Message):
                result.messages += 1
            yield record
        result.good_until = end
        pos = end
