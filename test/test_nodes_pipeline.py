"""The three nodes as separate processes over real DDS on loopback."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import SCENARIOS, RosHarness

from lbcs_ros.core import load_scenario
from lbcs_ros.nodes.processes import NODES, pipeline_params

pytest.importorskip("rclpy")


def run_pipeline(ros: RosHarness, name: str, lockstep: bool,
                 overrides: dict | None = None, simulator: dict | None = None):
    from lbcs_ros.nodes.monitor import RunMonitor

    monitor = RunMonitor(context=ros.context)
    ros.executor.add_node(monitor)
    path = SCENARIOS / f"{name}.yaml"
    extra = {node: dict(overrides or {}) for node in NODES}
    extra["simulator"].update({"wait_for_subscribers": 3, **(simulator or {})})
    params = pipeline_params(path, lockstep, extra)
    for node in ("landmark_detector", "controller"):
        ros.start(node, params[node])
    ros.spin_until(monitor.connected, what="the detector's and controller's publishers")
    sim = ros.start("simulator", params["simulator"])
    ros.spin_until(lambda: sim.popen.poll() is not None, timeout=150, what="the simulator")
    ros.spin_for(0.3)
    return monitor.streams, sim


@pytest.mark.parametrize(("name", "overrides"), [
    ("example_6_1", {"integration.t_final": 400.0}),  # point mass, hierarchical, 1 switch
    ("example_9_4", {}),                              # car, detection rule, to the target
])
def test_lockstep_pipeline_equals_core_sampled_mode(ros: RosHarness, name: str,
                                                    overrides: dict) -> None:
    expected = load_scenario(SCENARIOS / f"{name}.yaml", overrides).run(mode="sampled")
    streams, sim = run_pipeline(ros, name, lockstep=True, overrides=overrides)
    assert "finished at t" in sim.text()
    odom = np.array([o[1:] for o in streams.odom])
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


def test_real_time_x10_reaches_the_target_of_example_9_4(ros: RosHarness) -> None:
    scenario = load_scenario(SCENARIOS / "example_9_4.yaml")
    system = scenario.build_system()
    streams, sim = run_pipeline(ros, "example_9_4", lockstep=False,
                                simulator={"time_scale": 10.0})
    assert sim.popen.returncode == 0, sim.text()
    assert "reached the target" in sim.text()
    _, x, y, yaw = streams.odom[-1]
    assert system.in_target((x, y, yaw))
    clearance = [system.field.clearance(o[1], o[2]) for o in streams.odom]
    assert min(clearance) > 0.0
    assert all(math.isfinite(c[1]) and abs(c[1]) <= scenario.car.v_max + 1e-12
               for c in streams.commands)


def test_real_time_x10_of_example_8_2_does_not_collide(ros: RosHarness) -> None:
    """dt 0.01 at x10 is a step per wall ms: the commands lagged the steps by several, and
    held at up to 260 m/s they drove into obstacles[3] within 1.1 s (issue 11, item 5). The
    simulator now waits (command_wait) for the answer to each odom; 3 s cover the spot."""
    scenario = load_scenario(SCENARIOS / "example_8_2.yaml")
    system = scenario.build_system()
    streams, sim = run_pipeline(ros, "example_8_2", lockstep=False,
                                overrides={"integration.t_final": 3.0},
                                simulator={"time_scale": 10.0})
    assert "COLLISION" not in sim.text() and "finished at t = 3 s" in sim.text(), sim.text()
    assert min(system.field.clearance(o[1], o[2]) for o in streams.odom) > 0.0
