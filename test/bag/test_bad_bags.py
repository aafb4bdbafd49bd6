# SPDX-License-Identifier: Apache-2.0
"""Bad bags and bad places to write them: one line, never a traceback, no debris.

A full disk is a real one where the machine allows (a tmpfs in a private mount namespace:
`bag_helpers.on_full_disk`). Byte positions in the shipped bags are derived, never
written down: the bags may be recorded again.
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import pytest
import yaml
from bag_helpers import DISK_FULL, lbcs, on_full_disk, one_line

from lbcs_ros.bag import read_info, recover

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "bags" / "example_9_2"  # the shortest of the lockstep sample bags
LBCS = [sys.executable, "-m", "lbcs_ros.cli.main"]


def mcap_of(bag: Path) -> Path:
    (mcap,) = bag.glob("*.mcap")
    return mcap


# --- a full disk ----------------------------------------------------------------------------

def test_recover_on_a_full_disk_is_one_line_leaves_nothing_and_the_retry_works(tmp_path):
    disk = tmp_path / "disk"
    rec = [*LBCS, "bag", "recover", str(SHIPPED), "-o", str(disk / "rec")]
    how, (full, again) = on_full_disk(disk, [rec, "free", rec], size="2m")
    assert full["returncode"] == 2, (how, full)
    line = one_line(full["stderr"], f"lbcs bag: {disk / 'rec'}: cannot write: ")
    assert any(reason in line for reason in DISK_FULL), line
    assert full["stdout"] == "" and full["files"] == []  # no empty rec_0.mcap to block a retry
    assert again["returncode"] == 0, (how, again)
    assert again["stdout"].startswith("recovered ")
    assert sorted(again["files"]) == ["rec", "rec/metadata.yaml", "rec/rec_0.mcap"]


def test_recover_that_fills_the_disk_midway_removes_its_unfinished_copy(tmp_path):
    disk = tmp_path / "disk"
    size = mcap_of(SHIPPED).stat().st_size
    # Room for the folder and the header, not for the copy.
    how, (done,) = on_full_disk(disk, [[*LBCS, "bag", "recover", str(SHIPPED), "-o",
                                        str(disk / "rec")]], size=f"{size // 4096 // 4 * 4}k",
                                full=False)
    if how == "rlimit":
        pytest.skip("no tmpfs in a mount namespace here: the rlimit refuses the first byte")
    assert done["returncode"] == 2, done
    line = one_line(done["stderr"], f"lbcs bag: {disk / 'rec'}: cannot write: ")
    assert "No space left on device" in line and "removed the unfinished copy" in line
    assert done["files"] == []


def test_recover_to_a_device_or_a_taken_place_says_what_is_wrong(tmp_path, capsys):
    code, out, err = lbcs(capsys, "bag", "recover", str(SHIPPED), "-o", os.devnull)
    assert code == 2 and out == ""
    one_line(err, f"lbcs bag: {os.devnull}: exists and is a character device, not a folder")
    taken = tmp_path / "taken"
    taken.write_text("mine")
    code, _, err = lbcs(capsys, "bag", "recover", str(SHIPPED), "-o", str(taken))
    one_line(err, f"lbcs bag: {taken}: exists and is a file, not a folder")
    full = tmp_path / "full"
    (full / "other").mkdir(parents=True)
    code, _, err = lbcs(capsys, "bag", "recover", str(SHIPPED), "-o", str(full))
    one_line(err, f"lbcs bag: {full}: the folder exists and is not empty")
    assert taken.read_text() == "mine" and [p.name for p in full.iterdir()] == ["other"]


# --- a bag names only files in its own folder -----------------------------------------------

def _bag_naming(tmp_path: Path, how: str) -> tuple[Path, str]:
    """A copy of the shipped bag whose metadata (or .mcap) points out of its folder, at a
    readable bag outside it (today's code reads that one and succeeds)."""
    outside = tmp_path / "outside"
    shutil.copytree(SHIPPED, outside)
    bag = tmp_path / "bag"
    bag.mkdir()
    if how == "symlink, no metadata":
        (bag / "bag_0.mcap").symlink_to(mcap_of(outside))
        return bag, "links out of the bag folder"
    meta = yaml.safe_load((SHIPPED / "metadata.yaml").read_text())
    info = meta["rosbag2_bagfile_information"]
    if how == "symlink":
        (bag / "bag_0.mcap").symlink_to(mcap_of(outside))
        name = "bag_0.mcap"
    else:
        relative = os.path.relpath(mcap_of(outside), bag)  # ../outside/example_9_2_0.mcap
        name = {"relative": relative, "absolute": str(mcap_of(outside))}[how]
    info["relative_file_paths"] = [name]
    (bag / "metadata.yaml").write_text(yaml.safe_dump(meta))
    return bag, ("links out of the bag folder" if how == "symlink"
                 else f"relative_file_paths[0]: {name!r} is not a file name in the bag folder")


def _every_bag_command(bag: Path, tmp_path: Path) -> list[tuple[list[str], str]]:
    """The commands that read a bag (info, export, check-controller, plot), each with the
    prefix of its error line; export and plot write into `tmp_path` (r.csv, r.png)."""
    return [(["bag", "info", str(bag)], "lbcs bag: "),
            (["bag", "export", str(bag), "-o", str(tmp_path / "r.csv")], "lbcs bag: "),
            (["bag", "check-controller", str(bag)], "lbcs bag: "),
            (["plot", str(bag), "-o", str(tmp_path / "r.png")], "lbcs plot: ")]


@pytest.mark.parametrize("how", ["relative", "absolute", "symlink", "symlink, no metadata"])
def test_bag_commands_read_no_file_outside_the_bag_folder(tmp_path, capsys, how):
    bag, reason = _bag_naming(tmp_path, how)
    for argv, prefix in _every_bag_command(bag, tmp_path):
        code, out, err = lbcs(capsys, *argv)
        assert code == 2 and out == "", (argv, out, err)
        assert reason in one_line(err, prefix), (argv, err)
    assert not (tmp_path / "r.csv").exists() and not (tmp_path / "r.png").exists()


def test_a_file_name_under_the_folders_own_name_still_reads(tmp_path):
    """rosbag2 up to metadata version 4 listed ``<bag>/<bag>_0.mcap``."""
    bag = tmp_path / "old"
    shutil.copytree(SHIPPED, bag)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())
    info = meta["rosbag2_bagfile_information"]
    info["relative_file_paths"] = [f"old/{mcap_of(bag).name}"]
    (bag / "metadata.yaml").write_text(yaml.safe_dump(meta))
    assert read_info(bag).message_count == read_info(SHIPPED).message_count


# --- a cut-short bag is "truncated", not a "timeout" ----------------------------------------

def test_export_tolerant_of_a_cut_bag_labels_the_run_truncated(tmp_path, capsys):
    cut = tmp_path / "cut"
    shutil.copytree(SHIPPED, cut)
    mcap = mcap_of(cut)
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    code, out, err = lbcs(capsys, "bag", "export", str(cut), "-o", str(tmp_path / "cut.csv"),
                          "--tolerant")
    assert code == 0, err
    assert out.endswith(" steps, truncated\n"), out
    assert '"status": "truncated"' in (tmp_path / "cut.csv").read_text()

    # The readable half as an intact bag: the recording stopped before the run ended.
    recover(cut, tmp_path / "half")
    code, out, err = lbcs(capsys, "bag", "export", str(tmp_path / "half"), "-o",
                          str(tmp_path / "half.csv"))
    assert code == 0, err
    assert out.endswith(" steps, incomplete\n"), out


# --- metadata.yaml that is not UTF-8 --------------------------------------------------------

def _encoded(text: str, how: str) -> bytes:
    if how == "binary":
        return bytes(range(256)) * 4
    return (text + "# \u00e9t\u00e9\n").encode(how)


@pytest.mark.parametrize("how", ["latin-1", "utf-16", "binary"])
def test_metadata_that_is_not_utf8_is_one_line_in_every_bag_command(tmp_path, capsys, how):
    bag = tmp_path / "bag"
    shutil.copytree(SHIPPED, bag)
    meta = bag / "metadata.yaml"
    meta.write_bytes(_encoded(meta.read_text(encoding="utf-8"), how))
    for argv, prefix in _every_bag_command(bag, tmp_path):
        code, out, err = lbcs(capsys, *argv)
        assert code == 2 and out == "", (argv, out, err)
        assert f"{meta}: not UTF-8" in one_line(err, prefix), (argv, err)
    # --tolerant reads the .mcap files instead and says why, in one line.
    code, out, err = lbcs(capsys, "bag", "info", "--tolerant", str(bag))
    assert code == 0 and err == "", err
    (warning,) = [line for line in out.splitlines() if line.startswith("Warning:")]
    assert f"{meta}: not UTF-8" in warning and "using the .mcap files" in warning
    assert f"Messages:          {read_info(SHIPPED).message_count}" in out


# -- YAML inside the .mcap is bounded like metadata.yaml ------------------------------------

def _bomb(levels: int = 9) -> str:
    """YAML whose last alias expands to 9**levels strings."""
    lines = ['a0: &a0 "lol"']
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, levels)]
    return "\n".join([*lines, f"ros_distro: *a{levels - 1}"])


def test_yaml_in_the_mcap_records_is_bounded_like_metadata_yaml(tmp_path):
    """The channel's QoS string and the rosbag2 metadata record are YAML from the file: an
    alias bomb there is refused as in metadata.yaml (`lbcs_ros.io.files`), in the bounded
    child: before, its expansion took gigabytes."""
    from fuzzing import run_bounded
    from mcap.writer import Writer

    path = tmp_path / "bomb.mcap"
    with path.open("wb") as fh:
        writer = Writer(fh)
        writer.start(profile="ros2", library="test")
        schema = writer.register_schema("std_msgs/msg/String", "ros2msg", b"string data")
        channel = writer.register_channel("/a", "cdr", schema,
                                          {"offered_qos_profiles": f"{_bomb()}\n"})
        quiet = writer.register_channel("/b", "cdr", schema, {})
        writer.add_message(channel, 1, b"\x00\x01\x00\x00\x01\x00\x00\x00\x00", 1)
        writer.add_message(quiet, 2, b"\x00\x01\x00\x00\x01\x00\x00\x00\x00", 2)
        writer.add_metadata("rosbag2", {"serialized_metadata": _bomb()})
        writer.finish()
    strict, tolerant = run_bounded([["bag", "info", str(path)],
                                    ["bag", "info", "--tolerant", str(path)]])
    assert strict.code == 2 and not strict.problem, strict
    assert "topic /a offered_qos_profiles" in one_line(strict.stderr, "lbcs bag: ")
    assert "alias" in strict.stderr
    # --tolerant drops the QoS and the record (no distro), and keeps the messages.
    assert tolerant.code == 0 and not tolerant.problem, tolerant
    assert "Messages:          2" in tolerant.stdout
    assert "ROS Distro:        unknown" in tolerant.stdout


@pytest.mark.parametrize("field, value, named", [
    ("message_count", {"a": 1}, "message_count: expected int, got dict"),
    ("files", 3, "files: expected list, got int"),
    ("custom_data", [1], "custom_data: expected dict, got list"),
    ("relative_file_paths", [{"a": 1}], "relative_file_paths[0]: expected a file name"),
    ("topic message_count", -1, "topics_with_message_count[0].message_count: must be >= 0"),
    ("topic deadline", float("inf"), "offered_qos_profiles: bad QoS profile"),
])
def test_metadata_fields_of_the_wrong_type_are_one_line_naming_the_field(
        tmp_path, capsys, field, value, named):
    bag = tmp_path / "bag"
    shutil.copytree(SHIPPED, bag)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())
    info = meta["rosbag2_bagfile_information"]
    topic = info["topics_with_message_count"][0]
    if field == "topic message_count":
        topic["message_count"] = value
    elif field == "topic deadline":
        topic["topic_metadata"]["offered_qos_profiles"][0]["deadline"]["sec"] = value
    else:
        info[field] = value
    (bag / "metadata.yaml").write_text(yaml.safe_dump(meta))
    code, out, err = lbcs(capsys, "bag", "info", str(bag))
    assert code == 2 and out == "", err
    assert f"{bag / 'metadata.yaml'}: " in one_line(err, "lbcs bag: ") and named in err, err


def test_a_fifo_or_a_device_as_a_bag_is_refused_without_blocking(tmp_path):
    """Only regular files are read: a FIFO named like a bag blocked `open` forever."""
    from fuzzing import run_bounded

    fifo = tmp_path / "run.mcap"
    os.mkfifo(fifo)
    folder = tmp_path / "bag"
    folder.mkdir()
    os.mkfifo(folder / "metadata.yaml")
    (folder / "bag_0.mcap").symlink_to("/dev/zero")
    results = run_bounded([["bag", "info", str(fifo)], ["bag", "info", str(folder)],
                           ["bag", "recover", str(fifo), "-o", str(tmp_path / "out")]])
    for result in results:
        assert result.code == 2 and not result.problem, result
    assert results[0].stderr == f"lbcs bag: {fifo}: not a bag folder or a regular .mcap file\n"
    assert "not a regular file" in results[1].stderr
    assert not (tmp_path / "out").exists()
