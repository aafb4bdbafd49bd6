# SPDX-License-Identifier: Apache-2.0
"""Bags of real runs: the shipped recordings in bags/, lbcs demo, export, check-controller."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT, SCENARIOS
from mcap_ros2.reader import read_ros2_messages
from rosbags.highlevel import AnyReader

from lbcs_ros.bag import BagError, BagReader, read_info
from lbcs_ros.bag.export import bag_to_run, check_controller
from lbcs_ros.cli.main import main
from lbcs_ros.scenario import load_scenario

BAGS = sorted(p for p in (ROOT / "bags").iterdir() if p.is_dir())
NAMES = [p.name for p in BAGS]
# Bags recorded with `lbcs demo --plan` (scripts/record_bags.sh): scenario file, overrides.
RECORDED_FROM = {"planned_9_4": ("example_9_4", {"planning.enabled": True})}


def scenario_of(bag: Path):
    """The scenario a shipped bag was recorded from."""
    name, overrides = RECORDED_FROM.get(bag.name, (bag.name, {}))
    return load_scenario(SCENARIOS / f"{name}.yaml", overrides)


def test_the_shipped_bags_are_the_paper_examples_and_small() -> None:
    assert {"example_8_2", "example_9_2", "example_9_3", "example_9_4"} <= set(NAMES)
    for bag in BAGS:
        assert sum(f.stat().st_size for f in bag.iterdir()) < 2 * 1024 * 1024, bag


@pytest.mark.parametrize("bag", BAGS, ids=NAMES)
def test_rosbags_and_mcap_ros2_decode_every_message_alike(bag: Path) -> None:
    with AnyReader([bag]) as reader:
        ours = [(c.topic, t, reader.deserialize(raw, c.msgtype))
                for c, t, raw in reader.messages()]
    theirs = [(d.channel.topic, d.log_time_ns, d.ros_msg)
              for d in read_ros2_messages(str(next(bag.glob("*.mcap"))))]
    assert [(t, s) for t, s, _ in ours] == [(t, s) for t, s, _ in theirs]
    with BagReader(bag) as reader:
        assert reader.message_count == len(ours)
    for (topic, _, a), (_, _, b) in zip(ours, theirs, strict=True):
        compare(a, b, topic)


def compare(a: object, b: object, path: str) -> None:
    """rosbags' and mcap_ros2's decodings of one message hold the same values."""
    if dataclasses.is_dataclass(a):
        # mcap_ros2's classes name exactly the message's fields in __slots__; rosbags'
        # dataclass also lists constants (Marker.ARROW) and its own __msgtype__.
        names = list(type(b).__slots__)
        assert names, path
        for name in names:
            compare(getattr(a, name), getattr(b, name), f"{path}.{name}")
        return
    if isinstance(a, np.ndarray) or isinstance(a, list | tuple):
        a_list, b_list = list(a), list(b)
        assert len(a_list) == len(b_list), path
        for i, (x, y) in enumerate(zip(a_list, b_list, strict=True)):
            compare(x, y, f"{path}[{i}]")
        return
    if isinstance(a, float) and np.isnan(a):
        assert np.isnan(b), path
        return
    assert a == b, f"{path}: {a!r} != {b!r}"


@pytest.mark.parametrize("bag", BAGS, ids=NAMES)
def test_shipped_bag_lasts_its_simulated_run(bag: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Recorded on the simulator's /clock: the bag spans the motion, in every reader."""
    scenario = scenario_of(bag)
    dt = scenario.integration.dt
    t_end = float(scenario.run(mode="sampled")["t"][-1])
    info = read_info(bag)
    assert info.start_ns == 0 and abs(info.duration_ns * 1e-9 - t_end) < dt
    assert main(["bag", "info", str(bag)]) == 0
    shown = f"Duration:          {info.duration_ns // 1_000_000 / 1000:.3f}s"
    assert shown in capsys.readouterr().out
    with AnyReader([bag]) as reader:
        odom = [(t, reader.deserialize(raw, c.msgtype).header.stamp)
                for c, t, raw in reader.messages() if c.topic == "/odom"]
    theirs = [d.log_time_ns for d in read_ros2_messages(str(next(bag.glob("*.mcap"))))]
    assert max(theirs) - min(theirs) == info.duration_ns
    # Odom k is logged at t_k, its own stamp.
    assert all(t == s.sec * 1_000_000_000 + s.nanosec for t, s in odom)


@pytest.mark.parametrize("bag", BAGS, ids=NAMES)
def test_shipped_bag_is_the_core_sampled_run(bag: Path) -> None:
    """What was published is what the core computes: poses to 1e-9, same subsystems."""
    run = bag_to_run(bag)
    expected = scenario_of(bag).run(mode="sampled")
    assert run.status == expected.status == "reached"
    assert len(run) == len(expected)
    assert np.max(np.abs(run["x"] - expected["x"])) <= 1e-9
    assert np.max(np.abs(run["y"] - expected["y"])) <= 1e-9
    n = len(run) - 1  # the last odom may go unanswered when the simulator stops
    assert (run["subsystem"][:n] == expected["subsystem"][:n]).all()
    assert np.allclose(run["lyapunov"][:n], expected["lyapunov"][:n], rtol=1e-12)


@pytest.mark.parametrize("bag", BAGS, ids=NAMES)
def test_check_controller_passes_on_shipped_bags(bag: Path) -> None:
    check = check_controller(bag)
    assert check.passed and check.worst_difference == 0.0 and check.steps >= 500


def test_check_controller_fails_when_a_gain_changes(capsys: pytest.CaptureFixture[str]) -> None:
    bag = ROOT / "bags" / "example_9_4"
    assert main(["bag", "check-controller", str(bag)]) == 0
    assert main(["bag", "check-controller", str(bag), "--set", "gains.lambda=0.06"]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("PASS: ")
    assert out[1].startswith("FAIL: ") and " at step " in out[1]
    check = check_controller(bag, overrides={"gains.gamma": 0.051})
    assert not check.passed and check.worst_step >= 0 and check.worst_difference > 1e-6


def test_export_writes_the_simulate_csv(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from lbcs_ros.viz.loading import read_csv

    out = tmp_path / "run.csv"
    assert main(["bag", "export", str(ROOT / "bags" / "example_9_2"), "-o", str(out)]) == 0
    run = read_csv(out)
    assert run.world["name"] == "example_9_2" and run.reached
    assert (run["subsystem"][:-1] > 0).all()


@pytest.mark.parametrize("damage", ["truncate", "corrupt", "empty"])
def test_damaged_bag_to_export_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                           damage: str) -> None:
    src = next((ROOT / "bags" / "example_9_4").glob("*.mcap"))
    data = src.read_bytes()
    bad = tmp_path / "bad.mcap"
    if damage == "truncate":
        bad.write_bytes(data[: len(data) // 2])
    elif damage == "corrupt":
        bad.write_bytes(data[:64] + bytes(len(data) - 128) + data[-64:])
    else:
        bad.write_bytes(b"")
    code = main(["bag", "export", str(bad), "-o", str(tmp_path / "x.csv")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("lbcs bag: "), err
    with pytest.raises(BagError):
        bag_to_run(bad)


@pytest.mark.parametrize("name", ["example_8_2", "example_9_4"])  # point mass, car
def test_plot_every_panel_of_a_shipped_bag(tmp_path: Path, name: str) -> None:
    from lbcs_ros.viz import PANELS, load_run, plot_run

    run = load_run(ROOT / "bags" / name)
    assert run.world["name"] == name and len(run) > 600
    for panel in (*PANELS, "all"):
        out = plot_run(run, tmp_path / f"{panel}.png", panels=[panel], size=(3.0, 2.5), dpi=100)
        data = out.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
        width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
        assert (width, height) == (300, 250), panel
