# SPDX-License-Identifier: Apache-2.0
"""The ROS-free safety parts: command guard, watchdog, command hold, parameter specs, verdict."""

from __future__ import annotations

import math

import pytest
from conftest import SCENARIOS
from hypothesis import given, settings
from hypothesis import strategies as st

from lbcs_ros.core.potentials import landmark_attraction
from lbcs_ros.scenario import load_scenario

pytest.importorskip("rclpy")

from lbcs_ros.ros.params import Spec
from lbcs_ros.runtime.safety import CommandHold, CommandLaw, Watchdog, pose_from_odometry

# Every kind of float an odometry driver can send.
ANY_FLOAT = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e200, -1e200, 1e154, 1e-320, -5e-324, 1e308, math.nan,
                     math.inf, -math.inf]),
    st.floats(-50.0, 50.0))


def laws() -> list[tuple[str, CommandLaw, float]]:
    out = []
    for name, v_max in (("example_9_4", 0.8), ("example_8_2", 3.0)):  # car; point mass
        system = load_scenario(SCENARIOS / f"{name}.yaml").build_system()
        system.v_max = v_max
        out.append((name, CommandLaw(system), v_max))
    return out


LAWS = laws()


@settings(max_examples=400, deadline=None)
@given(x=ANY_FLOAT, y=ANY_FLOAT, q=st.tuples(ANY_FLOAT, ANY_FLOAT, ANY_FLOAT, ANY_FLOAT),
       offset=st.sampled_from([0.0, 2.0]), which=st.sampled_from([0, 1]),
       landmark=st.integers(-1, 41))
def test_every_odometry_gives_a_finite_command_within_v_max(
        x: float, y: float, q: tuple[float, float, float, float], offset: float, which: int,
        landmark: int) -> None:
    """What the controller does with one Odometry (twists are not read: they cannot matter)."""
    _, law, v_max = LAWS[which]
    pose = pose_from_odometry(x, y, *q, offset=offset)
    if pose is None:
        assert not all(math.isfinite(v) for v in (x, y, *q)) or not (
            1e-150 < sum(v * v for v in q) < 1e150) or offset
        return
    assert all(math.isfinite(v) for v in pose) and -math.pi <= pose[2] <= math.pi
    rule = law.system.rule
    sub = rule.subsystem_of(min(landmark, len(rule.positions) - 1))
    result = law.command(pose, sub)
    control = (0.0, 0.0) if result is None else result[0]
    twist = law.body_twist(control, pose[2])
    assert all(math.isfinite(v) for v in twist)
    speed = abs(twist[0]) if law.system.model == "car" else math.hypot(twist[0], twist[1])
    assert speed <= v_max * (1 + 1e-12)


def test_huge_odometry_is_no_command_and_no_exception() -> None:
    """(1e200, 1e200) made the controller publish NaN, then die of OverflowError."""
    for _, law, _ in LAWS:
        sub = law.system.rule.subsystem_of(0)
        assert law.command((1e200, 1e200, 0.0), sub) is None
    assert landmark_attraction(1e200, 0.0, 0.0, 0.0) == math.inf  # was OverflowError


def test_non_unit_quaternion_is_normalised_and_unit_one_kept_bit_for_bit() -> None:
    assert pose_from_odometry(1.0, 2.0, 0.0, 0.0, 2.0, 0.0)[2] == pytest.approx(math.pi)
    s, c = math.sin(0.35), math.cos(0.35)
    assert pose_from_odometry(0.0, 0.0, 0.0, 0.0, s, c)[2] == math.atan2(2 * c * s,
                                                                         1 - 2 * s * s)
    assert pose_from_odometry(0.0, 0.0, 0.0, 0.0, 1e-170, 0.0) is None  # no orientation


def test_watchdog_notices_a_dead_clock_on_the_wall() -> None:
    dog = Watchdog(0.5)
    dog.heard(10.0, 100.0)
    # A slow simulation: the node's clock moves, slower than the wall; it governs.
    for i in range(1, 10):
        assert dog.expired(10.0 + 0.04 * i, 100.0 + 0.1 * i) is None
    assert dog.expired(10.6, 101.1) == pytest.approx(0.6)
    assert dog.expired(10.7, 101.2) is None  # once per silent episode
    assert dog.heard(10.8, 101.3) is True
    # A dead /clock: the node's clock stands at 10.8 while the wall runs on.
    assert dog.expired(10.8, 101.7) is None
    assert dog.expired(10.8, 101.9) == pytest.approx(0.6)


def test_command_hold_holds_still_after_the_timeout_and_paces_the_clock() -> None:
    hold = CommandHold(timeout=0.5, wait=0.2)
    hold.asked(0.0)
    assert not hold.ready(0.1) and hold.ready(0.1, commanded=False) and hold.ready(0.2)
    hold.command((0.4, 0.0, 0.1), 0.15)
    assert hold.ready(0.15)
    assert hold.current(0.2) == ((0.4, 0.0, 0.1), None)
    assert hold.current(0.7) == ((0.0, 0.0, 0.0), "timeout")
    assert hold.current(0.8) == ((0.0, 0.0, 0.0), None)  # said once
    hold.command((0.3, 0.0, 0.0), 0.9)
    assert hold.current(0.95) == ((0.3, 0.0, 0.0), "resumed")


def test_parameter_specs_take_integers_as_doubles_and_refuse_the_rest() -> None:
    v_max = Spec(1.0, lo=0.0)
    assert v_max.check(2) == 2.0 and isinstance(v_max.check(2), float)
    for bad, why in ((math.inf, "must be finite, got inf"), (math.nan, "must be finite"),
                     (-1, "must be >= 0, got -1"), ("abc", "must be a number, got string"),
                     (True, "must be a number, got boolean")):
        with pytest.raises(ValueError, match=why):
            v_max.check(bad)
    assert Spec(3, lo=0).check(4) == 4
    with pytest.raises(ValueError, match="whole number"):
        Spec(3, lo=0).check(4.5)
    with pytest.raises(ValueError, match="one of reliable, best_effort"):
        Spec("reliable", choices=("reliable", "best_effort")).check("fast")
    described = v_max.descriptor("limit", read_only=False)
    assert described.floating_point_range[0].from_value == 0.0
    # Issue 21: every number's range is finite, the scenario's bound where its own is open.
    assert described.floating_point_range[0].to_value == 1e12
    with pytest.raises(ValueError, match=r"must be within \+-1e\+12, got 2e\+12"):
        v_max.check(2e12)


def test_demo_reports_the_simulators_collision() -> None:
    from lbcs_ros.cli.demo import apply_verdict, simulator_verdict
    from lbcs_ros.cli.simulate import report

    log = ("[INFO] [1.2] [simulator]: finished at t = 1.06 s: COLLISION with obstacles[3]; "
           "pose (14.2337, 27.1691, 0.0000), distance 10.9826\n")
    verdict = simulator_verdict(log)
    assert verdict == (1.06, "COLLISION with obstacles[3]", 14.2337, 27.1691)
    scenario = load_scenario(SCENARIOS / "example_8_2.yaml", {"integration.t_final": 0.05})
    run = scenario.run()
    apply_verdict(run, *verdict)
    assert run.status == "collision" and run.collision.obstacle == 3
    assert "result           collided" in report(scenario, run, quiet=True)
