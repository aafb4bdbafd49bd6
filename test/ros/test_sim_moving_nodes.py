# SPDX-License-Identifier: Apache-2.0
"""Moving obstacles through the nodes: the simulator moves the scenario's `moving_obstacles`
with its time, the controller commands among them as `--mode sampled` does, the markers show
them where they are, the recorded run checks to difference 0, and a disk driven into the
still robot is reported struck.

The lockstep run is a node test of 30-45 s wall on a busy 2-core machine (560 lockstep
steps of moving_known at dt 0.05, three node processes and a recorder): the robot must
reach the target past both crossing disks, which takes 28 s of simulated time; a shorter
horizon would show neither the arrival nor the guard's commands near the second disk. It
drives our own logic end to end (one_distro); the markers and odometry it rests on are
ordinary messages, covered on both distros by test_sim_messages, and the struck test below
runs on both.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import SCENARIOS, RosHarness
from test_sim_scan_map import messages, record

from lbcs_ros.bag.export import bag_to_run, check_controller
from lbcs_ros.ros.processes import NODES, pipeline_params
from lbcs_ros.runtime.sim_world import moving_disks
from lbcs_ros.runtime.stamps import stamp_ns
from lbcs_ros.scenario import load_scenario

pytest.importorskip("rclpy")

MOVING_KNOWN = SCENARIOS / "moving_known.yaml"
DT = {"integration.dt": 0.05}  # 560 steps to the target; the guard scales 5 commands


def record_arrival(ros: RosHarness, bag: Path, scenario: Path) -> None:
    """A recorded lockstep run of `scenario` at DT that reaches the target, no collision."""
    extra = {node: dict(DT) for node in NODES}
    extra["simulator"].update(wait_for_subscribers=3, wait_for_clock_subscribers=1)
    # Stamped commands pair with their odom by stamp: a slow first command (kernels being
    # compiled) makes the simulator resend odom 0, and plain Twists answering it twice would
    # pair with the later odoms by order, one off.
    for node in ("simulator", "controller"):
        extra[node]["stamped"] = True
    record(ros, bag, params=pipeline_params(scenario, True, extra))
    sim_log = next(p for p in ros.started if p.name == "simulator").text()
    assert "reached the target" in sim_log and "collided" not in sim_log, ros.logs()


@pytest.mark.one_distro
def test_a_lockstep_run_among_moving_obstacles_arrives_as_sampled_and_checks(
        ros: RosHarness, tmp_path: Path) -> None:
    scenario = load_scenario(MOVING_KNOWN, DT)
    expected = scenario.run(mode="sampled")
    assert expected.status == "reached"
    bag = tmp_path / "run"
    record_arrival(ros, bag, MOVING_KNOWN)

    got = messages(bag, {"/odom", "/lbcs/world_markers"})
    odom = list({stamp_ns(o.header.stamp): o for o in got["/odom"]}.values())
    assert len(odom) == len(expected), ros.logs()
    x = np.array([o.pose.pose.position.x for o in odom])
    y = np.array([o.pose.pose.position.y for o in odom])
    assert np.max(np.abs(x - expected["x"])) <= 1e-9
    assert np.max(np.abs(y - expected["y"])) <= 1e-9

    # The moving disks' markers (a reliable, latched topic) where the disks are at each
    # publish's sim time; the last publish is at the finish.
    seen = []
    for array in got["/lbcs/world_markers"]:
        moving = [m for m in array.markers if m.ns == "moving"]
        margins = [m for m in array.markers if m.ns == "moving_margins"]
        assert len(moving) == len(margins) == 2
        t = stamp_ns(moving[0].header.stamp) * 1e-9
        disks = moving_disks(scenario.moving_obstacles, np.array([t]))[0]
        for m, (cx, cy, r) in zip(moving, disks, strict=True):
            assert m.header.frame_id == "odom"
            assert (m.pose.position.x, m.pose.position.y) == pytest.approx((cx, cy), abs=1e-9)
            assert m.scale.x == pytest.approx(2.0 * r)
        seen.append(t)
    assert seen and math.isclose(seen[-1], expected["t"][-1], abs_tol=1e-9)

    check = check_controller(bag)  # the moving disks placed at the recorded odom times
    assert check.passed and check.worst_difference == 0.0, check
    # The run read back has the sampled loop's clearances, of the disks where they were.
    back = bag_to_run(bag)
    assert np.max(np.abs(back["clearance"] - expected["clearance"])) <= 1e-9
    held = back["held_clearance"][:-1] - expected["held_clearance"][:-1]
    assert np.max(np.abs(held)) <= 1e-9


def test_a_moving_disk_driven_into_the_still_robot_is_reported_struck(
        ros: RosHarness, tmp_path: Path) -> None:
    """A lone simulator in real time (no command: the robot holds still) and a disk that
    runs into it: the verdict names the moving obstacle and its kind."""
    data = yaml.safe_load(MOVING_KNOWN.read_text())
    data["moving_obstacles"] = [{"radius": 0.5, "position": [3.0, 4.52], "velocity": [0, -3.0]}]
    path = tmp_path / "struck.yaml"
    path.write_text(yaml.safe_dump(data))
    sim = ros.start("simulator", {"scenario": str(path), "wait_for_subscribers": 0,
                                  "start_delay": 0.0, "exit_on_finish": True,
                                  "time_scale": 10.0})
    ros.spin_until(lambda: sim.popen.poll() is not None, timeout=60, what="the simulator")
    log = sim.text()
    assert sim.popen.returncode == 1, log
    assert "the step entered moving_obstacles[0] (struck)" in log
    assert "finished at t = 0.51 s: collided with moving_obstacles[0] (struck); pose (3.0000, " \
        "2.0000, 0.0000)" in log


@pytest.mark.one_distro
def test_moving_disks_seen_only_through_the_scan_reach_the_controller_as_tracks(
        ros: RosHarness, tmp_path: Path) -> None:
    """moving_scanned in lockstep: the simulator's laser sees the two crossing disks, the
    detector tracks them and sends them on lbcs/tracks, and the controller commands among
    them (the scenario's own moving disks are the simulator's only, with a lidar). The
    robot arrives without a collision; the commands differ from a replay without the tracks
    (check-controller does not feed lbcs/tracks back), so the tracks were on the command
    path. About 465 lockstep steps and 233 scans: 30-60 s on a busy machine."""
    bag = tmp_path / "run"
    record_arrival(ros, bag, SCENARIOS / "moving_scanned.yaml")
    clouds = messages(bag, {"/lbcs/tracks"})["/lbcs/tracks"]
    assert any(c.width > 0 for c in clouds), ros.logs()
    assert not check_controller(bag).passed
