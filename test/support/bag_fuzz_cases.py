# SPDX-License-Identifier: Apache-2.0
"""Fuzz cases made of the shipped bags: their ``.mcap`` bytes and their ``metadata.yaml``
truncated and mutated, for the fuzz of the bag commands and of `lbcs plot` on a bag."""

from __future__ import annotations

import random
import struct
from pathlib import Path

from fuzzing import byte_mutations, yaml_mutations
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[2]
BAGS = sorted(p for p in (ROOT / "bags").iterdir() if (p / "metadata.yaml").is_file())
MAGIC = b"\x89MCAP0\r\n"


def _seed(bag: Path) -> tuple[str, bytes, bytes]:
    (mcap,) = bag.glob("*.mcap")
    return mcap.name, (bag / "metadata.yaml").read_bytes(), mcap.read_bytes()


def _as_rosbag2(mcap: bytes) -> bytes:
    """The same records as ``ros2 bag record -s mcap`` lays them out: no compression and no
    CRCs, so a flipped byte reaches the message decoders instead of failing a check."""
    import io

    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer

    out = io.BytesIO()
    writer = Writer(out, compression=CompressionType.NONE, enable_crcs=False,
                    chunk_size=1 << 16)
    writer.start(profile="ros2", library="rosbag2")
    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    for schema, channel, message in make_reader(io.BytesIO(mcap)).iter_messages():
        if schema is not None and schema.id not in schemas:
            schemas[schema.id] = writer.register_schema(schema.name, schema.encoding,
                                                         schema.data)
        if channel.id not in channels:
            channels[channel.id] = writer.register_channel(
                channel.topic, channel.message_encoding, schemas.get(channel.schema_id, 0),
                channel.metadata)
        writer.add_message(channels[channel.id], message.log_time, message.data,
                           message.publish_time, message.sequence)
    writer.finish()
    return out.getvalue()


def record_starts(mcap: bytes) -> list[int]:
    """Where each MCAP record starts, derived from the bytes (the bags may be recorded
    again): the top-level records, and inside each uncompressed chunk its records."""
    marks, pos = [], len(MAGIC)
    while pos + 9 <= len(mcap):
        marks.append(pos)
        op, length = struct.unpack_from("<BQ", mcap, pos)
        if op == 0x06:  # chunk: start, end, size, crc, compression, records length, records
            (clen,) = struct.unpack_from("<I", mcap, pos + 9 + 28)
            compression = mcap[pos + 9 + 32:pos + 9 + 32 + clen]
            inner = pos + 9 + 32 + clen + 8
            while not compression and inner + 9 <= pos + 9 + length:
                marks.append(inner)
                inner += 9 + struct.unpack_from("<BQ", mcap, inner)[1]
        pos += 9 + length
    return marks


def mcap_mutation(rng: random.Random, seed: bytes, marks: list[int]) -> bytes:
    """`seed` cut, flipped, zeroed or given a bad record length, 1-3 times, at a record
    start (or just after it: opcode, length, the first fields) or anywhere in the file.

    Positions come from `rng` (seeded by hypothesis), uniform over the file: hypothesis'
    own integers favour small values, which would cut nearly every case to a few bytes.
    """
    out = seed
    for _ in range(rng.randint(1, 3)):
        at = rng.choice(marks) + rng.randint(0, 24) if rng.random() < 0.5 else \
            rng.randrange(len(out) + 1)
        at = min(at, len(out))
        what = rng.choice(("cut", "cut", "flip", "flip", "length", "zero"))
        if what == "cut":
            out = out[:at]
        elif what == "flip" and at < len(out):
            out = out[:at] + bytes([out[at] ^ rng.randint(1, 255)]) + out[at + 1:]
        elif what == "length":  # the u64 after an opcode: a record longer than the file
            big = rng.choice((2**64 - 1, 2**63, 2**32, len(out), 0, 1, 8))
            out = out[:at + 1] + struct.pack("<Q", big) + out[at + 9:]
        elif what == "zero":
            out = out[:at] + bytes(rng.randint(1, 64)) + out[at + 64:]
    return out


def bag_cases() -> st.SearchStrategy[dict[str, bytes]]:
    """A shipped bag as folder ``b``: its metadata.yaml mutated, its .mcap truncated or
    mutated, or both; sometimes without its metadata.yaml."""
    seeds = [_seed(bag) for bag in BAGS]
    name, meta, mcap = min(seeds, key=lambda seed: len(seed[2]))
    seeds.append((name, meta, _as_rosbag2(mcap)))
    marked = [(name, meta, mcap, record_starts(mcap)) for name, meta, mcap in seeds]

    @st.composite
    def case(draw: st.DrawFn) -> dict[str, bytes]:
        rng = random.Random(draw(st.integers(0, 2**32 - 1)))
        name, meta, mcap, marks = rng.choice(marked)
        what = rng.choice(("metadata", "mcap", "mcap", "mcap", "both", "no metadata"))
        if what in ("metadata", "both"):
            meta = draw(yaml_mutations(meta))
        if what != "metadata":
            mcap = (draw(byte_mutations(mcap)) if rng.random() < 0.1  # the harness' own
                    else mcap_mutation(rng, mcap, marks))
        files = {f"b/{name}": mcap}
        if what != "no metadata":
            files["b/metadata.yaml"] = meta
        return files

    return case()
