# SPDX-License-Identifier: Apache-2.0
"""The controller node reports a stall (a local minimum of L) once, with where and when."""

from __future__ import annotations

import math

from conftest import SCENARIOS

WORLD = SCENARIOS / "local_minimum.yaml"


def test_controller_node_reports_the_stall(ros) -> None:
    from lbcs_ros.ros.processes import NODES, pipeline_params

    extra = {n: {"integration.t_final": 20.0} for n in NODES}
    params = pipeline_params(WORLD, lockstep=True, extra=extra)
    for node in ("landmark_detector", "controller"):
        ros.start(node, params[node])
    sim = ros.start("simulator", params["simulator"])
    ros.spin_until(lambda: sim.popen.poll() is not None, timeout=60, what="the simulator")
    log = ros.started[1].text()
    assert "stalled at (6.893, 0.000)" in log and "a local minimum of L" in log
    assert math.isfinite(float(log.split("t = ")[-1].split(" s")[0]))
