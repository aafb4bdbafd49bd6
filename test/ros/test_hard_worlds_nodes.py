# SPDX-License-Identifier: Apache-2.0
"""Issue 18's acceptance in the node pipeline: three hard worlds in lockstep, one in real time."""

from __future__ import annotations

import math
from pathlib import Path

import hard_worlds as hw
import numpy as np
import pytest
import yaml
from conftest import RosHarness

from lbcs_ros.scenario import parse_scenario

pytest.importorskip("rclpy")
from run_monitor import poses
from test_pipeline import run_pipeline

# Our own planner and guard through the nodes: the same on each distro,
# so CI runs it on Jazzy only (docs/development.md).
pytestmark = pytest.mark.one_distro

# A narrow gap (0.197 m wider than the diameter), a hairpin maze (gaps 0.46 and 0.218 m
# over it) and a start facing a wall at 0.05-0.5 m: point-mass worlds of the seeded sample.
WORLDS = {"narrow_gap": ("gap", 1), "hairpin": ("hairpin", 1), "facing_wall": ("facing", 1)}


def world_file(tmp_path: Path, which: str) -> tuple[hw.HardWorld, Path]:
    family, index = WORLDS[which]
    world = hw.draw(family, "point_mass", index)
    assert world.verdict == hw.TRAVERSABLE
    path = tmp_path / f"{world.name}.yaml"
    mapping = world.mapping("sampled", t_final=90.0)
    path.write_text(yaml.safe_dump(mapping), encoding="utf-8")
    return world, path


@pytest.mark.parametrize("which", sorted(WORLDS))
def test_lockstep_on_a_hard_world_arrives_and_equals_sampled_mode(
        ros: RosHarness, tmp_path: Path, which: str) -> None:
    world, path = world_file(tmp_path, which)
    expected = parse_scenario(yaml.safe_load(path.read_text(encoding="utf-8"))).run()
    assert expected.status == "reached"
    streams, sim = run_pipeline(ros, path, lockstep=True)
    assert "reached the target" in sim.text(), sim.text()
    odom = poses(streams.odom)
    assert len(odom) == len(expected), ros.logs()
    assert np.max(np.abs(odom[:, 0] - expected["x"])) <= 1e-9
    assert np.max(np.abs(odom[:, 1] - expected["y"])) <= 1e-9
    clear = hw.motion_clearance(world.obstacles, world.radius, odom[:, 0], odom[:, 1],
                                odom[:, 2])
    assert clear.min() > 0.0


def test_real_time_x5_on_the_narrow_gap_keeps_clear(ros: RosHarness, tmp_path: Path) -> None:
    world, path = world_file(tmp_path, "narrow_gap")
    streams, sim = run_pipeline(ros, path, lockstep=False, simulator={"time_scale": 5.0})
    assert sim.popen.returncode == 0, sim.text()
    odom = poses(streams.odom)
    # Real time: a command can be held longer than dt, so check the chord between odoms at
    # the robot's pace too, and the speed limit.
    clear = hw.motion_clearance(world.obstacles, world.radius, odom[:, 0], odom[:, 1],
                                odom[:, 2])
    assert clear.min() > 0.0, sim.text()
    assert all(math.hypot(c[1], c[2]) <= hw.POINT_MASS_V_MAX * (1 + 1e-12)
               for c in streams.commands)
