# SPDX-License-Identifier: Apache-2.0
"""The simulator's laser and map through the nodes: a lockstep run on Nav2's depot map with
the simulated scan and the map on `map`, recorded; the bag holds LaserScan, OccupancyGrid
and the one /tf_static message, replays, and `check-controller` finds difference 0.

A node test of 27 s of CPU (70-85 s wall at load average 15): five node processes start,
three of them plan on the depot's 2,265 disks, the run is 510 steps (25 s of simulated
time) with a swept 360-beam scan every 2, and the bag is played back and recorded again.
"""

from __future__ import annotations

import itertools
import math
import signal
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import RosHarness
from map_worlds import SHARED_MAPS, base_for

from lbcs_ros.bag import BagReader
from lbcs_ros.bag.export import check_controller, decoded
from lbcs_ros.core.frames import quaternion_to_yaw
from lbcs_ros.perception.lidar import Grid
from lbcs_ros.ros.processes import pipeline_params
from lbcs_ros.runtime.sim_world import SimulatedLaser, own_obstacles
from lbcs_ros.runtime.stamps import stamp_ns
from lbcs_ros.scenario import load_scenario

pytest.importorskip("rclpy")
# Our own logic end to end; the messages and QoS it rests on are in test_sim_frames and
# test_sim_messages, which run on both distros.
pytestmark = pytest.mark.one_distro

DEPOT = SHARED_MAPS / "depot.yaml"
# A pair of free cells 1.7 m apart that a flood fill connects (drawn with seed 3).
START, GOAL = [4.075, 3.125, 0.0], [2.775, 4.175]
SIM = {"wait_for_subscribers": 3, "wait_for_clock_subscribers": 1,
       # reliable, so that the test may count on every scan reaching the recorder
       "scan_qos": "reliable"}
LIDAR = {"noise_std": 0.01, "seed": 7, "mounting": [0.1, 0.0, 0.0]}


def depot_world(folder: Path) -> Path:
    if not DEPOT.is_file():
        pytest.skip(f"Nav2's depot map is not at {DEPOT} (see test/support/map_worlds.py)")
    world = base_for("point_mass", DEPOT)
    world.update(name="depot_scan", start=START, lidar=LIDAR)
    world["target"]["position"] = GOAL
    path = folder / "depot_scan.yaml"
    path.write_text(yaml.safe_dump(world))
    return path


def record(ros: RosHarness, bag: Path, play: Path | None = None,
           params: dict | None = None) -> None:
    """A recorder on the lockstep pipeline (`params`) or on the player of `play`."""
    recorder = ros.start("recorder", {"output": str(bag), "use_sim_time": True})
    ros.spin_until(lambda: "recording to" in recorder.text(), what="the recorder")
    if play is not None:
        last = ros.start("player", {"bag": str(play), "wait_for_subscribers": 30.0,
                                    "rate": 20.0})
    else:
        assert params is not None
        for node in ("landmark_detector", "controller"):
            ros.start(node, params[node])
        last = ros.start("simulator", params["simulator"])
    ros.spin_until(lambda: last.popen.poll() is not None, timeout=150, what=last.name)
    assert last.popen.returncode == 0, ros.logs()
    ros.spin_for(1.0)
    recorder.popen.send_signal(signal.SIGINT)
    assert recorder.popen.wait(timeout=30) == 0, recorder.text()


def messages(bag: Path, topics: set[str]) -> dict[str, list]:
    out: dict[str, list] = {t: [] for t in topics}
    with BagReader(bag) as reader:
        for topic, msg in decoded(reader, topics):
            out[topic].append(msg)
    return out


def test_a_lockstep_run_on_the_depot_with_scan_and_map_records_replays_and_checks(
        ros: RosHarness, tmp_path: Path) -> None:
    world = depot_world(tmp_path)
    params = pipeline_params(world, True, {"simulator": SIM})
    bag = tmp_path / "run"
    record(ros, bag, params=params)
    sim_log = next(p for p in ros.started if p.name == "simulator").text()
    assert "reached the target" in sim_log, ros.logs()

    with BagReader(bag) as reader:
        types = {name: t.msgtype for name, t in reader.topics.items()}
        qos = {name: t.offered_qos_profiles for name, t in reader.topics.items()}
    assert types["/scan"] == "sensor_msgs/msg/LaserScan"
    assert types["/map"] == "nav_msgs/msg/OccupancyGrid"
    assert {q["durability"] for q in qos["/map"]} == {"transient_local"}
    got = messages(bag, {"/scan", "/map", "/tf_static", "/odom"})

    # The map as map_server sends it: the file's trinary cells, in the map frame.
    (grid,) = got["/map"]
    cells = load_scenario(world).world_map.grid()  # type: ignore[union-attr]
    assert (grid.header.frame_id, grid.info.width, grid.info.height) == ("map", 604, 307)
    assert grid.info.resolution == pytest.approx(0.05)
    data = np.asarray(grid.data, dtype=np.int8)
    assert set(np.unique(data)) <= {-1, 0, 100}
    np.testing.assert_array_equal(data.reshape(307, 604), cells.data)

    # One /tf_static message holds both static transforms (map is in the scenario).
    (static,) = got["/tf_static"]
    edges = {(t.header.frame_id, t.child_frame_id): t for t in static.transforms}
    assert set(edges) == {("map", "odom"), ("base_link", "laser")}
    assert edges["base_link", "laser"].transform.translation.x == pytest.approx(0.1)

    # A scan every 0.1 s of simulated time, stamped at its first beam, the beams 1/3600 s
    # apart; the depot's walls and shelves return within 12 m.
    scans = got["/scan"]
    last_odom = max(stamp_ns(o.header.stamp) for o in got["/odom"])
    stamps = [stamp_ns(s.header.stamp) for s in scans]
    assert stamps == [k * 100_000_000 for k in range(len(scans))]
    assert stamps[-1] + 100_000_000 > last_odom - 100_000_000  # none missing at the end
    first = scans[0]
    assert first.header.frame_id == "laser" and len(first.ranges) == 360
    assert first.time_increment == pytest.approx(0.1 / 360, rel=1e-6)  # float32 fields
    assert first.scan_time == pytest.approx(0.1, rel=1e-6)
    ranges = np.array([s.ranges for s in scans])
    assert np.isfinite(ranges).mean() > 0.5 and (ranges[np.isfinite(ranges)] <= 12.0).all()
    assert not math.isclose(float(ranges[0, 0]), float(ranges[-1, 0]))  # the robot moved

    # Deterministic: the laser of the ROS-free runtime, driven step by step by the recorded
    # odometry (pose k and, in odom k + 1, the command held over step k), takes the same
    # scans, seeded noise and all.
    scenario = load_scenario(world)
    odom = list({stamp_ns(o.header.stamp): o for o in got["/odom"]}.values())
    system, walls = scenario.build_system(), own_obstacles(scenario)
    grid = Grid(cells.blocked(True), cells.resolution, cells.origin)
    laser = SimulatedLaser(scenario.lidar, walls, grid)
    offline = []
    for k, (now, after) in enumerate(itertools.pairwise(odom)):
        p, q, tw = now.pose.pose.position, now.pose.pose.orientation, after.twist.twist
        pose = (p.x, p.y, quaternion_to_yaw(q.x, q.y, q.z, q.w))
        offline += laser.advance(system, k * 0.05, pose, (tw.linear.x, tw.linear.y,
                                                          tw.angular.z), 0.05)
    assert len(offline) >= len(scans) - 1
    for sim, mine in zip(scans, offline, strict=False):
        np.testing.assert_allclose(np.array(sim.ranges), mine.ranges.astype(np.float32),
                                   rtol=0.0, atol=1e-5)

    check = check_controller(bag)
    assert check.passed and check.worst_difference == 0.0, check

    # Played back and recorded again: the same map and frames, byte for byte (reliable and
    # latched: all of them). /scan is best effort as recorded (sensor_data), so under load
    # some may be lost between player and recorder: each one recorded again is the
    # original's, byte for byte and in order.
    again = tmp_path / "again"
    record(ros, again, play=bag)
    with BagReader(bag) as first_bag, BagReader(again) as second_bag:
        def both(topic: str) -> tuple[list[bytes], list[bytes]]:
            return ([m.data for m in first_bag.messages([topic])],
                    [m.data for m in second_bag.messages([topic])])

        for topic in ("/map", "/tf_static"):
            one, two = both(topic)
            assert one == two, topic
        one, two = both("/scan")
        originals = iter(one)
        assert all(any(m == o for o in originals) for m in two), "/scan"
