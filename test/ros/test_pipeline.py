# SPDX-License-Identifier: Apache-2.0
"""The three nodes as separate processes over real DDS on loopback."""

from __future__ import annotations

import itertools
import math
import os
import re
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from conftest import SCENARIOS, RosHarness

from lbcs_ros.ros.processes import NODES, pipeline_params
from lbcs_ros.runtime.stamps import stamp_ns
from lbcs_ros.scenario import load_scenario

pytest.importorskip("rclpy")


def run_pipeline(ros: RosHarness, name: str | Path, lockstep: bool,
                 overrides: dict | None = None, simulator: dict | None = None):
    """Run the three nodes on a scenario of config/scenarios (its name) or a file (a path)."""
    from run_monitor import RunMonitor

    monitor = RunMonitor(context=ros.context)
    ros.executor.add_node(monitor)
    path = name if isinstance(name, Path) else SCENARIOS / f"{name}.yaml"
    extra = {node: dict(overrides or {}) for node in NODES}
    extra["simulator"].update({"wait_for_subscribers": 3, **(simulator or {})})
    params = pipeline_params(path, lockstep, extra)
    for node in ("landmark_detector", "controller"):
        ros.start(node, params[node])
    ros.spin_until(monitor.connected, what="the detector's and controller's publishers")
    sim = ros.start("simulator", params["simulator"])
    ros.spin_until(lambda: sim.popen.poll() is not None, timeout=150, what="the simulator")
    # The simulator exits once its final odom is acknowledged: in this process's reader
    # cache, not yet taken (a busy machine falls behind); spin until it is.
    t_final = final_time(sim.text())
    ros.spin_until(lambda: bool(monitor.streams.odom) and math.isclose(
        monitor.streams.odom[-1][0] * 1e-9, t_final, rel_tol=1e-5, abs_tol=1e-9),
        timeout=30, what=f"the simulator's final odom (t = {t_final:g} s)")
    return monitor.streams, sim


def final_time(log: str) -> float:
    """t of the simulator's "finished at t = T s" line."""
    found = re.search(r"finished at t = (\S+) s", log)
    assert found, log
    return float(found.group(1))


ONE_DISTRO = pytest.mark.one_distro


@pytest.mark.parametrize(("name", "overrides"), [
    ("example_6_1", {"integration.t_final": 300.0}),  # point mass, hierarchical, 1 switch
    # (at t = 289 s: 3,001 steps compared, not 4,001 of which the last 1,100 had no switch)
    # The rest compare our own logic, the same on each distro: Jazzy only (docs/development.md).
    pytest.param("example_9_4", {}, marks=ONE_DISTRO),  # car, detection rule, to the target
    pytest.param("example_9_4", {"limits.max_accel": 0.5, "limits.max_decel": 1.0,  # rate-limited
                                 "integration.t_final": 30.0}, marks=ONE_DISTRO),
    pytest.param("example_7_2", {"integration.t_final": 25.0},  # the guard scales 16 commands
                 marks=ONE_DISTRO),                             # at 20-23 s
])
def test_lockstep_pipeline_equals_core_sampled_mode(ros: RosHarness, name: str,
                                                    overrides: dict) -> None:
    expected = load_scenario(SCENARIOS / f"{name}.yaml", overrides).run(mode="sampled")
    streams, sim = run_pipeline(ros, name, lockstep=True, overrides=overrides)
    assert "finished at t" in sim.text()
    from run_monitor import poses

    odom = poses(streams.odom)
    assert len(odom) == len(expected), ros.logs()
    assert np.max(np.abs(odom[:, 0] - expected["x"])) <= 1e-9
    assert np.max(np.abs(odom[:, 1] - expected["y"])) <= 1e-9
    yaw_error = np.angle(np.exp(1j * (odom[:, 2] - expected["theta"])))
    assert np.max(np.abs(yaw_error)) <= 1e-9
    # Every odom but possibly the last (the simulator stops there) was answered, in order.
    subs = streams.subsystems
    assert len(subs) >= len(expected) - 1
    assert subs == expected["subsystem"][:len(subs)].tolist()
    assert len(set(subs)) >= 2  # the sequence has switches to compare
    scales = np.array(streams.guard_scales)  # lbcs/guard_scale: the same guard as the core's
    assert len(scales) == len(subs)
    assert np.max(np.abs(scales - expected["guard_scale"][:len(scales)])) <= 1e-9


@pytest.fixture
def every_core_busy() -> Iterator[int]:
    """A `stress`-like load: one pure-Python busy loop per core, at the nodes' priority."""
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
            for _ in range(os.cpu_count() or 2)]
    try:
        yield len(busy)
    finally:
        for proc in busy:
            proc.kill()
            proc.wait()


def check_real_time_x10_reaches_the_target_of_example_9_4(ros: RosHarness) -> None:
    scenario = load_scenario(SCENARIOS / "example_9_4.yaml")
    system = scenario.build_system()
    streams, sim = run_pipeline(ros, "example_9_4", lockstep=False,
                                simulator={"time_scale": 10.0})
    assert sim.popen.returncode == 0, sim.text()
    assert "reached the target" in sim.text()
    _, x, y, yaw = streams.odom[-1]
    assert system.in_target((x, y, yaw)), (x, y, yaw, sim.text())
    clearance = [system.field.clearance(o[1], o[2]) for o in streams.odom]
    assert min(clearance) > 0.0
    assert all(math.isfinite(c[1]) and abs(c[1]) <= scenario.car.v_max + 1e-12
               for c in streams.commands)


def test_real_time_x10_reaches_the_target_of_example_9_4(ros: RosHarness) -> None:
    check_real_time_x10_reaches_the_target_of_example_9_4(ros)


def test_real_time_x10_reaches_the_target_with_every_core_busy(
        ros: RosHarness, every_core_busy: int) -> None:
    """On a busy Kilted machine the simulator said "reached the target"
    and exited while the last odom the test had was 0.501 from the centre (radius 0.5): the
    final odom was lost with the exiting writer. It now waits for the acknowledgements."""
    check_real_time_x10_reaches_the_target_of_example_9_4(ros)


# A reliable odom reader in a process of its own, which the test can stop (SIGSTOP).
LISTENER = """
import rclpy
from nav_msgs.msg import Odometry
from rclpy.executors import ExternalShutdownException
from lbcs_ros.runtime.stamps import stamp_ns
from run_monitor import MONITOR_QOS

rclpy.init()
node = rclpy.create_node("slow_listener")
last = [None]
node.create_subscription(Odometry, "odom", lambda m: last.__setitem__(0, m.header.stamp),
                         MONITOR_QOS)
print("listening", flush=True)
try:
    rclpy.spin(node)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
print("last odom", stamp_ns(last[0]) if last[0] is not None else None, flush=True)
"""


def test_a_subscriber_that_fell_behind_gets_the_final_odom(ros: RosHarness,
                                                             tmp_path: Path) -> None:
    """A reader stopped mid-run (its shared-memory queue overflows)
    misses the last odoms; after it resumes, the simulator (still waiting for its
    acknowledgement) sends them again. Before, the simulator was gone and so was the run's
    final state."""
    path = SCENARIOS / "example_8_2.yaml"
    params = pipeline_params(path, False, {"simulator": {
        "time_scale": 10.0, "wait_for_subscribers": 3, "integration.t_final": 3.0}})
    log = tmp_path / "listener.log"
    with log.open("wb") as out:
        # From test/support: the script imports the tests' run_monitor.
        listener = subprocess.Popen([sys.executable, "-c", LISTENER], env=ros.env,
                                    cwd=Path(__file__).parents[1] / "support", stdout=out,
                                    stderr=subprocess.STDOUT)
    try:
        for node in ("landmark_detector", "controller"):
            ros.start(node, params[node])
        ros.spin_until(lambda: "listening" in log.read_text(), what="the listener")
        sim = ros.start("simulator", params["simulator"])
        ros.spin_until(lambda: "pipeline connected, starting" in sim.text(),
                       what="the simulator's start")
        ros.spin_for(0.2)
        listener.send_signal(signal.SIGSTOP)
        try:
            ros.spin_until(lambda: "finished at t" in sim.text() or sim.popen.poll() is not None,
                           timeout=60, what="the simulator's finish")
            ros.spin_for(0.5)  # an exiting simulator is gone by then; a waiting one is not
        finally:
            listener.send_signal(signal.SIGCONT)
        ros.spin_until(lambda: sim.popen.poll() is not None, what="the simulator's exit")
    finally:
        listener.send_signal(signal.SIGINT)
        listener.wait(timeout=60)
    last = re.search(r"last odom (\S+)", log.read_text())
    assert last and last.group(1) != "None", log.read_text()
    # The final odom, or one of those a finished simulator keeps sending as it stands
    # (a later goal is taken: docs/faults.md), never one before it.
    assert int(last.group(1)) * 1e-9 >= final_time(sim.text()) * (1 - 1e-5), (
        log.read_text(), sim.text())


def test_real_time_x10_applies_each_steps_own_command(ros: RosHarness) -> None:
    """dt 0.01 at x10 is a step per wall ms, shorter than the odom -> cmd_vel round trip:
    each command was held over several steps after the one it was computed for, and at the
    up to 260 m/s of Example 8.2 that drove into an obstacle within 1.1 s.
    Now step k waits (command_wait) for the answer to odom k. Stamped commands tell
    which step each answers; the odom after step k carries the command the step applied."""
    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import Odometry

    from lbcs_ros.ros.qos import STREAM_QOS

    path = SCENARIOS / "example_8_2.yaml"
    system = load_scenario(path).build_system()
    params = pipeline_params(path, False, {
        "simulator": {"time_scale": 10.0, "stamped": True, "wait_for_subscribers": 3,
                      "integration.t_final": 3.0},
        "controller": {"stamped": True}})
    odoms: list[Odometry] = []
    commands: dict[int, tuple[float, float]] = {}

    def on_cmd(msg: TwistStamped) -> None:
        commands[stamp_ns(msg.header.stamp)] = (msg.twist.linear.x, msg.twist.linear.y)

    ros.node.create_subscription(Odometry, "odom", odoms.append, STREAM_QOS)
    cmd_sub = ros.node.create_subscription(TwistStamped, "cmd_vel", on_cmd, STREAM_QOS)
    for node in ("landmark_detector", "controller"):
        ros.start(node, params[node])
    ros.spin_until(lambda: cmd_sub.get_publisher_count() > 0, what="the controller")
    sim = ros.start("simulator", params["simulator"])
    ros.spin_until(lambda: sim.popen.poll() is not None, timeout=150, what="the simulator")
    ros.spin_for(0.3)
    assert "collided" not in sim.text() and "finished at t = 3 s" in sim.text(), sim.text()
    steps = [(stamp_ns(a.header.stamp), b) for a, b in itertools.pairwise(odoms)
             if stamp_ns(b.header.stamp) > stamp_ns(a.header.stamp)]
    own = sum(commands.get(k) == (b.twist.twist.linear.x, b.twist.twist.linear.y)
              for k, b in steps)
    assert own >= 0.9 * len(steps), f"{own} of {len(steps)} steps applied their own command"
    assert min(system.field.clearance(o.pose.pose.position.x, o.pose.pose.position.y)
               for o in odoms) > 0.0
