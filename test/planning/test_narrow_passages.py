# SPDX-License-Identifier: Apache-2.0
"""Issue 18, items 2 and 3: a narrow passage keeps the widest margin it has, no run stranded."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hard_worlds import POINT_MASS_RADIUS, HardWorld, box_disks, wall_disks

from lbcs_ros.core import ScenarioError
from lbcs_ros.planning.landmarks import _ALPHA_CAP
from lbcs_ros.scenario import parse_scenario

pytestmark = pytest.mark.ros_free


def four_walls(extra: float, model: str = "point_mass") -> HardWorld:
    """The issue's point-mass world: four walls, gaps of the diameter + `extra` at
    alternating ends (a hairpin maze in a box of disks)."""
    r = POINT_MASS_RADIUS
    disks = box_disks(30.0)
    for i, x in enumerate((6.0, 12.0, 18.0, 24.0)):
        end = 1.0 + 2.0 * r + 0.5 * extra + 0.75 + 1.0
        centre = 30.0 - end if i % 2 == 0 else end
        disks += wall_disks(x, 30.0, 0.75, 2.0 * r + extra, centre / 30.0)
    return HardWorld("four_walls", "hairpin", model, np.asarray(disks), (3.0, 3.0, 0.0),
                     (27.0, 27.0), r, "traversable", (extra,) * 4)


def test_a_narrow_passage_is_planned_with_the_widest_margin_not_zero() -> None:
    # Gaps 0.3 above the diameter: no path keeps the full margin 0.5 (nor half of it), so
    # the planner fell back to margin 0, whose landmarks lie on W_k = 0 where L2p (25) is
    # infinite: "the minimiser of L2p lies inf from it (alpha_p 100)", then in safe mode
    # "no acceptable step" after 1 s. The widest margin some path keeps is 0.15.
    world = four_walls(0.3)
    mapping = world.mapping("safe")
    del mapping["v_max"]  # the world had no speed limit
    scenario = parse_scenario(mapping)
    plan = scenario.landmark_plan
    assert plan is not None
    assert 0.14 < plan.margin <= 0.15
    assert not plan.violations
    assert max(plan.alpha) < _ALPHA_CAP * plan.alpha[-1]
    assert all(math.isfinite(o) for o in plan.offsets)
    run = scenario.run()
    assert run.status == "reached", run.status
    assert run.summary()["closest_approach"] > 0.0


def test_no_acceptable_step_is_answered_by_replans_until_they_run_out() -> None:
    # Gaps 0.05 above the diameter and no speed limit: the barrier is so stiff in the gap
    # that safe mode finds no acceptable step; with planning on each such stop replans from
    # where the robot stands (before: the run ended there with no replan).
    world = four_walls(0.05)
    mapping = world.mapping("safe")
    del mapping["v_max"]
    mapping["planning"]["replan"] = 2
    run = parse_scenario(mapping).run()
    if run.status == "step_underflow":
        assert run.summary()["replans"] == 2
    else:
        assert run.status == "reached", run.status


@pytest.mark.parametrize("mode", ["safe", "sampled"])
def test_a_point_mass_with_a_scenario_v_max_never_gets_a_command_above_it(mode: str) -> None:
    # The same world with v_max 1 m/s: the law (27) is scaled to it (keeping dL/dt <= 0).
    world = four_walls(0.3)
    mapping = world.mapping(mode, t_final=40.0)
    scenario = parse_scenario(mapping)
    assert scenario.v_max == 1.0
    run = scenario.run()
    speed = np.hypot(run["v"], run["w"])
    assert speed.max() <= 1.0 * (1.0 + 1e-12)
    assert speed.max() > 0.99  # it is the limit that holds it, not a slow world
    assert parse_scenario(scenario.to_mapping()).v_max == 1.0


def test_v_max_is_the_point_mass_s_key_only() -> None:
    mapping = four_walls(0.3).mapping()
    with pytest.raises(ScenarioError, match="v_max: must be >= 0"):
        parse_scenario({**mapping, "v_max": -1.0})
    car = four_walls(0.3, "car").mapping()
    car["v_max"] = 1.0
    with pytest.raises(ScenarioError, match=r"v_max: only for model: point_mass"):
        parse_scenario(car)
