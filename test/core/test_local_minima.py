# SPDX-License-Identifier: Apache-2.0
"""Local minima: stall detection (core, lbcs simulate, controller node) and the escape."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import SCENARIOS

from lbcs_ros.cli.main import main
from lbcs_ros.core.stall import VIRTUAL_P, StallSettings
from lbcs_ros.runtime.stall_watch import StallDetector
from lbcs_ros.scenario import load_scenario

WORLD = SCENARIOS / "local_minimum.yaml"


def test_known_local_minimum_is_reported_as_stalled_within_the_dwell() -> None:
    scenario = load_scenario(WORLD)
    run = scenario.run()
    assert run.status == "stalled" and run.stall is not None
    st = run.stall
    # It rests on the line to the target, in front of the wall (x < 10 - reach).
    assert st.y == pytest.approx(0.0, abs=1e-9) and 5.0 < st.x < 10.0 - 2.3
    assert st.x == pytest.approx(6.893, abs=1e-3)
    assert (st.x, st.y) == (run["x"][-1], run["y"][-1])
    # Reported within one dwell of coming to rest (moving < 1e-3 per step from then on).
    steps = np.hypot(np.diff(run["x"]), np.diff(run["y"]))
    at_rest = run["t"][np.flatnonzero(steps > 1e-6)[-1] + 1]
    assert st.t - at_rest <= scenario.stall.dwell + scenario.integration.dt
    assert st.t < 0.1 * scenario.integration.t_final  # not run to the time limit


def test_escape_leaves_the_basin_and_reaches_the_target() -> None:
    run = load_scenario(WORLD, {"escape.enabled": True}).run()
    assert run.status == "reached"
    assert len(run.notes["escapes"]) >= 1
    sub = run["subsystem"]
    assert VIRTUAL_P in sub and sub[-1] > 0  # escaped, then the paper's laws again
    assert np.all(run["clearance"] > 0)
    lyap, same = run["lyapunov"], sub[1:] == sub[:-1]
    assert np.all(np.diff(lyap)[same] <= 1e-9 * np.abs(lyap[:-1][same]))


def test_lbcs_simulate_says_stalled_and_exits_1(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", str(WORLD), "--quiet"]) == 1
    out = capsys.readouterr().out
    assert "result           stalled" in out and "a local minimum of L" in out


def test_detector_ignores_jitter_but_not_rest() -> None:
    detector = StallDetector(StallSettings(speed=1e-3, gradient=1e-3, dwell=1.0))
    # Jitter about a point with a large instantaneous gradient whose mean is zero.
    for k in range(200):
        sign = 1 if k % 2 else -1
        stalled = detector.update(k * 0.01, False, 1.0 + sign * 1e-6, 0.0, sign * 5e-3, 0.0)
    assert stalled
    detector.reset()
    # Steady slow motion: 2e-3 per second is not rest.
    assert not any(detector.update(k * 0.01, False, 2e-3 * k * 0.01, 0.0, 1e-4, 0.0)
                   for k in range(300))
    # Never inside the target.
    assert not any(detector.update(k * 0.01, True, 0.0, 0.0, 0.0, 0.0) for k in range(300))


def test_stall_settings_are_validated() -> None:
    from lbcs_ros.core import ScenarioError

    with pytest.raises(ScenarioError, match=r"^stall\.dwell: must be > 0"):
        load_scenario(WORLD, {"stall.dwell": -1.0})
    with pytest.raises(ScenarioError, match=r"^escape\.attempts: must be a whole number"):
        load_scenario(WORLD, {"escape.attempts": 0})


def test_examples_do_not_stall() -> None:
    for name in ("example_6_1", "example_7_2", "example_8_2", "example_9_4"):
        assert load_scenario(SCENARIOS / f"{name}.yaml").run().status == "reached", name
