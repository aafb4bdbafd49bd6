# SPDX-License-Identifier: Apache-2.0
"""Steering feasibility (opt-in, car.steering: feasible): |w| <= |v| / rho, and still there."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import SCENARIOS
from hypothesis import given, settings
from hypothesis import strategies as st

from lbcs_ros.core.controllers import feasible_steering_law, steering_law
from lbcs_ros.scenario import load_scenario

ETA, V_MAX, CHI = 4.0, 1.0, 1.0
RHO = ETA / 2.0  # phi_max = atan 2, (47)
gradient = st.floats(-1e3, 1e3, allow_nan=False).filter(lambda v: abs(v) > 1e-9 or v == 0)


def rates(v: float, w: float, theta: float) -> tuple[float, float]:
    """(41): the centre's velocity."""
    return (v * math.cos(theta) - ETA / 2 * w * math.sin(theta),
            v * math.sin(theta) + ETA / 2 * w * math.cos(theta))


@settings(max_examples=2000, deadline=None)
@given(f=gradient, g=gradient, theta=st.floats(-math.pi, math.pi))
def test_feasible_law_keeps_the_limit_and_descends(f: float, g: float, theta: float) -> None:
    v, w = feasible_steering_law(f, g, theta, ETA, V_MAX, CHI, RHO)
    assert abs(w) <= abs(v) / RHO * (1 + 1e-12)           # (47)
    assert abs(v) <= V_MAX * (1 + 1e-12)                   # (46)
    xd, yd = rates(v, w, theta)
    assert f * xd + g * yd <= 1e-12 * (abs(f) + abs(g))    # dL/dt <= 0
    if f or g:
        # No deadlock: it moves and descends wherever the gradient does not vanish.
        assert abs(v) > 0 and f * xd + g * yd < 0


def test_feasible_law_turns_where_clipping_stalls() -> None:
    """Heading across the gradient (A = 0): the paper's law turns on the spot (v = 0),
    clipping w to |v| / rho would stop the car; the feasible law drives and turns."""
    f, g, theta = 0.0, 3.0, 0.0  # gradient along +y, heading along +x
    v, w = steering_law(f, g, theta, ETA, V_MAX, CHI)
    assert v == 0.0 and w != 0.0
    v, w = feasible_steering_law(f, g, theta, ETA, V_MAX, CHI, RHO)
    assert v > 0 and w != 0.0 and abs(w) == pytest.approx(abs(v) / RHO)


WORLDS = ["example_9_4", "car_detection_a", "car_detection_b"]
HEADINGS = [-math.pi + k * math.pi / 4 for k in range(8)]


@pytest.mark.parametrize("name", WORLDS)
def test_feasible_car_reaches_the_target_from_8_headings(name: str) -> None:
    broke = []
    for heading in HEADINGS:
        scenario = load_scenario(SCENARIOS / f"{name}.yaml",
                                 {"car.steering": "feasible", "start": [3.0, 2.0, heading]})
        run = scenario.run(mode="safe")
        assert run.status == "reached", (name, heading, run.summary())
        v, w = run["v"], run["w"]
        assert np.all(np.abs(w) <= np.abs(v) / scenario.car.rho * (1 + 1e-12)), (name, heading)
        assert np.nanmax(np.abs(run["steering_angle"])) <= scenario.car.phi_max + 1e-12
        # L_p never rises while one subsystem is active (safe mode would reject a rise;
        # paper mode below shows the law itself does not make one).
        paper = scenario.run(mode="paper")
        lyap, sub = paper["lyapunov"], paper["subsystem"]
        same = sub[1:] == sub[:-1]
        assert paper.status == "reached"
        assert np.all(np.diff(lyap)[same] <= 1e-12 * np.abs(lyap[:-1][same]))
        paper_law = load_scenario(SCENARIOS / f"{name}.yaml",
                                  {"start": [3.0, 2.0, heading]}).run(mode="safe")
        broke.append(np.mean(np.abs(paper_law["w"]) > np.abs(paper_law["v"]) / scenario.car.rho))
    assert max(broke) > 0  # the unmodified laws do break (47) in these worlds
