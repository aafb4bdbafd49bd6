# SPDX-License-Identifier: Apache-2.0
"""BagWriter / BagReader / recover on real files, checked against rosbags and mcap_ros2."""

from __future__ import annotations

import shutil
import struct
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from bag_helpers import assert_same, msg_class, sample_messages
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap_ros2.reader import read_ros2_messages
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader

from lbcs_ros.bag import BagError, BagReader, BagWriter, message_definition, read_info, recover
from lbcs_ros.bag.qos import qos_to_dict

T0 = 1_700_000_000_000_000_000


def write_samples(target: Path, compression: str = "zstd", repeat: int = 3) -> list:
    """Every sample type `repeat` times; returns [(topic, type, msg, log_time)]."""
    written = []
    qos = [qos_to_dict(QoSProfile(depth=10))]
    with BagWriter(target, compression=compression) as writer:
        for topic, msgtype, _ in sample_messages():
            writer.add_topic(topic, msgtype, offered_qos_profiles=qos)
        for r in range(repeat):
            for i, (topic, msgtype, msg) in enumerate(sample_messages()):
                stamp = T0 + (r * 100 + i) * 1_000_000
                writer.write(topic, serialize_message(msg), stamp, stamp - 5)
                written.append((topic, msgtype, msg, stamp))
    return written


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_rosbags_and_mcap_ros2_decode_every_message(tmp_path, compression):
    bag = tmp_path / "run"
    written = write_samples(bag, compression)
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "run_0.mcap"]

    with AnyReader([bag]) as reader:
        got = [(c.topic, c.msgtype, reader.deserialize(raw, c.msgtype), t)
               for c, t, raw in reader.messages()]  # fmt: skip
    assert [(t, m, s) for t, m, _, s in got] == [(t, m, s) for t, m, _, s in written]
    for (_, _, expected, _), (_, _, decoded, _) in zip(written, got, strict=True):
        assert_same(expected, decoded)

    decoded2 = list(read_ros2_messages(str(bag / "run_0.mcap")))
    assert [(d.channel.topic, d.log_time_ns) for d in decoded2] == [
        (t, s) for t, _, _, s in written
    ]
    for (_, _, expected, _), d in zip(written, decoded2, strict=True):
        assert_same(expected, d.ros_msg)
        assert d.publish_time_ns == d.log_time_ns - 5


def test_mcap_follows_the_ros2_profile(tmp_path):
    bag = tmp_path / "run"
    write_samples(bag)
    with (bag / "run_0.mcap").open("rb") as fh:
        reader = make_reader(fh)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == 24
        assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
        for channel in summary.channels.values():
            schema = summary.schemas[channel.schema_id]
            assert channel.message_encoding == "cdr"
            assert schema.encoding == "ros2msg" and schema.name.count("/") == 2
            qos = yaml.safe_load(channel.metadata["offered_qos_profiles"])
            assert qos[0]["reliability"] == "reliable"
            assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
        (meta,) = [m for m in reader.iter_metadata() if m.name == "rosbag2"]
        assert yaml.safe_load(meta.metadata["serialized_metadata"])["version"] == 9


def test_metadata_yaml_is_rosbag2_v9(tmp_path):
    bag = tmp_path / "run"
    written = write_samples(bag)
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["message_count"] == len(written)
    assert info["starting_time"] == {"nanoseconds_since_epoch": written[0][3]}
    assert info["duration"] == {"nanoseconds": written[-1][3] - written[0][3]}
    assert info["relative_file_paths"] == ["run_0.mcap"]
    assert info["files"][0]["path"] == "run_0.mcap"
    assert info["files"][0]["message_count"] == len(written)
    assert (info["compression_format"], info["compression_mode"]) == ("", "")
    assert "custom_data" in info and "ros_distro" in info
    topics = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert set(topics) == {t for t, _, _ in sample_messages()}
    odom = topics["/odom"]
    assert odom["message_count"] == 3
    tm = odom["topic_metadata"]
    assert tm["type"] == "nav_msgs/msg/Odometry" and tm["serialization_format"] == "cdr"
    # Jazzy (v9) stores the profiles as a YAML sequence with policy names, not a string.
    assert isinstance(tm["offered_qos_profiles"], list)
    assert tm["offered_qos_profiles"][0]["history"] == "keep_last"
    assert tm["type_description_hash"].startswith("RIHS01_")


def test_reader_yields_log_time_order_with_topic_filter(tmp_path):
    bag = tmp_path / "b.mcap"  # a bare file, no folder
    String = msg_class("std_msgs/msg/String")
    with BagWriter(bag) as w:
        w.add_topic("/a", "std_msgs/msg/String")
        w.add_topic("/b", "std_msgs/msg/String")
        for i, stamp in enumerate([30, 10, 20, 50, 40]):  # written out of order
            w.write("/a" if i % 2 else "/b", serialize_message(String(data=str(i))), stamp, 7)
    assert not (tmp_path / "metadata.yaml").exists()
    with BagReader(bag) as r:
        assert [m.log_time_ns for m in r.messages()] == [10, 20, 30, 40, 50]
        only_a = list(r.messages(["/a"]))
        assert [(m.topic, m.log_time_ns, m.publish_time_ns) for m in only_a] == [
            ("/a", 10, 7),
            ("/a", 50, 7),
        ]
        assert only_a[0].msgtype == "std_msgs/msg/String"
        assert only_a[0].data == serialize_message(String(data="1"))
        info = r.info()
    assert (info.message_count, info.start_ns, info.end_ns, info.duration_ns) == (5, 10, 50, 40)
    assert {t.name: t.message_count for t in info.topics} == {"/a": 2, "/b": 3}


def test_info_text_looks_like_ros2_bag_info(tmp_path):
    bag = tmp_path / "run"
    write_samples(bag)
    text = read_info(bag).format()
    assert "Files:             run_0.mcap" in text
    assert "Storage id:        mcap" in text
    assert "Messages:          24" in text
    assert "Duration:          0.207s" in text
    assert (
        "Topic: /odom | Type: nav_msgs/msg/Odometry | Count: 3 | Serialization Format: cdr" in text
    )


def test_reads_bags_from_rosbags_and_mcap_ros2_writers(tmp_path):
    from mcap_ros2.writer import Writer as Ros2Writer
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as RosbagsWriter
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    String = store.types["std_msgs/msg/String"]
    folder = tmp_path / "rosbags_bag"
    with RosbagsWriter(folder, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/chatter", "std_msgs/msg/String", typestore=store,
                                offered_qos_profiles=[])  # fmt: skip
        for i in range(5):
            w.write(conn, 100 + i, store.serialize_cdr(String(data=f"m{i}"), String.__msgtype__))
    with BagReader(folder) as r:
        got = [(m.topic, m.log_time_ns, m.data) for m in r.messages()]
    expected = [serialize_message(msg_class("std_msgs/msg/String")(data=f"m{i}")) for i in range(5)]
    assert got == [("/chatter", 100 + i, expected[i]) for i in range(5)]

    path = tmp_path / "ros2.mcap"
    with path.open("wb") as fh:
        w2 = Ros2Writer(fh)
        schema = w2.register_msgdef("std_msgs/msg/Int32", "int32 data")
        for i in range(4):
            w2.write_message("/n", schema, {"data": i * 3}, log_time=i, publish_time=i)
        w2.finish()
    with BagReader(path) as r:
        assert [m.data for m in r.messages()] == [
            serialize_message(msg_class("std_msgs/msg/Int32")(data=i * 3)) for i in range(4)
        ]
        assert r.topics["/n"].offered_qos_profiles == []


HUMBLE_QOS = """- history: 3
  depth: 0
  reliability: 1
  durability: 1
  deadline:
    sec: 9223372036
    nsec: 854775807
  lifespan:
    sec: 9223372036
    nsec: 854775807
  liveliness: 1
  liveliness_lease_duration:
    sec: 9223372036
    nsec: 854775807
  avoid_ros_namespace_conventions: false"""


def test_reads_a_rosbag2_style_bag_with_older_metadata(tmp_path):
    """As rosbag2's C++ plugin lays it out: no chunk CRCs, no compression, v5 metadata
    with the QoS as a YAML string of enum integers."""
    from mcap.writer import CompressionType
    from mcap.writer import Writer as McapWriter

    folder = tmp_path / "rosbag2_2024_05_30-10_00_00"
    folder.mkdir()
    name = f"{folder.name}_0.mcap"
    Odom = msg_class("nav_msgs/msg/Odometry")
    payloads = []
    with (folder / name).open("wb") as fh:
        w = McapWriter(fh, compression=CompressionType.NONE, enable_crcs=False)
        w.start(profile="ros2", library="libmcap 0.8.0")
        schema = w.register_schema(
            "nav_msgs/msg/Odometry", "ros2msg", message_definition("nav_msgs/msg/Odometry").encode()
        )
        channel = w.register_channel("/odom", "cdr", schema, {"offered_qos_profiles": HUMBLE_QOS})
        for i in range(10):
            msg = Odom()
            msg.pose.pose.position.x = float(i)
            payloads.append(serialize_message(msg))
            w.add_message(channel, T0 + i, payloads[-1], T0 + i)
        w.add_metadata("rosbag2", {"ROS_DISTRO": "humble"})
        w.finish()
    metadata = {
        "rosbag2_bagfile_information": {
            "version": 5,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": 9},
            "starting_time": {"nanoseconds_since_epoch": T0},
            "message_count": 10,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": "/odom",
                        "type": "nav_msgs/msg/Odometry",
                        "serialization_format": "cdr",
                        "offered_qos_profiles": HUMBLE_QOS,
                    },
                    "message_count": 10,
                }
            ],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [name],
            "files": [{"path": name, "starting_time": {"nanoseconds_since_epoch": T0},
                       "duration": {"nanoseconds": 9}, "message_count": 10}],
        }
    }  # fmt: skip
    (folder / "metadata.yaml").write_text(yaml.safe_dump(metadata))
    with BagReader(folder) as r:
        assert [m.data for m in r.messages()] == payloads
        (qos,) = r.topics["/odom"].offered_qos_profiles
        info = r.info()
    assert (qos["history"], qos["reliability"], qos["durability"]) == (
        "unknown",
        "reliable",
        "transient_local",
    )
    assert info.ros_distro == "humble" and info.compression == ["none"]


def test_writer_refuses_existing_output_and_bad_options(tmp_path):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("x")
    with pytest.raises(BagError, match="the folder exists and is not empty"):
        BagWriter(tmp_path / "full").open()
    with pytest.raises(BagError, match="compression"):
        BagWriter(tmp_path / "new", compression="gzip")
    with BagWriter(tmp_path / "new") as w:
        w.add_topic("/a", "std_msgs/msg/String")
        with pytest.raises(BagError, match="/a: already added with type"):
            w.add_topic("/a", "std_msgs/msg/Int32")
        with pytest.raises(BagError, match="/b: topic was not added"):
            w.write("/b", b"", 0)


# -- damaged files ---------------------------------------------------------------------


def chunked_bag(path: Path, chunks: int = 4, per_chunk: int = 25) -> list[bytes]:
    """A bare MCAP file with `chunks` chunks of `per_chunk` String messages each."""
    String = msg_class("std_msgs/msg/String")
    payloads = []
    with BagWriter(path) as w:
        w.add_topic("/s", "std_msgs/msg/String", offered_qos_profiles=[
            qos_to_dict(qos_profile_sensor_data)])  # fmt: skip
        for c in range(chunks):
            for i in range(per_chunk):
                n = c * per_chunk + i
                data = serialize_message(String(data=f"message {n} " + "x" * 40))
                w.write("/s", data, T0 + n * 10_000_000)
                payloads.append(data)
            w.flush()  # one chunk per group, as the 1 s timer would close them
    return payloads


def test_truncated_file_is_a_one_line_error_unless_tolerant(tmp_path):
    src = tmp_path / "full.mcap"
    payloads = chunked_bag(src)
    data = src.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    with pytest.raises(BagError) as err:
        read_info(cut)
    assert str(err.value).startswith(str(cut)) and "\n" not in str(err.value)
    with BagReader(cut, tolerant=True) as r:
        got = [m.data for m in r.messages()]
        (warning,) = r.warnings
    assert got and got == payloads[: len(got)] and len(got) % 25 == 0
    assert "\n" not in warning and str(cut) in warning


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(fraction=st.floats(min_value=0.0, max_value=1.0))
def test_any_cut_reads_a_prefix_and_recovers_it(tmp_path_factory, fraction):
    tmp = tmp_path_factory.mktemp("cut")
    src = tmp / "full.mcap"
    payloads = chunked_bag(src, chunks=3, per_chunk=10)
    data = src.read_bytes()
    size = max(8, int(len(data) * fraction))
    cut = tmp / "cut.mcap"
    cut.write_bytes(data[:size])
    with BagReader(cut, tolerant=True) as r:
        got = [m.data for m in r.messages()]
    assert got == payloads[: len(got)]
    try:
        report = recover(cut, tmp / "fixed")
    except BagError as exc:  # nothing past the magic: no empty bag is left behind
        assert "nothing readable" in str(exc) and not got and not (tmp / "fixed").exists()
        return
    assert report.messages_kept == len(got)
    assert report.bytes_total == size and 0 <= report.bytes_dropped <= size
    with BagReader(tmp / "fixed") as r:  # strict: the recovered bag is complete
        assert [m.data for m in r.messages()] == got
        if got:
            assert r.topics["/s"].offered_qos_profiles[0]["reliability"] == "best_effort"


def test_corrupt_summary_and_header_are_errors(tmp_path):
    src = tmp_path / "full.mcap"
    chunked_bag(src)
    data = bytearray(src.read_bytes())
    bad_tail = tmp_path / "bad_tail.mcap"
    tail = bytearray(data)
    tail[-60] ^= 0xFF  # inside the summary: its CRC no longer matches
    bad_tail.write_bytes(bytes(tail))
    bad_head = tmp_path / "bad_head.mcap"
    bad_head.write_bytes(b"garbage!" + bytes(data[8:]))
    for path in (bad_tail, bad_head):
        with pytest.raises(BagError) as err:
            read_info(path)
        assert str(err.value).startswith(str(path)) and "\n" not in str(err.value)


def test_damaged_index_over_intact_data_is_read_by_scanning(tmp_path):
    src = tmp_path / "full.mcap"
    payloads = chunked_bag(src)
    data = bytearray(src.read_bytes())
    (summary_start,) = struct.unpack_from("<Q", data, len(data) - 8 - 20)
    assert data[summary_start] == 0x03  # the summary opens with the repeated Schema
    (name_len,) = struct.unpack_from("<I", data, summary_start + 11)
    enc_at = summary_start + 15 + name_len
    (enc_len,) = struct.unpack_from("<I", data, enc_at)
    data[enc_at + 4 + enc_len + 4] ^= 0x20  # one letter of the schema text: CRC breaks
    bad = tmp_path / "bad_index.mcap"
    bad.write_bytes(bytes(data))
    with BagReader(bad) as r:
        assert [m.data for m in r.messages()] == payloads
        assert r.topics["/s"].msgdef == message_definition("std_msgs/msg/String")
        (warning,) = r.warnings
    assert "summary section fails its CRC check" in warning and "\n" not in warning


def test_corrupt_chunk_raises_or_stops_with_warning(tmp_path):
    src = tmp_path / "full.mcap"
    payloads = chunked_bag(src)
    data = bytearray(src.read_bytes())
    third = data.find(b"\x06", len(data) // 2)  # somewhere in a later chunk's bytes
    for i in range(third, third + 40):
        data[i] ^= 0x5A
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    with pytest.raises(BagError) as err, BagReader(bad) as r:
        list(r.messages())
    assert "\n" not in str(err.value) and str(bad) in str(err.value)
    with BagReader(bad, tolerant=True) as r:
        got = [m.data for m in r.messages()]
        assert r.warnings and "\n" not in r.warnings[0]
    assert got == payloads[: len(got)] and len(got) < len(payloads)


def test_recover_keeps_complete_chunks_and_reports_drop(tmp_path):
    src = tmp_path / "rec"
    src.mkdir()
    full = tmp_path / "full.mcap"
    payloads = chunked_bag(full, chunks=4, per_chunk=25)
    data = full.read_bytes()
    with full.open("rb") as fh:
        chunks = make_reader(fh).get_summary().chunk_indexes
    # Cut inside the last chunk: a recorder killed while writing it.
    last = chunks[-1]
    cut_at = last.chunk_start_offset + last.chunk_length // 2
    (src / "rec_0.mcap").write_bytes(data[:cut_at])
    report = recover(src)
    assert report.dst == tmp_path / "rec_recovered"
    assert report.kept == {"/s": 75}
    assert report.bytes_total == cut_at and report.bytes_kept <= last.chunk_start_offset
    assert report.bytes_dropped == cut_at - report.bytes_kept
    assert "recovered 75 messages" in report.summary()
    with BagReader(report.dst) as r:
        assert [m.data for m in r.messages()] == payloads[:75]
    with pytest.raises(BagError, match="exists"):
        recover(src, report.dst)


# -- CLI -------------------------------------------------------------------------------

CLI = (
    "import argparse, sys\n"
    "from lbcs_ros.cli import bag\n"
    "p = argparse.ArgumentParser(prog='lbcs')\n"
    "bag.register(p.add_subparsers(dest='command', required=True))\n"
    "a = p.parse_args(sys.argv[1:])\n"
    "sys.exit(a.func(a))\n"
)


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", CLI, *args], capture_output=True, text=True, timeout=60
    )


def test_cli_info_recover_and_errors(tmp_path):
    bag = tmp_path / "run"
    write_samples(bag)
    ok = run_cli("bag", "info", str(bag))
    assert ok.returncode == 0, ok.stderr
    assert "Messages:          24" in ok.stdout and ok.stderr == ""

    cut = tmp_path / "cut"
    shutil.copytree(bag, cut)
    (cut / "metadata.yaml").unlink()
    mcap = cut / "run_0.mcap"
    mcap.write_bytes(mcap.read_bytes()[:-100])
    bad = run_cli("bag", "info", str(cut))
    assert bad.returncode == 2 and bad.stdout == ""
    assert bad.stderr.startswith("lbcs bag: ") and bad.stderr.count("\n") == 1
    assert "Traceback" not in bad.stderr

    missing = run_cli("bag", "info", str(tmp_path / "nope"))
    assert missing.returncode == 2
    assert missing.stderr == f"lbcs bag: {tmp_path / 'nope'}: no such file or directory\n"

    rec = run_cli("bag", "recover", str(cut), "-o", str(tmp_path / "fixed"))
    assert rec.returncode == 0, rec.stderr
    assert rec.stdout.startswith("recovered 24 messages on 8 topics")
    assert read_info(tmp_path / "fixed").message_count == 24


def test_bag_io_and_cli_work_without_rclpy(tmp_path):
    bag = tmp_path / "run"
    write_samples(bag)
    code = "import sys\nsys.modules['rclpy'] = None  # importing rclpy now fails\n" + CLI
    done = subprocess.run(
        [sys.executable, "-c", code, "bag", "info", str(bag)],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "Messages:          24" in done.stdout
