# SPDX-License-Identifier: Apache-2.0
"""Acceptance fuzz of issue 12 for `lbcs bag info/export/recover`: the shipped bags, their
``.mcap`` bytes and their ``metadata.yaml`` truncated and mutated, through the one harness
(`fuzzing.run_fuzz`: one bounded child, < 1 GiB, < 10 s a case). Every case exits 0, 1 or 2
with at most one stderr line on 2, never a traceback.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from fuzzing import FuzzTarget, byte_mutations, run_fuzz, yaml_mutations
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[1]
BAGS = sorted(p for p in (ROOT / "bags").iterdir() if (p / "metadata.yaml").is_file())
HERE = "test/test_bag_fuzz.py"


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
    writer = Writer(out, compression=CompressionType.NONE, enable_crcs=False)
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


def bag_cases() -> st.SearchStrategy[dict[str, bytes]]:
    """A shipped bag as folder ``b``: its metadata.yaml mutated, its .mcap truncated or
    mutated, or both; sometimes without its metadata.yaml."""
    seeds = [_seed(bag) for bag in BAGS]
    smallest = sorted(seeds, key=lambda seed: len(seed[2]))[:2]
    seeds += [(name, meta, _as_rosbag2(mcap)) for name, meta, mcap in smallest]

    @st.composite
    def case(draw: st.DrawFn) -> dict[str, bytes]:
        name, meta, mcap = draw(st.sampled_from(seeds))
        what = draw(st.sampled_from(("metadata", "mcap", "mcap", "both", "no metadata")))
        if what in ("metadata", "both"):
            meta = draw(yaml_mutations(meta))
        if what != "metadata":
            mcap = draw(byte_mutations(mcap))
        files = {f"b/{name}": mcap}
        if what != "no metadata":
            files["b/metadata.yaml"] = meta
        return files

    return case()


def info_target() -> FuzzTarget:
    return FuzzTarget(files=bag_cases(), argv=["bag", "info", "{dir}/b"])


def info_tolerant_target() -> FuzzTarget:
    return FuzzTarget(files=bag_cases(), argv=["bag", "info", "--tolerant", "{dir}/b"])


def export_target() -> FuzzTarget:
    return FuzzTarget(files=bag_cases(),
                      argv=["bag", "export", "--tolerant", "{dir}/b", "-o", "{dir}/run.csv"])


def recover_target() -> FuzzTarget:
    return FuzzTarget(files=bag_cases(), argv=["bag", "recover", "{dir}/b", "-o", "{dir}/out"])


@pytest.mark.parametrize("target, cases", [("info_target", 60), ("info_tolerant_target", 60),
                                           ("export_target", 60), ("recover_target", 60)])
def test_fuzz_bag_commands(target, cases):
    report = run_fuzz(f"{HERE}:{target}", cases)
    assert not report.failure, report.failure
    assert report.cases >= cases
