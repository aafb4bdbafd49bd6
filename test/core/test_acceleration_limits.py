# SPDX-License-Identifier: Apache-2.0
"""Acceleration limits (`limits.max_accel`, `limits.max_decel`): the core's one limiter, the
sampled loop and `lbcs simulate`, the refusals."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from lbcs_ros.cli.main import main
from lbcs_ros.core import ScenarioError
from lbcs_ros.core.controllers import AccelerationLimits, limit_acceleration
from lbcs_ros.runtime.safety import CommandRamp
from lbcs_ros.scenario import load_scenario
from lbcs_ros.viz.loading import read_csv

SCENARIOS = Path(__file__).resolve().parents[2] / "config" / "scenarios"
INF = math.inf
speeds = st.floats(-3.0, 3.0)


def limit(previous, wanted, dt, model, accel, decel):
    """`limit_acceleration` (compiled, over floats) for two commands and a model name."""
    return limit_acceleration(*previous, *wanted, dt, model == "car", accel, decel)


def test_no_limit_returns_the_wanted_command_itself() -> None:
    wanted = (0.7, -0.2)
    for model in ("car", "point_mass"):
        assert limit((0.0, 0.0), wanted, 0.1, model, INF, INF) == wanted
    assert not AccelerationLimits().enabled
    assert AccelerationLimits().apply((0.0, 0.0), wanted, 0.1, "car") == wanted


def test_exact_at_the_edge() -> None:
    # A change of exactly max_accel dt passes unchanged; more is cut to exactly that.
    assert limit((0.5, 0.0), (0.75, 0.1), 0.5, "car", 0.5, INF) == (0.75, 0.1)
    v, w = limit((0.5, 0.0), (1.5, 0.3), 0.5, "car", 0.5, INF)
    assert v == 0.75 and w == pytest.approx(0.3 * 0.75 / 1.5, abs=1e-15)  # curvature kept
    # Slowing uses max_decel, speeding up max_accel (forward and in reverse).
    assert limit((1.0, 0.0), (0.0, 0.0), 0.1, "car", 0.5, 2.0) == (0.8, 0.0)
    assert limit((-1.0, 0.0), (0.0, 0.0), 0.1, "car", 0.5, 2.0) == (-0.8, 0.0)
    assert limit((-1.0, 0.0), (-2.0, 0.0), 0.1, "car", 0.5, 2.0) == (-1.05, 0.0)
    # Point mass: the velocity vector's change is clipped in norm.
    assert limit((0.0, 0.0), (3.0, 4.0), 1.0, "point_mass", 1.0, INF) == (
        pytest.approx(0.6, abs=1e-15), pytest.approx(0.8, abs=1e-15))
    assert limit((0.0, 0.0), (0.6, 0.8), 1.0, "point_mass", 1.0, INF) == (0.6, 0.8)


@given(speeds, speeds, speeds, speeds, st.floats(0.01, 5.0), st.floats(0.01, 5.0),
       st.floats(1e-3, 1.0))
def test_limits_hold(p0: float, p1: float, u0: float, u1: float, accel: float, decel: float,
                     dt: float) -> None:
    ulps = 1e-15 * (abs(p0) + abs(p1) + abs(u0) + abs(u1))  # rounding of p + change
    for model in ("car", "point_mass"):
        out = limit((p0, p1), (u0, u1), dt, model, accel, decel)
        if model == "car":
            change = out[0] - p0
            slowing = (p0 > 0.0 and change < 0.0) or (p0 < 0.0 and change > 0.0)
            assert abs(change) <= (decel if slowing else accel) * dt + ulps
            assert abs(out[1]) <= abs(u1)  # w is never amplified
            if out[0] != u0 and u0 != 0.0 and out[0] * u0 > 0.0 and abs(out[0]) < abs(u0):
                assert out[1] * u0 == pytest.approx(u1 * out[0], abs=1e-12)  # curvature kept
        else:
            bound = max(accel, decel) * dt
            assert math.hypot(out[0] - p0, out[1] - p1) <= bound + ulps
            if math.hypot(u0, u1) < math.hypot(p0, p1):
                assert math.hypot(out[0] - p0, out[1] - p1) <= decel * dt + ulps


def test_ramp_times_commands_and_starts_from_rest() -> None:
    ramp, limits = CommandRamp(), AccelerationLimits(1.0, 1.0)
    assert ramp.limited((1.0, 0.0), 5.0, limits, "car", 0.1) == (0.1, 0.0)  # first: dt 0.1
    assert ramp.limited((1.0, 0.0), 5.3, limits, "car", 0.1) == pytest.approx((0.4, 0.0))
    ramp.stopped()  # a zero command (watchdog, target) is not limited
    assert ramp.previous == (0.0, 0.0)
    # From rest over one period, however long it stood.
    assert ramp.limited((1.0, 0.0), 9.0, limits, "car", 0.1) == pytest.approx((0.1, 0.0))


def _commands(tmp_path: Path, name: str, *args: str) -> tuple[int, np.ndarray, float]:
    out = tmp_path / f"{name}.csv"
    code = main(["simulate", str(SCENARIOS / f"{name}.yaml"), "--mode", "sampled", "--quiet",
                 "--out", str(out), *args])
    run = read_csv(out)
    return code, np.column_stack([run["v"], run["w"]]), run.dt


def test_simulate_sampled_car_keeps_the_limits_and_reaches_the_target(tmp_path: Path) -> None:
    code, u, dt = _commands(tmp_path, "example_9_4", "--max-accel", "0.5", "--max-decel", "1")
    assert code == 0  # reached
    dv = np.diff(u[:, 0])
    assert u[0, 0] <= 0.5 * dt + 1e-15  # from rest
    slowing = np.sign(u[:-1, 0]) * dv < 0.0
    assert np.all(np.abs(dv[~slowing]) <= 0.5 * dt + 1e-12)
    assert np.all(np.abs(dv[slowing]) <= 1.0 * dt + 1e-12)
    free = load_scenario(SCENARIOS / "example_9_4.yaml").run(mode="sampled")
    assert np.abs(np.diff(free["v"])).max() > 2 * 0.5 * dt  # the limit did something


def test_simulate_sampled_point_mass_keeps_the_limit(tmp_path: Path) -> None:
    _, u, dt = _commands(tmp_path, "example_8_2", "--max-accel", "5", "--max-decel", "5",
                         "--t-final", "3")
    assert np.hypot(*u[0]) <= 5.0 * dt + 1e-12
    assert np.hypot(*np.diff(u, axis=0).T).max() <= 5.0 * dt + 1e-12


def test_unset_limits_change_nothing() -> None:
    a = load_scenario(SCENARIOS / "example_9_4.yaml").run(mode="sampled")
    b = load_scenario(SCENARIOS / "example_9_4.yaml",
                      {"limits.max_accel": 0.0, "limits.max_decel": 0.0}).run(mode="sampled")
    for column in ("x", "y", "theta", "v", "w"):
        assert np.array_equal(a[column], b[column])
    assert "limits" not in load_scenario(SCENARIOS / "example_9_4.yaml").to_mapping()


@pytest.mark.parametrize(("key", "value", "reason"), [
    ("limits.max_accel", -1.0, "must be >= 0, got -1"),
    ("limits.max_decel", math.nan, "must be finite, got nan"),
    ("limits.max_jerk", 1.0, "unknown key"),
])
def test_bad_value_is_one_line_naming_the_key(key: str, value: float, reason: str) -> None:
    with pytest.raises(ScenarioError) as err:
        load_scenario(SCENARIOS / "example_9_4.yaml", {key: value})
    assert str(err.value).startswith(f"{key}: ") and reason in str(err.value)
    assert "\n" not in str(err.value)


def test_paper_and_safe_modes_refuse_a_limit(capsys: pytest.CaptureFixture[str]) -> None:
    scenario = load_scenario(SCENARIOS / "example_9_4.yaml", {"limits.max_decel": 1.0})
    for mode in ("paper", "safe"):
        with pytest.raises(ScenarioError, match=r"^limits.max_decel: only with "
                                                r"integration.mode: sampled"):
            scenario.run(mode=mode)
    assert main(["simulate", str(SCENARIOS / "example_9_4.yaml"), "--max-accel", "1"]) == 2
    assert "limits.max_accel: only with integration.mode: sampled" in capsys.readouterr().err
